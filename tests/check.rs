//! `wireplan check` on hand-made schedules: one valid ladder, and for each rule a schedule
//! built to break it, asserting the exact violation; the command line's exit codes; and a
//! cross-check of the verdicts with the independent tests/contract/check_plan.py.

use std::path::{Path, PathBuf};
use std::process::Command;

use wireplan::schedule::Unprinted;
use wireplan::{check_schedule, CheckReport, Printer, Schedule, Status, Step, ViolationKind};

const UP: [f64; 3] = [0.0, 0.0, 1.0];

fn step(edge: usize, from: usize, to: usize, orientation: [f64; 3]) -> Step {
    Step { edge, from, to, orientation, strip: 0, platform: Default::default() }
}

/// Tilted `deg` from +z towards the direction (x, y) in the platform plane.
fn tilted(deg: f64, x: f64, y: f64) -> [f64; 3] {
    let (s, c) = deg.to_radians().sin_cos();
    let h = (x * x + y * y).sqrt();
    [s * x / h, s * y / h, c]
}

/// A vertical ladder, 10 mm rungs and posts, printed rung, posts, rung, posts, rung, all
/// with a vertical nozzle: edges 0 [0,1], 1 [0,2], 2 [1,3], 3 [2,3], 4 [2,4], 5 [3,5], 6 [4,5].
fn ladder() -> Schedule {
    let vertices = vec![[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 0.0, 10.0], [10.0, 0.0, 10.0], [0.0, 0.0, 20.0], [10.0, 0.0, 20.0]];
    let edges = vec![[0, 1], [0, 2], [1, 3], [2, 3], [2, 4], [3, 5], [4, 5]];
    let mut s = Schedule::new(Status::Complete, Printer::default(), vertices, edges, vec![]);
    s.steps = vec![step(0, 0, 1, UP), step(1, 0, 2, UP), step(2, 1, 3, UP), step(3, 2, 3, UP), step(4, 2, 4, UP), step(5, 3, 5, UP), step(6, 4, 5, UP)];
    s
}

/// A tetrahedron on the platform: base triangle with a vertical nozzle, then the three
/// rising edges with the nozzle tilted 40° outwards, away from the apex.
fn tetrahedron() -> Schedule {
    let r = 20.0 / 3f64.sqrt();
    let base: Vec<[f64; 3]> = (0..3).map(|k| {
        let a = std::f64::consts::TAU * k as f64 / 3.0;
        [r * a.cos(), r * a.sin(), 0.0]
    }).collect();
    let mut vertices = base.clone();
    vertices.push([0.0, 0.0, 25.0]);
    let edges = vec![[0, 1], [1, 2], [2, 0], [0, 3], [1, 3], [2, 3]];
    let mut s = Schedule::new(Status::Complete, Printer::default(), vertices, edges, vec![]);
    s.steps = vec![step(0, 0, 1, UP), step(1, 1, 2, UP), step(2, 2, 0, UP)];
    for (k, b) in base.iter().enumerate() {
        s.steps.push(step(3 + k, k, 3, tilted(40.0, b[0], b[1])));
    }
    s
}

// One schedule per rule, each breaking only that rule (shared with the Python cross-check).

fn printed_twice_plan() -> Schedule {
    let mut s = ladder();
    s.steps.push(step(0, 0, 1, UP));
    s
}

fn from_to_mismatch_plan() -> Schedule {
    let mut s = ladder();
    s.steps[6] = step(6, 4, 3, UP);
    s
}

/// A rung floating 30 mm beside the ladder, attached to nothing.
fn unsupported_plan() -> Schedule {
    let mut s = ladder();
    s.vertices.extend([[40.0, 0.0, 10.0], [50.0, 0.0, 10.0]]);
    s.edges.push([6, 7]);
    s.steps.push(step(7, 6, 7, UP));
    s
}

fn non_unit_plan() -> Schedule {
    let mut s = ladder();
    s.steps[0].orientation = [0.0, 0.0, 2.0];
    s
}

/// The top rung, with the nozzle leaning 45° away from the ladder's plane (no collision),
/// on a printer allowing 30°.
fn tilt_plan() -> Schedule {
    let mut s = ladder();
    s.printer.max_tilt_deg = 30.0;
    s.steps[6].orientation = tilted(45.0, 0.0, -1.0);
    s
}

