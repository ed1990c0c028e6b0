//! Strip rules compared (issue 15): the paper's strips inside each of E0, E1, E2 against
//! the long strips across sets and contour steps, on the meshes of the success benchmark
//! (generated meshes and the shared meshes at 80 mm). Per mesh and rule: the extrusion
//! starts counted in the G-code (an extruding move after a non-extruding one), edges per
//! start, total rotation and the estimated print time; every plan judged by
//! `wireplan::check` and its G-code replayed by `wireplan::simulate` (no move may collide).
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

/// Extruding moves (`G1 … E>0`) that follow a non-extruding move, or come first.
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
            if !extruding {
                starts += 1;
            }
            extruding = true;
        } else {
            extruding = false;
        }
    }
    starts
}

/// One rule's figures on one mesh.
struct Figures {
    status: Status,
    printed: usize,
    starts: usize,
    rotation: f64,
    minutes: f64,
}

fn measure(name: &str, s: &Schedule) -> Figures {
    let gcode = wireplan::output::gcode_text(s).unwrap_or_else(|e| panic!("{name}: {e}"));
    let sim = wireplan::simulate::simulate_text(&gcode, s).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(sim.colliding_moves, 0, "{name}: simulate found colliding moves");
    let rep = wireplan::check::check_schedule(s);
    assert!(s.status != Status::Complete || rep.valid, "{name}: a complete plan fails check: {:?}", rep.violations.iter().take(3).collect::<Vec<_>>());
    let minutes = wireplan::motion::plan_motion(s).map(|m| wireplan::motion::totals(s, &m).total_s() / 60.0).unwrap_or(f64::NAN);
    Figures { status: s.status, printed: s.steps.len(), starts: gcode_starts(&gcode), rotation: s.stats.total_rotation_deg.unwrap_or(0.0), minutes }
}

fn main() {
    println!("| mesh | kind | edges | paper: starts | edges/start | rotation° | time min | long: starts | edges/start | rotation° | time min | rotation ratio |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    // (kind, lowest edges per start of the long rule, largest rotation ratio)
    let mut worst: Vec<(&str, f64, f64)> = Vec::new();
    for (name, raw, up, height) in cases() {
        let l = pipeline::load(Input::Raw { mesh: raw, name: name.clone() }, &LoadOptions { up: Some(up), height_mm: height, ..Default::default() }).unwrap();
        let faces = l.mesh.faces();
        let quads = faces.iter().filter(|f| f.len() == 4).count();
        let kind = if faces.is_empty() {
            "lattice"
        } else if 2 * quads >= faces.len() {
            "quad"
        } else {
            "triangle"
        };
        let copts = CollideOptions::default();
        let plan = |strips: StripRule| pipeline::plan(&l, &PlanOptions { strips, ..PlanOptions::default() }, &RecoverOptions::default(), &copts).unwrap().schedule;
        let paper = measure(&name, &plan(StripRule::Paper));
        let long = measure(&name, &plan(StripRule::Long));
        assert!(paper.status != Status::Complete || long.status == Status::Complete, "{name}: complete with the paper's strips, {} with the long ones", long.status);
        let per = |f: &Figures| f.printed as f64 / f.starts.max(1) as f64;
        let ratio = if paper.rotation > 0.0 { long.rotation / paper.rotation } else { 1.0 };
        println!(
            "| {name} | {kind} | {} | {} | {:.2} | {:.0} | {:.1} | {} | {:.2} | {:.0} | {:.1} | {ratio:.2} |",
            l.mesh.edges().len(),
            paper.starts,
            per(&paper),
            paper.rotation,
            paper.minutes,
            long.starts,
            per(&long),
            long.rotation,
            long.minutes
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
        println!("{kind} meshes: long strips at least {per:.2} edges per start; rotation at most {ratio:.2}× the paper's strips");
    }
}
