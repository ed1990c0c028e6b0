//! Success rate of the paper's method (recovery off) and of wireplan (alternative
//! constraints, edge splitting and `--orient auto`), on at least 30 generated meshes and
//! the shared meshes, every plan judged by `wireplan::check` and the G-code of every plan
//! replayed by `wireplan::simulate` (no move may collide).
//!
//! `cargo bench --bench success` prints a Markdown table and the two rates; README.md
//! keeps the figures measured on the project's machine.

mod cases;

use cases::cases;
use wireplan::collide::CollideOptions;
use wireplan::pipeline::{self, Input, LoadOptions};
use wireplan::plan::PlanOptions;
use wireplan::recover::RecoverOptions;
use wireplan::Status;

fn main() {
    let (mut paper_ok, mut ours_ok, mut total) = (0, 0, 0);
    println!("| mesh | edges | paper (recovery off) | wireplan (recovery on, --orient auto) | how | check | colliding moves (simulate) |");
    println!("|---|---|---|---|---|---|---|");
    for (name, raw, up, height) in cases() {
        let l = pipeline::load(Input::Raw { mesh: raw, name: name.clone() }, &LoadOptions { up: Some(up), height_mm: height, ..Default::default() }).unwrap();
        let copts = CollideOptions::default();
        let popts = PlanOptions::default();
        let paper = pipeline::plan(&l, &popts, &RecoverOptions { enabled: false, ..Default::default() }, &copts).unwrap();
        let ours = pipeline::plan(&l, &popts, &RecoverOptions { orient_auto: true, ..Default::default() }, &copts).unwrap();
        let mut colliding = Vec::new();
        for r in [&paper, &ours] {
            // What the machine would execute: every move of the G-code, replayed.
            let gcode = wireplan::output::gcode_text(&r.schedule).unwrap_or_else(|e| panic!("{name}: {e}"));
            let sim = wireplan::simulate::simulate_text(&gcode, &r.schedule).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(sim.colliding_moves, 0, "{name}: simulate found colliding moves: {:?}", sim.collisions.iter().take(3).collect::<Vec<_>>());
            colliding.push(sim.colliding_moves);
            let rep = wireplan::check::check_schedule(&r.schedule);
            let collisions = rep.violations.iter().filter(|v| !matches!(v.kind, wireplan::check::ViolationKind::MissingEdge | wireplan::check::ViolationKind::StatusMismatch)).count();
            assert_eq!(collisions, 0, "{name}: check found violations: {:?}", rep.violations.iter().take(3).collect::<Vec<_>>());
            assert!(r.schedule.status != Status::Complete || rep.valid, "{name}: complete plan fails check");
        }
        total += 1;
        paper_ok += (paper.schedule.status == Status::Complete) as usize;
        ours_ok += (ours.schedule.status == Status::Complete) as usize;
        let how = ours.attempts.last().map(|a| format!("{} / {}", a.orientation, a.strategy)).unwrap_or_default();
        let fmt = |r: &wireplan::recover::Recovered| format!("{} ({}/{})", r.schedule.status, r.schedule.steps.len(), r.schedule.edges.len());
        println!("| {name} | {} | {} | {} | {how} | passes | {} |", l.mesh.edges().len(), fmt(&paper), fmt(&ours), colliding.iter().sum::<usize>());
    }
    println!();
    println!("paper: {paper_ok}/{total} complete; wireplan: {ours_ok}/{total} complete (every plan checked by wireplan check, every G-code replayed by wireplan simulate: no colliding move)");
}