/// The middle rung (edge 3) before the right post (edge 2): drawing the post upwards, the
/// nozzle's cone reaches the rung's end above it.
fn collision_edge_plan() -> Schedule {
    let mut s = ladder();
    s.steps.swap(2, 3);
    s
}

/// Self-collision isolated from every other rule. The drawn part [from, tip] lies on the ray
/// from the tip back to `from`, so whenever it is inside the nozzle, `from` itself was inside
/// at an earlier tip position: then the edge supporting `from` collides too, unless `from`
/// is a platform vertex. A raised platform tolerance (5 mm) and a slim head (radius 5)
/// keep the platform out of reach: a strand 3 mm up, drawn along +x with the nozzle
/// leaning 65° back over it (`back`), so that the drawn part is 25° off the nozzle axis.
fn self_plan(back: bool) -> Schedule {
    let printer = Printer {
        platform_tolerance_mm: 5.0,
        nozzle: wireplan::printer::Nozzle { head_radius_mm: 5.0, ..Printer::default().nozzle },
        ..Printer::default()
    };
    let mut s = Schedule::new(Status::Complete, printer, vec![[0.0, 0.0, 3.0], [20.0, 0.0, 3.0]], vec![[0, 1]], vec![]);
    s.steps = vec![step(0, 0, 1, tilted(65.0, if back { -1.0 } else { 1.0 }, 0.0))];
    s
}

/// A strand on the platform, the nozzle tilted `deg` sideways. At 60° the head's bottom rim
/// (a = 15, r = 15) dips 15·cos 60° − 15·sin 60° ≈ −5.5 mm below the tip; at 40° it stays
/// above.
fn platform_plan(deg: f64) -> Schedule {
    let mut s = Schedule::new(Status::Complete, Printer::default(), vec![[0.0; 3], [10.0, 0.0, 0.0]], vec![[0, 1]], vec![]);
    s.steps = vec![step(0, 0, 1, tilted(deg, 0.0, -1.0))];
    s
}

fn missing_plan() -> Schedule {
    let mut s = ladder();
    s.steps.pop();
    s
}

/// The ladder stopped before its last two edges; `listed` of them are in `unprinted`.
fn stuck_plan(listed: usize) -> Schedule {
    let mut s = ladder();
    s.steps.truncate(5);
    s.status = Status::Stuck;
    s.unprinted = (5..5 + listed).map(|edge| Unprinted { edge, reason: wireplan::schedule::Reason::Other("behind cut".into()) }).collect();
    s
}

fn kinds(r: &CheckReport) -> Vec<(ViolationKind, Option<usize>, Option<usize>)> {
    r.violations.iter().map(|v| (v.kind, v.step, v.edge)).collect()
}

#[test]
fn valid_ladder_and_tetrahedron_pass() {
    for (name, s) in [("ladder", ladder()), ("tetrahedron", tetrahedron())] {
        let r = check_schedule(&s);
        assert!(r.valid && r.complete, "{name}: {:#?}", r.violations);
        assert_eq!((r.printed, r.missing, r.collisions), (s.edges.len(), 0, 0), "{name}");
    }
}

#[test]
fn printed_twice() {
    assert_eq!(kinds(&check_schedule(&printed_twice_plan())), [(ViolationKind::PrintedTwice, Some(7), Some(0))]);
}

#[test]
fn from_to_mismatch() {
    // The mismatched step prints nothing, so edge 6 is also missing.
    assert_eq!(kinds(&check_schedule(&from_to_mismatch_plan())), [(ViolationKind::FromToMismatch, Some(6), Some(6)), (ViolationKind::MissingEdge, None, Some(6))]);
}

#[test]
fn unsupported_start() {
    let r = check_schedule(&unsupported_plan());
    assert_eq!(kinds(&r), [(ViolationKind::Unsupported, Some(7), Some(7))]);
    assert_eq!(r.unsupported, 1);
}

#[test]
fn non_unit_orientation() {
    assert_eq!(kinds(&check_schedule(&non_unit_plan())), [(ViolationKind::BadOrientation, Some(0), Some(0))]);
}

