//! Strip rules compared (issue 15): the paper's strips inside each of E0, E1, E2 against
//! the long strips across sets and contour steps, on the meshes of the success benchmark
//! (generated meshes and the shared meshes at 80 mm). Per mesh and rule: the extrusion
//! starts counted in the G-code (an extruding move after a non-extruding one), edges per
//! start, total rotation and the estimated print time; every plan judged by
//! `wireplan::check`, by tests/contract/check_plan.py (the Python second opinion; Python 3
//! with numpy: `WIREPLAN_PYTHON`, else `python3`, else `/usr/bin/python3`) and its G-code
//! replayed by `wireplan::simulate` (no move may collide).
//!
//! `cargo bench --bench strips` prints a Markdown table and, per kind of mesh, the lowest
//! edges per start and the largest rotation ratio; README.md keeps the figures measured on
//! the project's machine.

mod cases;

use cases::cases;
use wireplan::collide::CollideOptions;
use wireplan::pipeline::{self, Input, LoadOptions};
use wireplan::plan::{PlanOptions, StripRule};
use wireplan::recover::RecoverOptions;
use wireplan::{Schedule, Status};

/// The first of `WIREPLAN_PYTHON`, `python3` and `/usr/bin/python3` that imports numpy
/// (check_plan.py needs it), looked for once.
fn numpy_python() -> Option<&'static str> {
    static PY: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    PY.get_or_init(|| {
        let candidates = std::env::var("WIREPLAN_PYTHON").into_iter().chain(["python3".to_string(), "/usr/bin/python3".to_string()]);
        candidates.into_iter().find(|py| std::process::Command::new(py).args(["-c", "import numpy"]).output().is_ok_and(|o| o.status.success()))
    })
    .as_deref()
}

/// tests/contract/check_plan.py's verdict on `s` (its last stdout line holds the figures,
/// `valid` among them), or `None` when no Python with numpy is found.
fn check_plan(name: &str, s: &Schedule) -> Option<bool> {
    let py = numpy_python()?;
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/contract/check_plan.py");
    let path = std::env::temp_dir().join(format!("wireplan-strips-bench-{}.json", std::process::id()));
    std::fs::write(&path, serde_json::to_string(s).unwrap()).unwrap();
    let mut cmd = std::process::Command::new(py);
    cmd.arg(script).arg(&path).arg("--platform-tol").arg(s.printer.platform_tolerance_mm.to_string());
    if s.status != Status::Complete {
        cmd.arg("--allow-incomplete");
    }
    let out = cmd.output().unwrap_or_else(|e| panic!("{name}: {py}: {e}"));
    let _ = std::fs::remove_file(&path);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let figures: serde_json::Value = stdout.lines().last().and_then(|l| serde_json::from_str(l).ok()).unwrap_or_else(|| panic!("{name}: check_plan.py ({py}) printed no figures:\n{stdout}{}", String::from_utf8_lossy(&out.stderr)));
    let valid = figures["valid"].as_bool().unwrap_or_else(|| panic!("{name}: check_plan.py ({py}) printed no verdict:\n{stdout}"));
    Some(valid && out.status.code() == Some(0))
}

/// The kind of mesh, for issue 15's bars (quad meshes ≥ 2.5 edges per start, triangle
/// meshes ≥ 6): `quad` when at least half the faces are quads, `triangle` when at least
/// 90 % are triangles, `mixed` for other polygon meshes (random polygon mesh #5: a quad
/// grid with 26 of its 64 quads split in two, 38 quads and 52 triangles), `lattice` without faces.
fn kind(faces: &[Vec<usize>]) -> &'static str {
    let share = |n: usize| faces.iter().filter(|f| f.len() == n).count() as f64 / faces.len() as f64;
    if faces.is_empty() {
        "lattice"
    } else if share(4) >= 0.5 {
        "quad"
    } else if share(3) >= 0.9 {
        "triangle"
    } else {
        "mixed"
    }
}

