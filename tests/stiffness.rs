//! The stiffness analysis (issue 16) held to its Definitions: the analytic cantilever under
//! self-weight (wL⁴/8EI, gravity tilted by the platform pose) and under a tip load
//! (PL³/3EI); agreement with OpenSeesPy (tests/contract/opensees_frame.py, the oracle; see
//! `WIREPLAN_OPENSEES_PYTHON`, `WIREPLAN_SKIP_OPENSEES`) on the cantilever and on five steps
//! of plans of a shared mesh and a shared frame; refusal of bad materials naming the key;
//! a mechanism reported, not a panic; `check` finding altered figures; `--stiffness off`
//! leaving the plan as it was.

use std::io::Write;
use std::process::{Command, Stdio};

use glam::DVec3;
use serde_json::{json, Value};
use wireplan::schedule::{PlatformAngles, StiffnessMaterial};
use wireplan::stiffness::{analyse, gravity, material_from_profile, StiffnessError};
use wireplan::{Printer, Schedule, Status, Step};

fn wireplan() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wireplan"))
}

const PLA: StiffnessMaterial = StiffnessMaterial { youngs_modulus_mpa: 3500.0, shear_modulus_mpa: 1296.0, weight_n_mm3: 1.2164e-5, diameter_mm: 0.8 };

fn ei(m: &StiffnessMaterial) -> f64 {
    m.youngs_modulus_mpa * std::f64::consts::PI * m.diameter_mm.powi(4) / 64.0
}

/// A vertical cantilever of `n` strands, length `l`, printed bottom up at pose `pose`;
/// then one strand from its tip sideways, drawn with the nozzle along +x at another pose.
fn cantilever(n: usize, l: f64, pose: PlatformAngles) -> Schedule {
    let mut verts: Vec<[f64; 3]> = (0..=n).map(|i| [0.0, 0.0, l * i as f64 / n as f64]).collect();
    verts.push([5.0, 0.0, l]);
    let mut edges: Vec<[usize; 2]> = (0..n).map(|i| [i, i + 1]).collect();
    edges.push([n, n + 1]);
    let mut s = Schedule::new(Status::Complete, Printer::default(), verts, edges, vec![]);
    for i in 0..n {
        s.steps.push(Step { edge: i, from: i, to: i + 1, orientation: [0.0, 0.0, 1.0], strip: 0, platform: pose });
    }
    s.steps.push(Step { edge: n, from: n, to: n + 1, orientation: [1.0, 0.0, 0.0], strip: 1, platform: PlatformAngles { b_deg: -90.0, c_deg: 0.0 } });
    s
}

