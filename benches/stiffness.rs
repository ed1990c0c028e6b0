//! Speed of the stiffness analysis (issue 16): every step of the plan of the shared
//! icosphere (1,920 edges) at 80 mm, `wireplan::stiffness::analyse`, five runs on the
//! rayon pool (best and median); and `check`'s own recomputation once. Planning happens
//! before the timer. `cargo bench --bench stiffness`; benches/README.md keeps the figures.

use std::time::Instant;

use glam::DMat3;
use wireplan::collide::{collide, CollideOptions};
use wireplan::plan::{plan, PlanOptions};
use wireplan::io::{self, ReadLimits};
use wireplan::{place, PlaceOptions, Printer, UpAxis, WireMesh};

/// CPU seconds of this process so far (user + system, all threads), from /proc/self/stat;
/// 0 where there is none. On a machine shared with other work, wall time says little.
fn cpu_seconds() -> f64 {
    let Ok(text) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    let Some(after) = text.rfind(')').map(|i| &text[i + 2..]) else { return 0.0 };
    let f: Vec<&str> = after.split_whitespace().collect();
    // Fields 14 and 15 of stat(5), counted from the state field (3) here.
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/meshes/icosphere_642v.obj");
    let (raw, _) = io::read_mesh(std::path::Path::new(path), &ReadLimits::default()).expect("the shared icosphere");
    let (mesh, _) = WireMesh::try_new(raw).expect("a valid mesh");
    let opts = PlaceOptions { up: UpAxis::PosY, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: Some(80.0) };
    let (placed, _) = place(&mesh, &opts).expect("placed");
    let printer = Printer::default();
    let dirs = printer.orientations();
    let graph = collide(&placed, &printer, &dirs, &CollideOptions::default()).expect("the collision graph");
    let s = plan(&placed, &printer, &dirs, &graph, &PlanOptions::default());
    let m = wireplan::stiffness::material_from_profile(&printer);
    let mut times = Vec::new();
    let mut cpu = Vec::new();
    let mut p95 = None;
    for _ in 0..5 {
        let t = Instant::now();
        let c = cpu_seconds();
        let rep = wireplan::stiffness::analyse(&s, &m).expect("the analysis");
        times.push(t.elapsed().as_secs_f64());
        cpu.push(cpu_seconds() - c);
        p95 = rep.p95_touch_compliance_mm_per_n;
    }
    times.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    let mut with = s.clone();
    with.stiffness = Some(wireplan::stiffness::analyse(&s, &m).expect("the analysis"));
    let t = Instant::now();
    let mismatches = wireplan::check::stiffness::mismatches(&with, 5);
    let check_s = t.elapsed().as_secs_f64();
    println!("| mesh | edges | steps | threads | analyse best (s) | median (s) | CPU median (s) | per step (ms, median) | check (s) | p95 touch (mm/N) |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    println!(
        "| icosphere_642v | {} | {} | {} | {:.3} | {:.3} | {:.2} | {:.2} | {:.2} | {:.3} |",
        s.edges.len(),
        s.steps.len(),
        rayon::current_num_threads(),
        times[0],
        times[2],
        cpu[2],
        times[2] * 1e3 / s.steps.len().max(1) as f64,
        check_s,
        p95.unwrap_or(f64::NAN)
    );
    assert!(mismatches.is_empty(), "{mismatches:?}");
}