/// One rule's figures on one mesh.
struct Figures {
    status: Status,
    printed: usize,
    starts: usize,
    rotation: f64,
    minutes: f64,
    /// `stats.strip_rule`: which way of strips the plan kept.
    rule: String,
}

fn measure(name: &str, s: &Schedule) -> Figures {
    let gcode = wireplan::output::gcode_text(s).unwrap_or_else(|e| panic!("{name}: {e}"));
    let sim = wireplan::simulate::simulate_text(&gcode, s).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(sim.colliding_moves, 0, "{name}: simulate found colliding moves");
    let rep = wireplan::check::check_schedule(s);
    assert!(s.status != Status::Complete || rep.valid, "{name}: a complete plan fails check: {:?}", rep.violations.iter().take(3).collect::<Vec<_>>());
    let minutes = wireplan::motion::plan_motion(s).map(|m| wireplan::motion::totals(s, &m).total_s() / 60.0).unwrap_or(f64::NAN);
    match check_plan(name, s) {
        Some(valid) => assert!(valid, "{name}: check_plan.py rejects the plan"),
        None => println!("<!-- {name}: check_plan.py not run (no Python 3 with numpy) -->"),
    }
    Figures { status: s.status, printed: s.steps.len(), starts: sim.extrusion_starts, rotation: s.stats.total_rotation_deg.unwrap_or(0.0), minutes, rule: s.stats.strip_rule.clone().unwrap_or_default() }
}

fn main() {
    println!("| mesh | kind | edges | paper: starts | edges/start | rotation° | time min | long: starts | edges/start | rotation° | time min | rotation ratio | long: way kept |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    // (kind, lowest edges per start of the long rule, largest rotation ratio)
    let mut worst: Vec<(&str, f64, f64)> = Vec::new();
    for (name, raw, up, height) in cases() {
        let l = pipeline::load(Input::Raw { mesh: raw, name: name.clone() }, &LoadOptions { up: Some(up), height_mm: height, ..Default::default() }).unwrap();
        let kind = kind(l.mesh.faces());
        let copts = CollideOptions::default();
        let plan = |strips: StripRule| pipeline::plan(&l, &PlanOptions { strips, ..PlanOptions::default() }, &RecoverOptions::default(), &copts).unwrap().schedule;
        let paper = measure(&name, &plan(StripRule::Paper));
        let long = measure(&name, &plan(StripRule::Long));
        assert!(paper.status != Status::Complete || long.status == Status::Complete, "{name}: complete with the paper's strips, {} with the long ones", long.status);
        let per = |f: &Figures| f.printed as f64 / f.starts.max(1) as f64;
        // 0° against 0° counts as equal; any turn against none as unbounded.
        let ratio = match (paper.rotation > 0.0, long.rotation > 0.0) {
            (true, _) => long.rotation / paper.rotation,
            (false, false) => 1.0,
            (false, true) => f64::INFINITY,
        };
        println!(
            "| {name} | {kind} | {} | {} | {:.2} | {:.0} | {:.1} | {} | {:.2} | {:.0} | {:.1} | {ratio:.2} | {} |",
            l.mesh.edges().len(),
            paper.starts,
            per(&paper),
            paper.rotation,
            paper.minutes,
            long.starts,
            per(&long),
            long.rotation,
            long.minutes,
            long.rule.strip_prefix("long (").and_then(|r| r.strip_suffix(')')).unwrap_or(&long.rule)
        );
        match worst.iter_mut().find(|w| w.0 == kind) {
            Some(w) => {
                w.1 = w.1.min(per(&long));
                w.2 = w.2.max(ratio);
            }
            None => worst.push((kind, per(&long), ratio)),
        }
    }
    println!();
    for (kind, per, ratio) in worst {
        let bar = match kind {
            "quad" => " (issue 15's bar: 2.5)",
            "triangle" => " (issue 15's bar: 6)",
            _ => "",
        };
        println!("{kind} meshes: long strips at least {per:.2} edges per start{bar}; rotation at most {ratio:.2}× the paper's strips");
    }
}
