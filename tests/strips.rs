//! The long strips of issue 15 against the paper's: edges per extrusion start counted in
//! the G-code on shared meshes, every long-strip plan through `wireplan check`, `wireplan
//! simulate` and contract/check_plan.py, the total rotation within 1.2× the paper's
//! strips, and `--strips paper` reproducing the plans pinned before the long rule.

use std::path::{Path, PathBuf};
use std::process::Command;

use wireplan::Schedule;

/// Extruding moves (`G0`/`G1` with E > 0) that follow a non-extruding move, or come first.
fn gcode_starts(gcode: &str) -> usize {
    let mut starts = 0;
    let mut extruding = false;
    for line in gcode.lines() {
        let code = line.split(';').next().unwrap_or("").trim();
        let mut words = code.split_whitespace();
        let Some(g) = words.next() else { continue };
        if g != "G0" && g != "G1" {
            continue;
        }
        let e = words.find_map(|w| w.strip_prefix('E').and_then(|v| v.parse::<f64>().ok())).unwrap_or(0.0);
        if e > 0.0 {
            starts += usize::from(!extruding);
            extruding = true;
        } else {
            extruding = false;
        }
    }
    starts
}

#[test]
fn starts_are_counted_after_non_extruding_moves() {
    let g = "G0 X1 ; travel\nG1 X2 E1\nG4 P500 ; cool\nG1 X3 E1\nG0 Z2 ; lift\nG1 X4 E0.5\nG1 X5 E1\n";
    assert_eq!(gcode_starts(g), 2);
    assert_eq!(gcode_starts("G1 X1 E1\nG1 X2 E1\n"), 1);
    assert_eq!(gcode_starts("G0 X1\n"), 0);
}

/// A folder of this test's own for plans and G-code.
fn dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wp-strips-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Plans a shared mesh at 80 mm with `--strips rule` and its G-code; the schedule, the
/// plan's path, the G-code's path and its text.
fn plan(d: &Path, mesh: &str, rule: &str) -> (Schedule, PathBuf, PathBuf, String) {
    let src = format!("{}/tests/data/meshes/{mesh}.obj", env!("CARGO_MANIFEST_DIR"));
    let json = d.join(format!("{mesh}.{rule}.plan.json"));
    let gcode = d.join(format!("{mesh}.{rule}.gcode"));
    let out = Command::new(env!("CARGO_BIN_EXE_wireplan"))
        .args(["plan", &src, "--height", "80", "-q", "--strips", rule, "-o"])
        .arg(&json)
        .arg("--gcode")
        .arg(&gcode)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{mesh} --strips {rule}: {}", String::from_utf8_lossy(&out.stderr));
    let s = wireplan::io::read_schedule(&json).unwrap();
    let text = std::fs::read_to_string(&gcode).unwrap();
    (s, json, gcode, text)
}

/// `wireplan check`, `wireplan simulate` and check_plan.py on a plan and its G-code.
fn assert_passes(mesh: &str, json: &Path, gcode: &Path, s: &Schedule) {
    let bin = env!("CARGO_BIN_EXE_wireplan");
    let check = Command::new(bin).arg("check").arg(json).output().unwrap();
    assert!(check.status.success(), "{mesh}: wireplan check: {}", String::from_utf8_lossy(&check.stdout));
    let sim = Command::new(bin).arg("simulate").arg(gcode).arg("--plan").arg(json).output().unwrap();
    assert!(sim.status.success(), "{mesh}: wireplan simulate: {}", String::from_utf8_lossy(&sim.stdout));
    if let Some(py) = crate::check::python() {
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/contract/check_plan.py");
        let out = Command::new(&py).arg(script).arg(json).args(["--platform-tol", &s.printer.platform_tolerance_mm.to_string()]).output().unwrap();
        let v = crate::common::check_plan_verdict(&out).unwrap_or_else(|e| panic!("{mesh}: {e}"));
        assert!(v.valid, "{mesh}: check_plan.py: {:?}\n{}", v.errors, v.figures);
    }
}

