//! The planner end to end: the paper's figures as generated meshes, every shared mesh at
//! 80 mm, determinism, and a second opinion from `contract/check_plan.py`.

use std::path::PathBuf;
use std::process::Command;

use glam::DMat3;
use wireplan::collide::{collide, CollideOptions};
use wireplan::generate;
use wireplan::plan::{plan, PlanOptions};
use wireplan::{place, PlaceOptions, Printer, RawMesh, Schedule, Status, UpAxis, WireMesh};

fn plan_raw(raw: RawMesh, up: UpAxis, height: Option<f64>, printer: &Printer) -> Schedule {
    let (mesh, _) = WireMesh::try_new(raw).unwrap();
    let opts = PlaceOptions { up, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: height };
    let (mesh, _) = place(&mesh, &opts).unwrap();
    let dirs = printer.orientations();
    let g = collide(&mesh, printer, &dirs, &CollideOptions::default()).unwrap();
    plan(&mesh, printer, &dirs, &g, &PlanOptions::default())
}

/// Runs the contract's Python checker on a schedule: its verdict, `None` when
/// `WIREPLAN_SKIP_PYTHON=1` (said on stderr), a failure when Python with numpy is missing or
/// when check_plan.py crashes instead of judging.
fn contract_check(s: &Schedule, name: &str) -> Option<crate::common::Verdict> {
    let py = crate::check::python()?;
    let path: PathBuf = std::env::temp_dir().join(format!("wireplan-test-{}-{}.plan.json", std::process::id(), name.replace(['/', ' '], "_")));
    std::fs::write(&path, s.to_json()).unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/contract/check_plan.py");
    let out = Command::new(&py)
        .arg(script)
        .arg(&path)
        .args(["--platform-tol", &s.printer.platform_tolerance_mm.to_string(), "--allow-incomplete"])
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&path);
    Some(crate::common::check_plan_verdict(&out).unwrap_or_else(|e| panic!("{name}: {e}")))
}

fn assert_sound(s: &Schedule, name: &str) {
    crate::schema::assert_valid(&s.to_json());
    // Every step starts on a supported vertex and prints each edge once.
    let mut printed = vec![false; s.edges.len()];
    let mut supported: Vec<bool> = s.vertices.iter().map(|v| v[2] <= s.printer.platform_tolerance_mm).collect();
    for (i, st) in s.steps.iter().enumerate() {
        assert!(!printed[st.edge], "{name}: step {i} prints edge {} twice", st.edge);
        assert!(supported[st.from], "{name}: step {i} starts on unsupported vertex {}", st.from);
        printed[st.edge] = true;
        supported[st.from] = true;
        supported[st.to] = true;
    }
    // wireplan's own independent check: no violation at all, complete or not (an
    // incomplete plan must list every unprinted edge).
    let report = wireplan::check::check_schedule(s);
    let collisions: Vec<_> = report.violations.iter().filter(|v| !matches!(v.kind, wireplan::check::ViolationKind::MissingEdge | wireplan::check::ViolationKind::StatusMismatch)).collect();
    assert!(collisions.is_empty(), "{name}: wireplan check: {:?}", collisions.iter().take(5).collect::<Vec<_>>());
    if s.status == Status::Complete {
        assert!(report.valid, "{name}: wireplan check: {:?}", report.violations.iter().take(5).collect::<Vec<_>>());
    }
    if let Some(v) = contract_check(s, name) {
        assert!(v.valid, "{name}: contract check failed: {:?}\n{}", v.errors, v.figures);
    }
}

#[test]
fn tetrahedron_figure_5() {
    let p = Printer::default();
    let s = plan_raw(generate::tetrahedron(30.0), UpAxis::PosZ, None, &p);
    assert_eq!(s.status, Status::Complete);
    assert_eq!(s.steps.len(), 6);
    // The three platform edges come first, the three rising edges after.
    for st in &s.steps[..3] {
        let [a, b] = s.edges[st.edge];
        assert!(s.vertices[a][2] == 0.0 && s.vertices[b][2] == 0.0);
    }
    // Peeling: the rising edges (label 1) are peeled before the platform edges (label 0),
    // so there are two levels, and the arcs kept after pruning are few.
    assert_eq!(s.stats.levels, Some(2), "{:?}", s.stats);
    let kept = s.stats.arcs_after_pruning.unwrap();
    let peeled = s.stats.arcs_after_peeling.unwrap();
    assert!(kept <= peeled && peeled <= s.stats.arcs.unwrap());
    assert_sound(&s, "tetrahedron");
}

