//! What the integration test modules share: the skip switches (`WIREPLAN_SKIP_PYTHON`,
//! `WIREPLAN_SKIP_CURA`, `WIREPLAN_SKIP_LIB3MF`, `WIREPLAN_SKIP_CHROMIUM`,
//! `WIREPLAN_SKIP_PRUSASLICER`), read by one
//! function, and the verdict of `tests/contract/check_plan.py` told apart from a crash.
//!
//! A skip switch is either unset (the test runs, and fails clearly when its tool is
//! missing) or `1` (the part of the test that needs the tool is skipped, and the test says
//! so on stderr). Any other value (`0`, `yes`, empty) is an error, so that a switch meant
//! to be off never skips. `.ci/run` refuses to start with any `WIREPLAN_SKIP_*` set.

use std::ffi::OsStr;
use std::io::Write;
use std::process::Output;

/// Whether the switch `var` skips `what` in the running test: `false` when it is unset,
/// `true` when it is `1` (after printing which test skips what, and why), a panic for any
/// other value.
///
/// The note goes to the process's stderr directly, not through `eprintln!`, because the
/// test harness captures `eprintln!` of passing tests and shows it only with
/// `--nocapture`; a skip must be seen in every run.
pub fn skip(var: &str, what: &str) -> bool {
    let test = current_test();
    match skip_value(var, std::env::var_os(var).as_deref()) {
        Ok(false) => false,
        Ok(true) => {
            let _ = writeln!(std::io::stderr(), "SKIPPED in test {test}: {what} ({var}=1)");
            true
        }
        Err(e) => panic!("test {test}: {e}"),
    }
}

/// The decision of [`skip`] for a switch's value: `Ok(false)` unset, `Ok(true)` for `1`,
/// otherwise an error that names the switch and the value.
pub fn skip_value(var: &str, value: Option<&OsStr>) -> Result<bool, String> {
    match value {
        None => Ok(false),
        Some(v) if v == "1" => Ok(true),
        Some(v) => Err(format!("{var}={v:?}: a skip switch is either unset (run) or 1 (skip); no other value is accepted")),
    }
}

/// The running test's name (the harness names each test's thread after it).
pub fn current_test() -> String {
    std::thread::current().name().unwrap_or("(unnamed thread)").to_owned()
}

/// What `check_plan.py` said about a plan: its verdict and the figures it printed.
#[derive(Debug)]
pub struct Verdict {
    pub valid: bool,
    /// The `error:` lines before the figures.
    pub errors: Vec<String>,
    pub figures: serde_json::Value,
}

/// The schedule at `plan_json` and the outputs `wireplan plan` writes beside it
/// (`pipeline::companion_paths`), for tests that compare or remove them.
pub fn plan_outputs(plan_json: &std::path::Path) -> [std::path::PathBuf; 5] {
    let c = wireplan::pipeline::companion_paths(plan_json);
    [plan_json.to_path_buf(), c.gcode, c.three_mf, c.html, c.order_svg]
}

/// Reads the verdict of a `check_plan.py` run, or says why the run is no verdict.
///
/// check_plan.py ends every verdict with one JSON line of figures on stdout, holding
/// `"valid"`, and exits 0 when that is `true`, 1 when it is `false`; every other line of
/// stdout starts with `error: `. A Python traceback also exits 1, but prints no figures
/// (and its traceback on stderr), so it is told apart here: anything that is not exactly
/// that shape (another exit code, a signal, no figures, figures disagreeing with the exit
/// code, a traceback) is an `Err` naming what happened.
pub fn check_plan_verdict(out: &Output) -> Result<Verdict, String> {
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let crash = |why: &str| Err(format!("check_plan.py crashed or gave no verdict ({why}; exit {:?})\nstdout:\n{stdout}\nstderr:\n{stderr}", out.status.code()));
    if stderr.contains("Traceback (most recent call last)") {
        return crash("a Python traceback");
    }
    let exit_valid = match out.status.code() {
        Some(0) => true,
        Some(1) => false,
        _ => return crash("an exit code other than 0 (valid) or 1 (invalid)"),
    };
    let lines: Vec<&str> = stdout.lines().collect();
    let Some((last, before)) = lines.split_last() else { return crash("no output") };
    let figures: serde_json::Value = match serde_json::from_str(last) {
        Ok(v @ serde_json::Value::Object(_)) => v,
        _ => return crash("its last line is not the JSON figures"),
    };
    for key in ["edges", "steps", "missing", "collisions", "unsupported"] {
        if !figures[key].is_u64() {
            return crash(&format!("the figures lack `{key}`"));
        }
    }
    let Some(valid) = figures["valid"].as_bool() else { return crash("the figures lack `valid`") };
    if valid != exit_valid {
        return crash("the figures' `valid` disagrees with the exit code");
    }
    let mut errors = Vec::new();
    for l in before {
        match l.strip_prefix("error: ") {
            Some(e) => errors.push(e.to_owned()),
            None => return crash(&format!("a line that is neither an error nor the figures: {l:?}")),
        }
    }
    if valid != errors.is_empty() {
        return crash("its error lines disagree with `valid`");
    }
    Ok(Verdict { valid, errors, figures })
}