#[test]
fn tilt_beyond_limit() {
    let r = check_schedule(&tilt_plan());
    assert_eq!(kinds(&r), [(ViolationKind::TiltExceeded, Some(6), Some(6))]);
    assert_eq!(r.bad_orientations, 1);
}

#[test]
fn collision_with_an_earlier_edge() {
    let r = check_schedule(&collision_edge_plan());
    assert_eq!(kinds(&r), [(ViolationKind::CollisionEdge, Some(3), Some(2))]);
    let v = &r.violations[0];
    assert_eq!(v.other_edge, Some(3));
    assert!(v.message.contains("collides with edge 3 printed at step 2"), "{}", v.message);
    let [x, _, z] = v.point.unwrap();
    // The farthest point of the rung inside the cone: on its rim, 10·tan 29.99° from the post.
    assert!((x - (10.0 - 10.0 * 29.99f64.to_radians().tan())).abs() < 1e-6 && (z - 10.0).abs() < 1e-9, "{:?}", v.point);
}

#[test]
fn self_collision() {
    assert_eq!(kinds(&check_schedule(&self_plan(true))), [(ViolationKind::CollisionSelf, Some(0), Some(0))]);
    // Leaning forwards instead, it is fine.
    let r = check_schedule(&self_plan(false));
    assert!(r.valid, "{:#?}", r.violations);
}

#[test]
fn platform_collision() {
    let r = check_schedule(&platform_plan(60.0));
    assert_eq!(kinds(&r), [(ViolationKind::CollisionPlatform, Some(0), Some(0))]);
    assert!(r.violations[0].point.unwrap()[2] < -5.0);
    assert!(check_schedule(&platform_plan(40.0)).valid);
}

#[test]
fn missing_edge_with_status_complete() {
    let r = check_schedule(&missing_plan());
    assert_eq!(kinds(&r), [(ViolationKind::MissingEdge, None, Some(6))]);
    assert_eq!(r.missing, 1);
}

#[test]
fn stuck_plan_must_list_its_missing_edges() {
    assert_eq!(kinds(&check_schedule(&stuck_plan(1))), [(ViolationKind::MissingEdge, None, Some(6))]);
    // Listing both makes an honest, valid but incomplete plan.
    let r = check_schedule(&stuck_plan(2));
    assert!(r.valid && !r.complete, "{:#?}", r.violations);
}

#[test]
fn status_contradictions() {
    let mut s = ladder();
    s.status = Status::Infeasible;
    s.unprinted = vec![Unprinted { edge: 2, reason: wireplan::schedule::Reason::CyclicCore }];
    let r = check_schedule(&s);
    assert_eq!(kinds(&r), [(ViolationKind::StatusMismatch, Some(2), Some(2)), (ViolationKind::StatusMismatch, None, None)]);
}

#[test]
fn out_of_range_and_bad_printer_never_panic() {
    let mut s = ladder();
    s.steps[3].edge = 99;
    assert_eq!(kinds(&check_schedule(&s)), [(ViolationKind::InvalidSchedule, None, None)]);
    let mut s = ladder();
    s.printer.nozzle.cone_half_angle_deg = 120.0;
    let r = check_schedule(&s);
    assert_eq!(kinds(&r), [(ViolationKind::BadPrinter, None, None)]);
}

#[test]
fn two_thousand_edges_check_quickly() {
    // A 20 × 100 grid of posts and rungs, 4 mm apart, printed layer by layer upwards.
    let (nx, nz, h) = (20usize, 50usize, 4.0);
    let id = |i: usize, k: usize| k * nx + i;
    let vertices: Vec<[f64; 3]> = (0..=nz).flat_map(|k| (0..nx).map(move |i| [i as f64 * h, 0.0, k as f64 * h])).collect();
    let mut edges = Vec::new();
    let mut s_steps = Vec::new();
    for k in 0..=nz {
        for i in 0..nx - 1 {
            s_steps.push(step(edges.len(), id(i, k), id(i + 1, k), UP));
            edges.push([id(i, k), id(i + 1, k)]);
        }
        if k < nz {
            for i in 0..nx {
                s_steps.push(step(edges.len(), id(i, k), id(i, k + 1), UP));
                edges.push([id(i, k), id(i, k + 1)]);
            }
        }
    }
    assert!(edges.len() >= 1900, "{}", edges.len());
    let mut s = Schedule::new(Status::Complete, Printer::default(), vertices, edges, vec![]);
    s.steps = s_steps;
    let t = std::time::Instant::now();
    let r = check_schedule(&s);
    let secs = t.elapsed().as_secs_f64();
    eprintln!("{} edges: {} pairs tested exactly in {secs:.3} s", r.edges, r.pairs_tested);
    // Posts 4 mm apart stay outside each other's cones (r = 4 > a·tan 30° for a ≤ 4) and
    // below the head: valid, with many pairs tested exactly.
    assert!(r.valid, "{:#?}", &r.violations[..r.violations.len().min(5)]);
    assert!(r.pairs_tested > 10_000, "{}", r.pairs_tested);
    assert!(secs < 10.0, "{} edges took {secs:.2} s", r.edges);
}