#[test]
fn gravity_follows_the_platform_pose() {
    let g = gravity(PlatformAngles { b_deg: 0.0, c_deg: 0.0 });
    assert!((g - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
    // Tilted by 90° about machine Y, gravity runs along the model's +x.
    let g = gravity(PlatformAngles { b_deg: 90.0, c_deg: 0.0 });
    assert!((g - DVec3::X).length() < 1e-12, "{g}");
    // Then turned by 90° about z: model −y.
    let g = gravity(PlatformAngles { b_deg: 90.0, c_deg: 90.0 });
    assert!((g - DVec3::new(0.0, -1.0, 0.0)).length() < 1e-12, "{g}");
}

#[test]
fn cantilever_self_weight_and_tip_load_match_beam_theory() {
    let (n, l) = (60, 40.0);
    let s = cantilever(n, l, PlatformAngles { b_deg: 90.0, c_deg: 0.0 });
    let rep = analyse(&s, &PLA).unwrap();
    let w = PLA.weight_n_mm3 * std::f64::consts::PI * 0.8 * 0.8 / 4.0;
    let want = w * l.powi(4) / (8.0 * ei(&PLA));
    let got = rep.per_step[n - 1].max_deflection_mm;
    assert!((got - want).abs() <= 0.01 * want, "self-weight tip {got} mm, wL⁴/8EI = {want} mm");
    // The sideways strand starts anew at the tip (pose change): compliance L³/3EI.
    let tip = rep.per_step[n].start_compliance_mm_per_n.expect("a start compliance");
    let want = l.powi(3) / (3.0 * ei(&PLA));
    assert!((tip - want).abs() <= 1e-6 * want, "tip compliance {tip}, L³/3EI = {want}");
    // Along the strip nothing starts anew, and nothing closes onto printed wire.
    assert_eq!(rep.per_step[1].start_compliance_mm_per_n, None);
    assert_eq!(rep.per_step[1].end_compliance_mm_per_n, None);
    // The first strand starts on the platform: 0.
    assert_eq!(rep.per_step[0].start_compliance_mm_per_n, Some(0.0));
    assert_eq!(rep.worst_step, Some(n));
    // Upright, gravity is axial: the deflection is the (tiny) axial shortening.
    let up = analyse(&cantilever(n, l, PlatformAngles::default()), &PLA).unwrap();
    assert!(up.per_step[n - 1].max_deflection_mm < 1e-3 * got);
}

#[test]
fn bad_material_is_refused_naming_the_key() {
    let mut m = PLA;
    m.youngs_modulus_mpa = 0.0;
    let e = analyse(&cantilever(3, 10.0, PlatformAngles::default()), &m).unwrap_err();
    assert!(e.to_string().contains("material.youngs_modulus_mpa"), "{e}");
    let mut m = PLA;
    m.diameter_mm = 0.0;
    let e = analyse(&cantilever(3, 10.0, PlatformAngles::default()), &m).unwrap_err();
    assert!(e.to_string().contains("material.diameter_mm"), "{e}");
    let base = Printer::default().to_toml();
    for (key, line) in [("material.youngs_modulus_mpa", "youngs_modulus_mpa = -1.0"), ("material.diameter_mm", "diameter_mm = 0.0"), ("material.shear_modulus_mpa", "shear_modulus_mpa = 0.0")] {
        let e = Printer::from_toml(&format!("{base}\n[material]\n{line}\n")).unwrap_err().to_string();
        assert!(e.contains(key), "{e}");
    }
    let p = Printer::from_toml(&format!("{base}\n[material]\nyoungs_modulus_mpa = 2000.0\n")).unwrap();
    let m = material_from_profile(&p);
    assert_eq!((m.youngs_modulus_mpa, m.shear_modulus_mpa, m.diameter_mm), (2000.0, 1296.0, 0.8));
}

#[test]
fn a_mechanism_is_reported_not_a_panic() {
    // Step 1 prints a strand floating in the air, joined to nothing.
    let verts = vec![[0.0, 0.0, 0.0], [0.0, 0.0, 10.0], [5.0, 0.0, 20.0], [5.0, 0.0, 30.0]];
    let mut s = Schedule::new(Status::Complete, Printer::default(), verts, vec![[0, 1], [2, 3]], vec![]);
    let up = [0.0, 0.0, 1.0];
    s.steps.push(Step { edge: 0, from: 0, to: 1, orientation: up, strip: 0, platform: Default::default() });
    s.steps.push(Step { edge: 1, from: 2, to: 3, orientation: up, strip: 1, platform: Default::default() });
    match analyse(&s, &PLA) {
        Err(StiffnessError::Mechanism { step: 1, vertex: Some(2 | 3) }) => {}
        other => panic!("{other:?}"),
    }
    // A zero-length strand is refused too.
    s.vertices[3] = s.vertices[2];
    assert!(matches!(analyse(&s, &PLA), Err(StiffnessError::Degenerate { step: 1, .. })));
}

/// The interpreter with OpenSeesPy: `WIREPLAN_OPENSEES_PYTHON`, else the project's
/// `.venv-opensees`. `None` when `WIREPLAN_SKIP_OPENSEES=1`; a clear failure when missing.
fn opensees_python() -> Option<String> {
    if crate::common::skip("WIREPLAN_SKIP_OPENSEES", "the comparison with OpenSeesPy") {
        return None;
    }
    let py = std::env::var("WIREPLAN_OPENSEES_PYTHON").unwrap_or_else(|_| format!("{}/.venv-opensees/bin/python", env!("CARGO_MANIFEST_DIR")));
    let ok = Command::new(&py).args(["-c", "import openseespy.opensees"]).output().map(|o| o.status.success()).unwrap_or(false);
    if !ok {
        panic!("no Python with openseespy at {py}: run `python3 -m venv .venv-opensees && .venv-opensees/bin/pip install openseespy` (as .ci/run does), set WIREPLAN_OPENSEES_PYTHON, or WIREPLAN_SKIP_OPENSEES=1 to skip");
    }
    Some(py)
}

/// The translations OpenSees computes for the structure of steps `0..n` of `s` under each
/// case of nodal loads.
fn opensees(py: &str, s: &Schedule, m: &StiffnessMaterial, n: usize, cases: &[Vec<(usize, DVec3)>]) -> Vec<Vec<DVec3>> {
    let pi = std::f64::consts::PI;
    let d = m.diameter_mm;
    let tol = s.printer.platform_tolerance_mm;
    let doc = json!({
        "nodes": s.vertices,
        "fixed": s.vertices.iter().map(|v| v[2] <= tol).collect::<Vec<_>>(),
        "elements": s.steps[..n].iter().map(|st| [st.from, st.to]).collect::<Vec<_>>(),
        "E": m.youngs_modulus_mpa, "G": m.shear_modulus_mpa,
        "A": pi * d * d / 4.0, "Iy": pi * d.powi(4) / 64.0, "Iz": pi * d.powi(4) / 64.0, "J": pi * d.powi(4) / 32.0,
        "cases": cases.iter().map(|c| c.iter().map(|(v, f)| json!([v, f.x, f.y, f.z])).collect::<Vec<_>>()).collect::<Vec<_>>(),
    });
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/contract/opensees_frame.py");
    let mut child = Command::new(py).arg(script).stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    child.stdin.take().unwrap().write_all(doc.to_string().as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().find(|l| l.starts_with('{')).unwrap_or_else(|| panic!("opensees_frame.py printed no JSON: {text}{}", String::from_utf8_lossy(&out.stderr)));
    let v: Value = serde_json::from_str(line).unwrap();
    assert!(out.status.success(), "OpenSees failed: {v}");
    v["translations"].as_array().unwrap().iter().map(|c| c.as_array().unwrap().iter().map(|t| DVec3::new(t[0].as_f64().unwrap(), t[1].as_f64().unwrap(), t[2].as_f64().unwrap())).collect()).collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6_f64.max(0.01 * a.abs().max(b.abs()))
}

/// Steps `ks` of `s`: wireplan's figures against OpenSees's (self-weight of S_k lumped half
/// on each end, along the tilted gravity; unit loads along −orientation in S_{k−1}).
fn agree_with_opensees(py: &str, s: &Schedule, ks: &[usize]) {
    let rep = s.stiffness.as_ref().expect("the schedule has stiffness figures");
    let m = rep.material;
    let area = std::f64::consts::PI * m.diameter_mm * m.diameter_mm / 4.0;
    let tol = s.printer.platform_tolerance_mm;
    let mut compared = (0, 0);
    for &k in ks {
        let st = &s.steps[k];
        let g = gravity(st.platform);
        let mut weight = vec![DVec3::ZERO; s.vertices.len()];
        for p in &s.steps[..=k] {
            let w = 0.5 * m.weight_n_mm3 * area * DVec3::from(s.vertices[p.from]).distance(DVec3::from(s.vertices[p.to]));
            weight[p.from] += w * g;
            weight[p.to] += w * g;
        }
        let case: Vec<(usize, DVec3)> = weight.iter().enumerate().filter(|(v, w)| w.length() > 0.0 && s.vertices[*v][2] > tol).map(|(v, w)| (v, *w)).collect();
        let u = &opensees(py, s, &m, k + 1, &[case])[0];
        let max = u.iter().map(|t| t.length()).fold(0.0, f64::max);
        let ours = rep.per_step[k].max_deflection_mm;
        assert!(close(ours, max), "step {k}: self-weight deflection {ours} mm, OpenSees {max} mm");
        compared.0 += 1;
        let down = -DVec3::from(st.orientation);
        for (v, c) in [(st.from, rep.per_step[k].start_compliance_mm_per_n), (st.to, rep.per_step[k].end_compliance_mm_per_n)] {
            let Some(c) = c else { continue };
            if s.vertices[v][2] <= tol {
                assert_eq!(c, 0.0);
                continue;
            }
            let u = &opensees(py, s, &m, k, &[vec![(v, down)]])[0];
            assert!(close(c, u[v].length()), "step {k}: compliance at v{v} {c} mm/N, OpenSees {} mm/N", u[v].length());
            compared.1 += 1;
        }
    }
    assert!(compared.0 == ks.len() && compared.1 >= 1, "compared {compared:?}");
}

#[test]
fn cantilever_agrees_with_opensees() {
    let Some(py) = opensees_python() else { return };
    let (n, l) = (20, 30.0);
    let mut s = cantilever(n, l, PlatformAngles { b_deg: 90.0, c_deg: 0.0 });
    s.stiffness = Some(analyse(&s, &PLA).unwrap());
    agree_with_opensees(&py, &s, &[n - 1, n]);
}

/// Plans `args` with the CLI (`--stiffness report`) and returns the schedule.
fn plan_cli(args: &[&str], name: &str) -> Schedule {
    let out = std::env::temp_dir().join(format!("wireplan-stiffness-{}-{name}.json", std::process::id()));
    let o = wireplan().arg("plan").args(args).args(["--stiffness", "report", "-q", "-o"]).arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = Schedule::from_json(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let _ = std::fs::remove_file(&out);
    s
}

/// Five steps spread over the plan, each with a touch compliance where there is one.
fn five_steps(s: &Schedule) -> Vec<usize> {
    let rep = s.stiffness.as_ref().unwrap();
    let with: Vec<usize> = (0..s.steps.len()).filter(|&k| {
        let p = rep.per_step[k];
        [p.start_compliance_mm_per_n, p.end_compliance_mm_per_n].into_iter().flatten().any(|c| c > 0.0)
    }).collect();
    assert!(with.len() >= 5, "only {} steps touch printed wire", with.len());
    (0..5).map(|i| with[(i * (with.len() - 1)) / 4]).collect()
}

#[test]
fn plans_of_a_shared_mesh_and_frame_agree_with_opensees() {
    let Some(py) = opensees_python() else { return };
    let mesh = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/meshes/bunny_tri_200f.obj");
    let s = plan_cli(&[mesh, "--height", "80"], "bunny");
    assert_eq!(s.stiffness.as_ref().unwrap().material, material_from_profile(&s.printer));
    agree_with_opensees(&py, &s, &five_steps(&s));
    let frame = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/frames/semi_sphere.json");
    let s = plan_cli(&[frame], "frame");
    // The frame's own material: 350 kN/cm² = 3500 MPa, 240 kN/cm² = 2400 MPa, a 0.3 cm rod.
    let m = s.stiffness.as_ref().unwrap().material;
    assert!((m.shear_modulus_mpa - 2400.0).abs() < 1e-9 && (m.diameter_mm - 3.0).abs() < 1e-9, "{m:?}");
    agree_with_opensees(&py, &s, &five_steps(&s));
}

#[test]
fn check_recomputes_the_figures_and_finds_a_change() {
    let mesh = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/meshes/bunny_tri_200f.obj");
    let s = plan_cli(&[mesh, "--height", "80"], "check");
    let r = wireplan::check_schedule(&s);
    assert!(r.valid, "{:?}", r.violations);
    let mut bad = s.clone();
    let rep = bad.stiffness.as_mut().unwrap();
    let k = rep.per_step.iter().position(|p| p.end_compliance_mm_per_n.is_some_and(|c| c > 0.0)).unwrap();
    rep.per_step[k].end_compliance_mm_per_n = rep.per_step[k].end_compliance_mm_per_n.map(|c| c * 1.01);
    let r = wireplan::check_schedule(&bad);
    assert!(!r.valid && r.violations.iter().any(|v| v.kind == wireplan::check::ViolationKind::StiffnessMismatch && v.step == Some(k)), "{:?}", r.violations);
    let mut bad = s.clone();
    bad.stiffness.as_mut().unwrap().p95_touch_compliance_mm_per_n = Some(123.0);
    assert!(!wireplan::check_schedule(&bad).valid);
}

#[test]
fn stiffness_off_leaves_the_plan_as_it_was() {
    let mesh = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/meshes/bunny_tri_200f.obj");
    let dir = std::env::temp_dir();
    let (a, b) = (dir.join(format!("wp-off-{}.json", std::process::id())), dir.join(format!("wp-rep-{}.json", std::process::id())));
    for (mode, path) in [("off", &a), ("report", &b)] {
        let o = wireplan().args(["plan", mesh, "--height", "80", "-q", "--stiffness", mode, "-o"]).arg(path).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let off = std::fs::read_to_string(&a).unwrap();
    assert!(!off.contains("\"stiffness\""));
    let mut rep: Value = serde_json::from_str(&std::fs::read_to_string(&b).unwrap()).unwrap();
    rep.as_object_mut().unwrap().remove("stiffness");
    let off: Value = serde_json::from_str(&off).unwrap();
    // A bad --max-touch-compliance is refused.
    let o = wireplan().args(["plan", mesh, "--height", "80", "-q", "--max-touch-compliance", "-1", "-o"]).arg(&a).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(rep == off, "report changed more than the stiffness object");
    let _ = (std::fs::remove_file(&a), std::fs::remove_file(&b));
}

/// Plans `input` (extra `args`) with `--stiffness MODE` into a plan JSON and G-code of its
/// own; returns the schedule and both paths.
fn plan_mode(input: &str, args: &[&str], mode: &str, name: &str) -> (Schedule, std::path::PathBuf, std::path::PathBuf) {
    let dir = std::env::temp_dir();
    let (json, gc) = (dir.join(format!("wp-mode-{}-{name}-{mode}.json", std::process::id())), dir.join(format!("wp-mode-{}-{name}-{mode}.gcode", std::process::id())));
    let o = wireplan().arg("plan").arg(input).args(args).args(["-q", "--stiffness", mode, "-o"]).arg(&json).arg("--gcode").arg(&gc).output().unwrap();
    assert!(o.status.success(), "{name} {mode}: {}", String::from_utf8_lossy(&o.stderr));
    (Schedule::from_json(&std::fs::read_to_string(&json).unwrap()).unwrap(), json, gc)
}

#[test]
fn order_lowers_the_p95_touch_compliance_and_plans_stay_checked() {
    let mesh = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/meshes/bunny_tri_200f.obj");
    let frame = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/frames/semi_sphere.json");
    let py = crate::check::python();
    for (name, input, args) in [("bunny", mesh, &["--height", "80"][..]), ("semi_sphere", frame, &[][..])] {
        let (report, report_json, report_gc) = plan_mode(input, args, "report", name);
        let _ = (std::fs::remove_file(&report_json), std::fs::remove_file(&report_gc));
        let (order, json, gc) = plan_mode(input, args, "order", name);
        assert_eq!(order.status, Status::Complete, "{name}");
        assert_eq!(order.steps.len(), report.steps.len(), "{name}");
        let (a, b) = (report.stiffness.as_ref().unwrap().p95_touch_compliance_mm_per_n.unwrap(), order.stiffness.as_ref().unwrap().p95_touch_compliance_mm_per_n.unwrap());
        assert!(b <= 0.75 * a, "{name}: p95 touch compliance {b} mm/N with order, {a} with report");
        let r = wireplan::check_schedule(&order);
        assert!(r.valid, "{name}: {:?}", r.violations);
        let o = wireplan().arg("simulate").arg(&gc).arg("--plan").arg(&json).output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{name}: simulate: {}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
        if let Some(py) = &py {
            let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/contract/check_plan.py");
            let o = Command::new(py).arg(script).arg(&json).arg("--platform-tol").arg(order.printer.platform_tolerance_mm.to_string()).output().unwrap();
            let v = crate::common::check_plan_verdict(&o).unwrap();
            assert!(v.valid, "{name}: check_plan.py: {:?}", v.errors);
        }
        let _ = (std::fs::remove_file(&json), std::fs::remove_file(&gc));
    }
}

#[test]
fn max_touch_compliance_warns_in_the_schedule() {
    let mesh = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/meshes/bunny_tri_200f.obj");
    let (order, json, gc) = plan_mode(mesh, &["--height", "80"], "order", "max");
    let p95 = order.stiffness.as_ref().unwrap().p95_touch_compliance_mm_per_n.unwrap();
    let x = format!("{}", p95 * 0.5);
    let dir = std::env::temp_dir().join(format!("wp-max-{}.json", std::process::id()));
    let o = wireplan().args(["plan", mesh, "--height", "80", "-q", "--stiffness", "order", "--max-touch-compliance", &x, "-o"]).arg(&dir).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = Schedule::from_json(&std::fs::read_to_string(&dir).unwrap()).unwrap();
    assert!(wireplan::check_schedule(&s).valid);
    let rep = s.stiffness.as_ref().unwrap();
    let over = rep.per_step.iter().filter(|p| [p.start_compliance_mm_per_n, p.end_compliance_mm_per_n].into_iter().flatten().any(|c| c > p95 * 0.5)).count();
    let over_before = order.stiffness.as_ref().unwrap().per_step.iter().filter(|p| [p.start_compliance_mm_per_n, p.end_compliance_mm_per_n].into_iter().flatten().any(|c| c > p95 * 0.5)).count();
    // Avoided where the open orientations allow: no more steps over X than without it.
    assert!(over <= over_before, "{over} steps over {x} mm/N with the maximum, {over_before} without");
    let w = s.warnings.as_ref().map(|w| w.iter().filter(|w| w.kind == wireplan::mesh::WarningKind::TouchCompliance).count()).unwrap_or(0);
    assert_eq!(w, usize::from(over > 0), "{:?}", s.warnings);
    let _ = (std::fs::remove_file(&json), std::fs::remove_file(&gc), std::fs::remove_file(&dir));
}