#[test]
fn only_the_value_1_skips() {
    let v = "WIREPLAN_SKIP_EXAMPLE";
    assert_eq!(skip_value(v, None), Ok(false));
    assert_eq!(skip_value(v, Some(OsStr::new("1"))), Ok(true));
    for bad in ["0", "", "yes", "true", " 1", "1 ", "2"] {
        let e = skip_value(v, Some(OsStr::new(bad))).unwrap_err();
        assert!(e.starts_with(&format!("WIREPLAN_SKIP_EXAMPLE={bad:?}:")), "{e}");
    }
}

#[test]
fn the_running_test_is_named() {
    assert_eq!(current_test(), "common::the_running_test_is_named");
}

/// This test binary run again on the one test `test`, with `env` set and no
/// `WIREPLAN_SKIP_*` inherited.
pub fn run_test_binary(test: &str, env: &[(&str, &str)]) -> Output {
    let mut cmd = std::process::Command::new(std::env::current_exe().unwrap());
    cmd.args([test, "--exact", "--test-threads", "1"]);
    for (k, _) in std::env::vars_os() {
        if k.to_string_lossy().starts_with("WIREPLAN_SKIP_") {
            cmd.env_remove(k);
        }
    }
    cmd.envs(env.iter().copied());
    cmd.output().unwrap()
}

/// Each switch with a test that reads it, and the environment that makes its tool
/// missing (so that only the switch decides whether the test may pass).
const SWITCHES: [(&str, &str, (&str, &str)); 4] = [
    ("WIREPLAN_SKIP_PYTHON", "plan::tetrahedron_figure_5", ("WIREPLAN_PYTHON", "/nonexistent/python3")),
    ("WIREPLAN_SKIP_CURA", "compare::cura_gcode_lands_in_the_printing_frame", ("PATH", "/nonexistent")),
    ("WIREPLAN_SKIP_LIB3MF", "outputs::lib3mf_reads_the_packages_in_strict_mode", ("WIREPLAN_LIB3MF_PYTHON", "/nonexistent/python3")),
    ("WIREPLAN_SKIP_CHROMIUM", "outputs::html_preview_steps_through_the_order_in_chromium", ("WIREPLAN_CHROMIUM", "/nonexistent/chromium")),
];

/// With its tool missing, a test fails unless its switch is exactly `1`; then it passes
/// and says on stderr that it skipped, naming itself.
#[test]
fn skip_switches_skip_only_for_1_and_say_so() {
    for (switch, test, missing) in SWITCHES {
        let out = run_test_binary(test, &[missing]);
        let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert!(!out.status.success() && text.contains("1 failed"), "{test} passed with its tool missing and {switch} unset:\n{text}");
        for bad in ["0", "yes", ""] {
            let out = run_test_binary(test, &[missing, (switch, bad)]);
            let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
            assert!(!out.status.success() && text.contains("1 failed"), "{test} passed with {switch}={bad:?}:\n{text}");
            assert!(text.contains(&format!("{switch}={bad:?}: a skip switch is either unset (run) or 1 (skip)")), "{test}, {switch}={bad:?}:\n{text}");
        }
        let out = run_test_binary(test, &[missing, (switch, "1")]);
        let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert!(out.status.success() && stdout.contains("1 passed"), "{test} with {switch}=1:\n{stdout}{stderr}");
        assert!(stderr.contains(&format!("SKIPPED in test {test}: ")) && stderr.contains(&format!("({switch}=1)")), "{test} with {switch}=1 said nothing:\n{stderr}");
    }
}