// The command line.

fn wireplan() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wireplan"))
}

fn write_plan(name: &str, s: &Schedule) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("check");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, s.to_json()).unwrap();
    path
}

#[test]
fn cli_exit_codes_and_output() {
    let ok = write_plan("cli-ladder", &ladder());
    let out = wireplan().arg("check").arg(&ok).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains(": valid: 7 edges, 7 steps"), "{text}");

    let bad = write_plan("cli-collision", &collision_edge_plan());
    let out = wireplan().arg("check").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("step 3: edge 2 (v1→v3) collides with edge 3 printed at step 2") && text.contains("[collision_edge]"), "{text}");
    assert!(text.contains("invalid, 1 violation(s)"), "{text}");

    let out = wireplan().args(["check", "--json"]).arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["valid"], false);
    assert_eq!(v["collisions"], 1);
    assert_eq!(v["violations"][0]["kind"], "collision_edge");
    assert_eq!(v["violations"][0]["step"], 3);
    assert_eq!(v["violations"][0]["other_edge"], 3);

    let garbage = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("check").join("garbage.json");
    std::fs::write(&garbage, "{ not json").unwrap();
    for path in [garbage, PathBuf::from("/nonexistent/plan.json")] {
        let out = wireplan().arg("check").arg(&path).output().unwrap();
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&path.display().to_string()), "{err}");
    }
}

// The cross-check with the independent Python reading of the rules.

/// An interpreter with numpy: `WIREPLAN_PYTHON`, else `python3`, else `/usr/bin/python3`.
/// None when `WIREPLAN_SKIP_PYTHON=1` (said on stderr); a clear failure when none has numpy.
pub fn python() -> Option<String> {
    if crate::common::skip("WIREPLAN_SKIP_PYTHON", "the cross-check with tests/contract/check_plan.py") {
        return None;
    }
    let candidates: Vec<String> = match std::env::var("WIREPLAN_PYTHON") {
        Ok(p) => vec![p],
        Err(_) => vec!["python3".into(), "/usr/bin/python3".into()],
    };
    for c in &candidates {
        if Command::new(c).args(["-c", "import numpy"]).output().is_ok_and(|o| o.status.success()) {
            return Some(c.clone());
        }
    }
    panic!(
        "the cross-check with tests/contract/check_plan.py needs Python 3 with numpy, and none of {candidates:?} has it: \
         install it (apt-get install python3-numpy, or pip install numpy) or point WIREPLAN_PYTHON at an interpreter that has it; \
         WIREPLAN_SKIP_PYTHON=1 skips this test"
    );
}

const CHECK_PLAN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/contract/check_plan.py");

/// The hand-made schedules both checkers judge. The stuck plan that forgets to list an
/// edge is not among them: check_plan.py does not read `unprinted` (it is run with
/// --allow-incomplete on plans that are not complete).
fn cross_check_cases() -> Vec<(&'static str, Schedule)> {
    vec![
        ("ladder", ladder()),
        ("tetrahedron", tetrahedron()),
        ("printed-twice", printed_twice_plan()),
        ("from-to-mismatch", from_to_mismatch_plan()),
        ("unsupported", unsupported_plan()),
        ("non-unit", non_unit_plan()),
        ("tilt", tilt_plan()),
        ("collision-edge", collision_edge_plan()),
        ("collision-self", self_plan(true)),
        ("self-leaning-forwards", self_plan(false)),
        ("collision-platform", platform_plan(60.0)),
        ("platform-clear", platform_plan(40.0)),
        ("missing-complete", missing_plan()),
        ("stuck-honest", stuck_plan(2)),
    ]
}