/// On each mesh: edges per G-code extrusion start of the long strips at least `min`, the
/// plan complete and passing all three checkers, its rotation at most 1.2× the paper
/// strips' and its starts fewer.
fn long_strips_on(test: &str, meshes: &[&str], min: f64) {
    let d = dir(test);
    for mesh in meshes {
        let (paper, _, _, paper_text) = plan(&d, mesh, "paper");
        let paper_starts = gcode_starts(&paper_text);
        let (long, json, gcode, text) = plan(&d, mesh, "long");
        assert_eq!(long.status, wireplan::Status::Complete, "{mesh}");
        // One way of the long rule, named (not the fallback to the paper's strips).
        let rule = long.stats.strip_rule.as_deref().unwrap_or("");
        assert!(rule.starts_with("long ("), "{mesh}: strip rule {rule:?}");
        assert_eq!(long.stats.strip_pose_breaks, Some(0), "{mesh}: a strip broke its pose");
        assert_passes(mesh, &json, &gcode, &long);
        let starts = gcode_starts(&text);
        let per = long.steps.len() as f64 / starts as f64;
        assert!(per >= min, "{mesh}: {} edges in {starts} extrusion starts ({per:.2} per start, want at least {min})", long.steps.len());
        assert!(starts < paper_starts, "{mesh}: {starts} starts, the paper's strips {paper_starts}");
        let (r, rp) = (long.stats.total_rotation_deg.unwrap(), paper.stats.total_rotation_deg.unwrap());
        assert!(r <= 1.2 * rp, "{mesh}: rotation {r}° against the paper strips' {rp}°");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn long_strips_on_quad_meshes() {
    long_strips_on("quad", &["bunny_quad_im60", "spot_control_mesh"], 2.5);
}

#[test]
fn long_strips_on_triangle_meshes() {
    long_strips_on("tri", &["bunny_tri_200f", "bunny_tri_iso"], 6.0);
}

/// The plan hashes pinned in tests/pinned.rs before the long rule, when the paper's strips
/// were the only ones: `--strips paper` must give them byte for byte.
#[test]
fn paper_strips_reproduce_the_plans_of_before() {
    let pins: &[(&str, u64)] = &[
        ("tests/data/meshes/blub_control_mesh.obj", 0xeaaaa30b0dd7be81),
        ("tests/data/meshes/bunny_quad_im60.obj", 0xda4e95a36dbdd9c5),
        ("tests/data/meshes/bunny_tri_200f.obj", 0x6acdcf781d47a71b),
        ("tests/data/meshes/bunny_tri_iso.obj", 0x42d216f0e50c3c8c),
        ("tests/data/meshes/fandisk_quad_im100.obj", 0x422ae102aca1b9ad),
        ("tests/data/meshes/icosphere_642v.obj", 0x65ff3e567d863e15),
        ("tests/data/meshes/penguin_control_mesh.obj", 0x04194dec57153759),
        ("tests/data/meshes/spot_control_mesh.obj", 0x5fc2a1260d1b4fb1),
        ("tests/data/frames/simple_frame.json", 0xf045aafdc4073555),
        ("tests/data/frames/four-frame.json", 0xd2fcae9ca9e5a3e0),
    ];
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut wrong = Vec::new();
    for &(file, want) in pins {
        let got = crate::pinned::fnv1a64(&crate::pinned::plan_in(root, &[file, "--height", "80", "--strips", "paper"]));
        if got != want {
            wrong.push(format!("{file}: 0x{got:016x}, before 0x{want:016x}"));
        }
    }
    assert!(wrong.is_empty(), "--strips paper changed plans:\n{}", wrong.join("\n"));
}

#[test]
fn an_unknown_strip_rule_is_refused() {
    let out = Command::new(env!("CARGO_BIN_EXE_wireplan")).args(["plan", "--strips", "longest"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("longest"));
}

/// Generated meshes whose paper strips never turn the platform (a flat torus, a tube):
/// the budget of 1.2× the paper's rotation is 0°, so the long strips must keep every
/// strand vertical too. The guarded ways of the long rule do, with at least 2.5 edges per
/// start, and the plans pass all three checkers.
#[test]
fn long_strips_without_turning_where_the_paper_never_turns() {
    use wireplan::collide::CollideOptions;
    use wireplan::pipeline::{self, Input, LoadOptions};
    use wireplan::plan::{PlanOptions, StripRule};
    use wireplan::recover::RecoverOptions;
    let d = dir("unturned");
    let cases = [
        ("torus flat 16x8", wireplan::generate::torus(20.0, 8.0, 16, 8, false), Some(30.0)),
        ("tube 12x6", wireplan::generate::tube(15.0, 40.0, 12, 6), None),
    ];
    for (name, raw, height) in cases {
        let l = pipeline::load(Input::Raw { mesh: raw, name: name.to_string() }, &LoadOptions { up: Some(wireplan::UpAxis::PosZ), height_mm: height, ..Default::default() }).unwrap();
        let plan = |strips| pipeline::plan(&l, &PlanOptions { strips, ..PlanOptions::default() }, &RecoverOptions::default(), &CollideOptions::default()).unwrap().schedule;
        let (paper, long) = (plan(StripRule::Paper), plan(StripRule::Long));
        assert_eq!(paper.stats.total_rotation_deg, Some(0.0), "{name}: the case needs a paper plan that never turns");
        assert_eq!(long.status, wireplan::Status::Complete, "{name}");
        assert_eq!(long.stats.total_rotation_deg, Some(0.0), "{name}: the long strips turn the platform");
        assert!(long.stats.strip_rule.as_deref().is_some_and(|r| r.contains("guarded")), "{name}: {:?}", long.stats.strip_rule);
        let text = wireplan::output::gcode_text(&long).unwrap();
        let starts = gcode_starts(&text);
        let per = long.steps.len() as f64 / starts as f64;
        assert!(per >= 2.5, "{name}: {} edges in {starts} starts ({per:.2} per start)", long.steps.len());
        assert!(starts < gcode_starts(&wireplan::output::gcode_text(&paper).unwrap()), "{name}");
        let stem = name.replace(' ', "_");
        let (json, gcode) = (d.join(format!("{stem}.plan.json")), d.join(format!("{stem}.gcode")));
        std::fs::write(&json, serde_json::to_string(&long).unwrap()).unwrap();
        std::fs::write(&gcode, &text).unwrap();
        assert_passes(name, &json, &gcode, &long);
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 15's bars on generated meshes of the success benchmark, planned as the bench does
/// (pipeline defaults, +z up): random polygon mesh #5 (38 quads, 52 triangles) at least 6
/// edges per G-code extrusion start, #4 (mostly quads) at least 2.5, both with runs joined,
/// at most 1.2× the paper strips' rotation and passing all three checkers; and the
/// tetrahedron at the fewest starts any order allows (its four odd vertices need two).
#[test]
fn long_strips_meet_the_bars_on_generated_meshes() {
    use wireplan::collide::CollideOptions;
    use wireplan::generate as g;
    use wireplan::pipeline::{self, Input, LoadOptions};
    use wireplan::plan::{PlanOptions, StripRule};
    use wireplan::recover::RecoverOptions;
    let d = dir("generated");
    let cases = [
        ("random polygon mesh #5", g::random_polygon_mesh(5, 8, 8.0, 0.4, 0.3), None, 6.0),
        ("random polygon mesh #4", g::random_polygon_mesh(4, 8, 8.0, 0.4, 0.3), None, 2.5),
        ("tetrahedron", g::tetrahedron(30.0), Some(80.0), 3.0),
    ];
    for (name, raw, height, min) in cases {
        let l = pipeline::load(Input::Raw { mesh: raw, name: name.to_string() }, &LoadOptions { up: Some(wireplan::UpAxis::PosZ), height_mm: height, ..Default::default() }).unwrap();
        let plan = |strips| pipeline::plan(&l, &PlanOptions { strips, ..PlanOptions::default() }, &RecoverOptions::default(), &CollideOptions::default()).unwrap().schedule;
        let (paper, long) = (plan(StripRule::Paper), plan(StripRule::Long));
        assert_eq!(long.status, wireplan::Status::Complete, "{name}");
        let text = wireplan::output::gcode_text(&long).unwrap();
        let starts = gcode_starts(&text);
        let per = long.steps.len() as f64 / starts as f64;
        assert!(per >= min, "{name}: {} edges in {starts} starts ({per:.2} per start, want at least {min})", long.steps.len());
        let (r, rp) = (long.stats.total_rotation_deg.unwrap(), paper.stats.total_rotation_deg.unwrap());
        assert!(r <= 1.2 * rp, "{name}: rotation {r}° against the paper strips' {rp}°");
        if name.starts_with("random") {
            assert!(long.stats.strip_joins.is_some_and(|j| j > 0), "{name}: no run joined");
        }
        let stem = name.replace([' ', '#'], "_");
        let (json, gcode) = (d.join(format!("{stem}.plan.json")), d.join(format!("{stem}.gcode")));
        std::fs::write(&json, serde_json::to_string(&long).unwrap()).unwrap();
        std::fs::write(&gcode, &text).unwrap();
        assert_passes(name, &json, &gcode, &long);
    }
    let _ = std::fs::remove_dir_all(&d);
}