#[test]
fn cube_with_blind_hole_figure_11() {
    let p = Printer::default();
    let raw = generate::cube_with_blind_hole(4, 1, 2, 10.0);
    let upright = plan_raw(raw.clone(), UpAxis::PosZ, None, &p);
    assert_ne!(upright.status, Status::Complete, "upright the hole cannot be printed with this nozzle");
    assert!(!upright.unprinted.is_empty());
    // The outcome names the blocking edges: the hole's edges are among the unprinted.
    let hole_edges = upright
        .unprinted
        .iter()
        .filter(|u| {
            let [a, b] = upright.edges[u.edge];
            let inside = |v: usize| {
                let p = upright.vertices[v];
                p[0].abs() <= 5.0 + 1e-9 && p[1].abs() <= 5.0 + 1e-9 && p[2] >= 20.0 - 1e-9
            };
            inside(a) && inside(b)
        })
        .count();
    assert!(hole_edges > 0, "{:?}", upright.unprinted);
    assert!(upright.unprinted.iter().all(|u| !u.reason.to_string().is_empty()));
    assert_sound(&upright, "cube-hole-upright");
    // Rotated 90° (the hole on the side) it plans.
    let side = plan_raw(raw, UpAxis::PosX, None, &p);
    assert_eq!(side.status, Status::Complete, "{:?}", side.unprinted.first());
    assert_sound(&side, "cube-hole-side");
}

#[test]
fn woven_sticks_figure_7_are_infeasible() {
    // A vertical-only nozzle (a 3-axis WirePrint head): each stick passes 2 mm under the
    // next, so each must be printed before the next — a cycle no order can honour.
    let p = Printer { max_tilt_deg: 0.0, orientation_count: 1, ..Printer::default() };
    let s = plan_raw(generate::woven_sticks(2.0), UpAxis::PosZ, None, &p);
    assert_eq!(s.status, Status::Infeasible);
    // R holds the sticks and the posts under them (each post is closed while its stick
    // is unprinted); the cyclic core is exactly the three sticks.
    let r: Vec<usize> = s.stats.cyclic_core.clone().unwrap();
    assert_eq!(r.len(), 3, "the cycle should be the three sticks: {r:?}");
    assert_eq!(s.stats.remaining_r.as_ref().unwrap().len(), 9);
    for &e in &r {
        let [a, b] = s.edges[e];
        assert!(s.vertices[a][2] > 1.0 && s.vertices[b][2] > 1.0, "edge {e} of R is not a stick");
        assert!(s.unprinted.iter().any(|u| u.edge == e && u.reason == wireplan::schedule::Reason::CyclicCore));
    }
    assert_sound(&s, "woven-vertical");
}

#[test]
fn every_shared_mesh_plans_complete_at_80mm() {
    use rayon::prelude::*;
    let p = Printer::default();
    let names = [
        "bunny_quad_im60",
        "blub_control_mesh",
        "bunny_tri_200f",
        "spot_control_mesh",
        "penguin_control_mesh",
        "fandisk_quad_im100",
        "bunny_tri_iso",
        "icosphere_642v",
    ];
    names.par_iter().for_each(|name| {
        let path = format!("{}/tests/data/meshes/{name}.obj", env!("CARGO_MANIFEST_DIR"));
        let (raw, _) = wireplan::io::read_mesh(std::path::Path::new(&path), &Default::default()).unwrap();
        let s = plan_raw(raw, UpAxis::PosY, Some(80.0), &p);
        assert_eq!(s.status, Status::Complete, "{name}: {:?}", s.unprinted.first());
        assert_eq!(s.steps.len(), s.edges.len());
        assert_sound(&s, name);
    });
}

#[test]
fn same_input_gives_byte_identical_json() {
    let p = Printer::default();
    let a = plan_raw(generate::quad_sphere(4, 20.0), UpAxis::PosZ, None, &p).to_json();
    let b = plan_raw(generate::quad_sphere(4, 20.0), UpAxis::PosZ, None, &p).to_json();
    assert_eq!(a, b);
    // Two runs of the bundled plan: the schedule and the outputs written beside it, byte
    // for byte.
    let base = |run: usize| std::env::temp_dir().join(format!("wp-det-{}-{run}.json", std::process::id()));
    for run in [1, 2] {
        let out = Command::new(env!("CARGO_BIN_EXE_wireplan")).args(["plan", "-q", "-o"]).arg(base(run)).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let x = std::fs::read(base(1)).unwrap();
    for (f1, f2) in crate::common::plan_outputs(&base(1)).into_iter().zip(crate::common::plan_outputs(&base(2))) {
        let (a, b) = (std::fs::read(&f1).unwrap(), std::fs::read(&f2).unwrap());
        assert!(a == b, "{} and {} differ: the bundled plan is not deterministic", f1.display(), f2.display());
        let _ = (std::fs::remove_file(&f1), std::fs::remove_file(&f2));
    }
    let s = Schedule::from_json(std::str::from_utf8(&x).unwrap()).unwrap();
    assert_eq!(s.status, Status::Complete);
    assert_eq!(s.edges.len(), 468);
}


#[test]
fn every_frame_plans_complete_at_its_own_size() {
    let p = Printer::default();
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/frames");
    let mut names: Vec<_> = std::fs::read_dir(dir).unwrap().filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "json")).collect();
    names.sort();
    assert_eq!(names.len(), 6);
    for path in names {
        let (raw, format) = wireplan::io::read_mesh(&path, &Default::default()).unwrap();
        assert_eq!(format, wireplan::io::Format::Frame);
        let s = plan_raw(raw, UpAxis::PosZ, None, &p);
        assert_eq!(s.status, Status::Complete, "{}: {:?}", path.display(), s.unprinted.first());
        assert_sound(&s, &path.file_stem().unwrap().to_string_lossy());
    }
}