/// Runs `script` (check_plan.py or a copy of it) on `s`; its verdict, or `Err` when it
/// crashed or printed no verdict.
fn run_check_plan(py: &str, script: &Path, name: &str, s: &Schedule) -> Result<crate::common::Verdict, String> {
    // One file per script and case: the tests run in parallel.
    let stem = script.file_stem().unwrap().to_string_lossy();
    let path = write_plan(&format!("py-{stem}-{name}"), s);
    let mut cmd = Command::new(py);
    cmd.arg(script).arg(&path).arg("--platform-tol").arg(s.printer.platform_tolerance_mm.to_string());
    if s.status != Status::Complete {
        cmd.arg("--allow-incomplete");
    }
    crate::common::check_plan_verdict(&cmd.output().unwrap()).map_err(|e| format!("{name}: {e}"))
}

#[test]
fn python_contract_checker_agrees() {
    let Some(py) = python() else { return };
    let cases = cross_check_cases();
    let mut disagreements = Vec::new();
    for (name, s) in &cases {
        let ours = check_schedule(s);
        let theirs = run_check_plan(&py, Path::new(CHECK_PLAN), name, s).unwrap_or_else(|e| panic!("{e}"));
        if ours.valid != theirs.valid {
            disagreements.push(format!(
                "{name}: wireplan check says valid = {}, check_plan.py says valid = {}\n  ours: {:?}\n  theirs: {:?}",
                ours.valid,
                theirs.valid,
                kinds(&ours),
                theirs.errors
            ));
        }
    }
    assert!(cases.iter().filter(|(_, s)| check_schedule(s).valid).count() >= 4);
    assert!(cases.iter().filter(|(_, s)| !check_schedule(s).valid).count() >= 8);
    assert!(disagreements.is_empty(), "{}", disagreements.join("\n"));
}

/// A copy of check_plan.py broken two ways, in a temporary folder: with a syntax error, and
/// failing at run time on its first step (a traceback, exit 1, as an invalid verdict
/// exits). Neither is a verdict: each case of the cross-check is reported as a crash,
/// never as "invalid" (which would agree with every rejection).
#[test]
fn a_crashing_check_plan_is_a_crash_not_a_verdict() {
    let Some(py) = python() else { return };
    let original = std::fs::read_to_string(CHECK_PLAN).unwrap();
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("check").join("broken-check-plan");
    std::fs::create_dir_all(&dir).unwrap();
    let anchor = "    for i, s in enumerate(steps):\n";
    assert!(original.contains(anchor) && original.contains("def main():\n"));
    let broken = [
        ("syntax-error.py", original.replacen("def main():\n", "def main(:\n", 1), "SyntaxError"),
        ("raises.py", original.replacen(anchor, &format!("{anchor}        raise RuntimeError('deliberately broken copy')\n"), 1), "RuntimeError: deliberately broken copy"),
    ];
    for (file, text, signature) in broken {
        let script = dir.join(file);
        std::fs::write(&script, text).unwrap();
        for (name, s) in cross_check_cases().iter().filter(|(_, s)| !s.steps.is_empty()) {
            let e = run_check_plan(&py, &script, name, s).expect_err(&format!("{file} on {name}: a verdict from a broken checker"));
            assert!(e.contains("crashed or gave no verdict") && e.contains(signature), "{file} on {name}: {e}");
        }
    }
    // An intact copy in the same folder, on the same plans, gives verdicts of both kinds:
    // the copies fail by their breakage, not by where they lie.
    let intact = dir.join("intact.py");
    std::fs::write(&intact, &original).unwrap();
    let verdicts: Vec<bool> =
        cross_check_cases().iter().map(|(name, s)| run_check_plan(&py, &intact, name, s).unwrap_or_else(|e| panic!("{e}")).valid).collect();
    assert!(verdicts.contains(&true) && verdicts.contains(&false), "{verdicts:?}");
}
