//! Recovery beyond the paper: the cube with a blind hole (Figure 11) and the woven sticks
//! (Figure 7), planned with alternative constraints, edge splitting and `--orient auto`.

use glam::DMat3;
use wireplan::collide::CollideOptions;
use wireplan::generate;
use wireplan::plan::PlanOptions;
use wireplan::recover::{plan_recovering, RecoverOptions};
use wireplan::{PlaceOptions, Printer, Status, UpAxis, WireMesh};

fn run(raw: wireplan::RawMesh, printer: &Printer, ropts: &RecoverOptions) -> wireplan::recover::Recovered {
    let (mesh, _) = WireMesh::try_new(raw).unwrap();
    let place = PlaceOptions { up: UpAxis::PosZ, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: None };
    plan_recovering(&mesh, &place, printer, &PlanOptions::default(), ropts, &CollideOptions::default()).unwrap()
}

fn assert_checked(s: &wireplan::Schedule) {
    let r = wireplan::check::check_schedule(s);
    assert!(r.valid, "{:?}", r.violations.iter().take(3).collect::<Vec<_>>());
}

#[test]
fn cube_with_blind_hole_plans_with_orient_auto() {
    let p = Printer::default();
    let r = run(generate::cube_with_blind_hole(4, 1, 2, 10.0), &p, &RecoverOptions { orient_auto: true, ..Default::default() });
    assert_eq!(r.schedule.status, Status::Complete, "{:?}", r.attempts);
    assert_checked(&r.schedule);
    // The rotation chosen is written into the placement; the model no longer stands
    // upright with the hole on top.
    assert!(r.placement.rotation != [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "{:?}", r.attempts);
    assert!(r.attempts.len() >= 2 && r.attempts[0].orientation == "as placed");
    assert!(r.schedule.stats.recovery.as_ref().unwrap().len() == r.attempts.len());
}

/// README: "The cube with a blind hole upright stays `stuck` under every constraint
/// choice". It does: every attempt is tried and is stuck, and the plan kept is the best of
/// them, stuck, with its blocking cut named and every unprinted edge listed.
#[test]
fn cube_with_blind_hole_upright_stays_stuck_under_every_constraint_choice() {
    let p = Printer::default();
    let r = run(generate::cube_with_blind_hole(4, 1, 2, 10.0), &p, &RecoverOptions::default());
    let strategies: Vec<&str> = r.attempts.iter().map(|a| a.strategy.as_str()).collect();
    for s in ["paper", "traversal-first-pruning", "fine-levels", "seeded-1"] {
        assert!(strategies.contains(&s), "{s} not tried: {:?}", r.attempts);
    }
    for a in &r.attempts {
        assert_eq!((a.orientation.as_str(), a.status), ("as placed", Status::Stuck), "{:?}", r.attempts);
        assert!(a.printed < a.edges, "{a:?}");
    }
    let s = &r.schedule;
    assert_eq!(s.status, Status::Stuck, "{:?}", r.attempts);
    assert_eq!(s.steps.len(), r.attempts.iter().map(|a| a.printed).max().unwrap());
    assert!(!s.stats.blocking_cut.as_ref().unwrap().is_empty());
    assert_eq!(s.steps.len() + s.unprinted.len(), s.edges.len());
    assert_eq!(s.stats.recovery.as_ref().unwrap().len(), r.attempts.len());
    // What it prints it prints soundly: `check` finds nothing but the edges it left out.
    let report = wireplan::check::check_schedule(s);
    let other: Vec<_> = report.violations.iter().filter(|v| v.kind != wireplan::check::ViolationKind::MissingEdge).collect();
    assert!(other.is_empty(), "{other:?}");
}

#[test]
fn woven_sticks_plan_after_splitting() {
    let p = Printer { max_tilt_deg: 0.0, orientation_count: 1, ..Printer::default() };
    let paper = run(generate::woven_sticks(2.0), &p, &RecoverOptions { enabled: false, ..Default::default() });
    assert_eq!(paper.schedule.status, Status::Infeasible);
    let r = run(generate::woven_sticks(2.0), &p, &RecoverOptions::default());
    assert_eq!(r.schedule.status, Status::Complete, "{:?}", r.attempts);
    assert_checked(&r.schedule);
    let split = r.schedule.split_vertices.as_ref().unwrap();
    assert_eq!(split.len(), 3, "one split per stick of the cycle");
    assert!(r.attempts.iter().any(|a| a.strategy.starts_with("split-1")));
}
