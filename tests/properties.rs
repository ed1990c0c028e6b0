//! Property tests of the planner against the independent check: on random perturbed grids,
//! random lattices and random polygon tubes (10–60 edges, 60 orientations for speed),
//! every complete plan passes `check_schedule`, an incomplete one has no collision and no
//! unsupported step, and every meaningfully corrupted complete plan fails it:
//!
//! - two steps i < j swapped where printing step i's edge after step j's edge collides
//!   in step i's orientation (an arc of the collision graph holding that orientation);
//! - a step removed;
//! - a step's orientation replaced by one in that step's blocked set (platform, self, or
//!   an arc to an edge printed before it).
//!
//! The corruptions are chosen from the collision graph of a *shrunk* nozzle (cone 0.5°
//! narrower, head 0.5 mm thinner and 0.6 mm shorter, tip clearance 0.2 mm larger, cone
//! 0.2 mm longer so that the head starts above the checked head's bottom face): grown by
//! the planner's 0.1 mm / 0.1° margin it still lies strictly inside the nozzle `check`
//! tests, so each chosen collision is a real penetration that `check` must see, not a
//! graze it forgives. Cases: WIREPLAN_PROP_CASES per family (default 100, about 6 s in
//! all on two cores; 600 per family passed too; 0 is refused, as it would check nothing).

use glam::{DMat3, DVec3};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::sync::atomic::{AtomicUsize, Ordering};

use wireplan::check::{check_schedule, ViolationKind};
use wireplan::collide::{collide, CollideOptions, CollisionGraph};
use wireplan::plan::{plan, PlanOptions};
use wireplan::{place, PlaceOptions, Printer, RawMesh, Status, UpAxis, WireMesh};

/// The cases per family: `WIREPLAN_PROP_CASES`, default 100. Zero, or anything but a
/// whole number, is refused: zero cases would pass while checking nothing.
fn cases() -> u32 {
    cases_from(std::env::var("WIREPLAN_PROP_CASES").ok().as_deref()).unwrap_or_else(|e| panic!("{e}"))
}

fn cases_from(value: Option<&str>) -> Result<u32, String> {
    match value {
        None => Ok(100),
        Some(v) => match v.parse::<u32>() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(format!("WIREPLAN_PROP_CASES={v:?}: the property tests need a whole number of cases above 0 (unset: 100)")),
        },
    }
}

#[test]
fn the_case_count_is_positive() {
    assert_eq!(cases_from(None), Ok(100));
    assert_eq!(cases_from(Some("7")), Ok(7));
    for bad in ["0", "-3", "", "many", "1.5"] {
        assert!(cases_from(Some(bad)).unwrap_err().starts_with(&format!("WIREPLAN_PROP_CASES={bad:?}:")), "{bad}");
    }
    // Through the test binary: zero cases fails the property test instead of passing it.
    let out = crate::common::run_test_binary("properties::perturbed_grids", &[("WIREPLAN_PROP_CASES", "0")]);
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(!out.status.success() && text.contains("1 failed") && text.contains("WIREPLAN_PROP_CASES=\"0\""), "{text}");
}

/// splitmix64: a tiny deterministic generator for mesh jitter.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [-1, 1).
    fn sym(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn chance(&mut self, p: f64) -> bool {
        ((self.next() >> 11) as f64 / (1u64 << 53) as f64) < p
    }
}

/// A vertical wall of nx × nz quads, its bottom row on the platform, the rest jittered.
fn grid(nx: usize, nz: usize, cell: f64, seed: u64) -> RawMesh {
    let mut r = Rng(seed);
    let mut positions = Vec::new();
    for k in 0..=nz {
        for i in 0..=nx {
            let mut p = DVec3::new(i as f64 * cell, 0.0, k as f64 * cell);
            if k > 0 {
                p += DVec3::new(r.sym(), r.sym(), r.sym()) * (0.2 * cell);
            } else {
                p.x += r.sym() * 0.2 * cell;
            }
            positions.push(p);
        }
    }
    let at = |i: usize, k: usize| k * (nx + 1) + i;
    let mut faces = Vec::new();
    for k in 0..nz {
        for i in 0..nx {
            faces.push(vec![at(i, k), at(i + 1, k), at(i + 1, k + 1), at(i, k + 1)]);
        }
    }
    RawMesh { positions, faces, ..RawMesh::default() }
}

/// A cubic lattice of a × b × c cells, each edge kept with probability 0.8 (posts from the
/// platform always), nodes above the platform jittered.
fn lattice(a: usize, b: usize, c: usize, cell: f64, seed: u64) -> RawMesh {
    let mut r = Rng(seed);
    let at = |i: usize, j: usize, k: usize| (k * (b + 1) + j) * (a + 1) + i;
    let mut positions = Vec::new();
    for k in 0..=c {
        for j in 0..=b {
            for i in 0..=a {
                let mut p = DVec3::new(i as f64, j as f64, k as f64) * cell;
                if k > 0 {
                    p += DVec3::new(r.sym(), r.sym(), r.sym()) * (0.2 * cell);
                }
                positions.push(p);
            }
        }
    }
    let mut lines = Vec::new();
    for k in 0..=c {
        for j in 0..=b {
            for i in 0..=a {
                if i < a && r.chance(0.8) {
                    lines.push([at(i, j, k), at(i + 1, j, k)]);
                }
                if j < b && r.chance(0.8) {
                    lines.push([at(i, j, k), at(i, j + 1, k)]);
                }
                if k < c && (k == 0 || r.chance(0.8)) {
                    lines.push([at(i, j, k), at(i, j, k + 1)]);
                }
            }
        }
    }
    if lines.is_empty() {
        lines.push([at(0, 0, 0), at(0, 0, 1)]);
    }
    RawMesh { positions, lines, ..RawMesh::default() }
}

/// A polygon tube: `levels` rings of `sides` vertices, jittered radii and twist, each side
/// quad kept or split into two triangles at random, and an n-gon cap on top at random.
fn tube(sides: usize, levels: usize, step: f64, seed: u64) -> RawMesh {
    let mut r = Rng(seed);
    let mut positions = Vec::new();
    for k in 0..levels {
        let radius = 10.0 + 4.0 * r.sym();
        let twist = 0.3 * r.sym();
        for s in 0..sides {
            let a = std::f64::consts::TAU * s as f64 / sides as f64 + twist;
            let z = if k == 0 { 0.0 } else { k as f64 * step + 1.5 * r.sym() };
            positions.push(DVec3::new(radius * a.cos(), radius * a.sin(), z));
        }
    }
    let at = |s: usize, k: usize| k * sides + s % sides;
    let mut faces = Vec::new();
    for k in 0..levels - 1 {
        for s in 0..sides {
            let q = [at(s, k), at(s + 1, k), at(s + 1, k + 1), at(s, k + 1)];
            if r.chance(0.5) {
                faces.push(q.to_vec());
            } else {
                faces.push(vec![q[0], q[1], q[2]]);
                faces.push(vec![q[0], q[2], q[3]]);
            }
        }
    }
    if r.chance(0.5) {
        faces.push((0..sides).map(|s| at(s, levels - 1)).collect());
    }
    RawMesh { positions, faces, ..RawMesh::default() }
}

fn printer() -> Printer {
    Printer { orientation_count: 60, ..Printer::default() }
}

/// The nozzle shrunk so that even grown by the planner's margin it lies strictly inside
/// the nozzle `check` tests (module docs).
fn shrunk(p: &Printer) -> Printer {
    let mut s = p.clone();
    s.nozzle.cone_half_angle_deg -= 0.5;
    s.nozzle.cone_length_mm += 0.2;
    s.nozzle.head_radius_mm -= 0.5;
    s.nozzle.head_height_mm -= 0.6;
    s.nozzle.tip_clearance_mm += 0.2;
    s
}

fn bit(words: &[u64], k: usize) -> bool {
    words[k / 64] >> (k % 64) & 1 == 1
}

#[derive(Default)]
struct Counts {
    cases: AtomicUsize,
    complete: AtomicUsize,
    swaps: AtomicUsize,
    removals: AtomicUsize,
    reorientations: AtomicUsize,
}

/// Plans `raw` and checks the properties (module docs). `Err` names the broken one.
fn properties(raw: RawMesh, seed: u64, counts: &Counts) -> Result<(), TestCaseError> {
    let Ok((mesh, _)) = WireMesh::try_new(raw) else { return Ok(()) };
    let opts = PlaceOptions { up: UpAxis::PosZ, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: None };
    let (mesh, _) = place(&mesh, &opts).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let p = printer();
    let dirs = p.orientations();
    let g = collide(&mesh, &p, &dirs, &CollideOptions::default()).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let s = plan(&mesh, &p, &dirs, &g, &PlanOptions::default());
    counts.cases.fetch_add(1, Ordering::Relaxed);
    let report = check_schedule(&s);
    if s.status != Status::Complete {
        let bad: Vec<_> = report.violations.iter().filter(|v| !matches!(v.kind, ViolationKind::MissingEdge | ViolationKind::StatusMismatch)).collect();
        prop_assert!(bad.is_empty(), "incomplete plan with violations: {:?}", bad.first());
        return Ok(());
    }
    prop_assert!(report.valid && report.complete, "complete plan fails check: {:?}", report.violations.first());
    counts.complete.fetch_add(1, Ordering::Relaxed);
    let n = s.steps.len();
    if n < 2 {
        return Ok(());
    }
    let sp = shrunk(&p);
    let sg: CollisionGraph = collide(&mesh, &sp, &sp.orientations(), &CollideOptions::default()).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let dir_of = |w: [f64; 3]| {
        let w = DVec3::from(w);
        (0..dirs.len()).max_by(|&a, &b| dirs.dirs()[a].dot(w).total_cmp(&dirs.dirs()[b].dot(w))).unwrap_or(0)
    };
    let mut rng = Rng(seed ^ 0x5eed);

    // 1. Swap across a real collision arc: step i's edge printed after step j's collides
    // in step i's orientation.
    let mut pairs = Vec::new();
    for i in 0..n {
        let k = dir_of(s.steps[i].orientation);
        for j in i + 1..n {
            if let Some(arc) = sg.find_arc(s.steps[i].edge, s.steps[j].edge) {
                if sg.arc_set(arc).contains(k) {
                    pairs.push((i, j));
                }
            }
        }
    }
    if !pairs.is_empty() {
        let (i, j) = pairs[(rng.next() % pairs.len() as u64) as usize];
        let mut bad = s.clone();
        bad.steps.swap(i, j);
        let r = check_schedule(&bad);
        let (ei, ej) = (s.steps[i].edge, s.steps[j].edge);
        prop_assert!(!r.valid, "swap of steps {i} and {j} passes check");
        prop_assert!(
            r.violations.iter().any(|v| v.kind == ViolationKind::CollisionEdge && v.step == Some(j) && v.edge == Some(ei) && v.other_edge == Some(ej)),
            "swap of steps {i} and {j}: no collision of edge {ei} with edge {ej} reported: {:?}",
            r.violations
        );
        counts.swaps.fetch_add(1, Ordering::Relaxed);
    }

    // 2. A step removed.
    let k = (rng.next() % n as u64) as usize;
    let mut bad = s.clone();
    let removed = bad.steps.remove(k);
    let r = check_schedule(&bad);
    prop_assert!(!r.valid, "removing step {k} passes check");
    prop_assert!(r.violations.iter().any(|v| v.kind == ViolationKind::MissingEdge && v.edge == Some(removed.edge)), "removing step {k}: edge {} not reported missing", removed.edge);
    counts.removals.fetch_add(1, Ordering::Relaxed);

    // 3. An orientation replaced by one in the step's blocked set (the nearest such).
    let start = (rng.next() % n as u64) as usize;
    let mut printed_before: Vec<bool> = vec![false; s.edges.len()];
    let mut candidates: Vec<(usize, usize)> = Vec::new();
    for (idx, st) in s.steps.iter().enumerate() {
        let e = st.edge;
        let end = usize::from(s.edges[e][0] != st.from);
        let mut blocked: Vec<u64> = sg.self_set(e, end).iter().zip(sg.platform_set(e)).map(|(a, b)| a | b).collect();
        for (arc, b) in sg.out_arcs(e) {
            if printed_before[b] {
                sg.arc_set(arc).or_into(&mut blocked);
            }
        }
        let cur = DVec3::from(st.orientation);
        if let Some(o) = (0..dirs.len()).filter(|&o| bit(&blocked, o)).max_by(|&a, &b| dirs.dirs()[a].dot(cur).total_cmp(&dirs.dirs()[b].dot(cur))) {
            candidates.push((idx, o));
        }
        printed_before[e] = true;
    }
    if !candidates.is_empty() {
        let (idx, o) = candidates[start % candidates.len()];
        let mut bad = s.clone();
        bad.steps[idx].orientation = dirs.dirs()[o].to_array();
        let r = check_schedule(&bad);
        prop_assert!(!r.valid, "re-orienting step {idx} to direction {o} passes check");
        prop_assert!(
            r.violations.iter().any(|v| v.step == Some(idx) && matches!(v.kind, ViolationKind::CollisionEdge | ViolationKind::CollisionSelf | ViolationKind::CollisionPlatform)),
            "re-orienting step {idx}: no collision reported at that step: {:?}",
            r.violations
        );
        counts.reorientations.fetch_add(1, Ordering::Relaxed);
    }
    Ok(())
}

fn run<S: Strategy>(name: &str, strategy: S, make: impl Fn(&S::Value) -> (RawMesh, u64)) {
    let counts = Counts::default();
    let mut runner = TestRunner::new(Config { cases: cases(), failure_persistence: None, ..Config::default() });
    let result = runner.run(&strategy, |v| {
        let (raw, seed) = make(&v);
        let edges = WireMesh::try_new(raw.clone()).map(|(m, _)| m.edges().len()).unwrap_or(0);
        prop_assert!(edges <= 60, "{name}: {edges} edges, more than the test intends");
        properties(raw, seed, &counts)
    });
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
    let c = |a: &AtomicUsize| a.load(Ordering::Relaxed);
    let (cases, complete) = (c(&counts.cases), c(&counts.complete));
    // Every case asked for was run (shrinking would only add to them).
    assert!(cases >= runner.config().cases as usize && cases > 0, "{name}: {cases} cases run, {} asked for", runner.config().cases);
    eprintln!(
        "{name}: {cases} cases, {complete} complete, {} swaps, {} removals, {} re-orientations",
        c(&counts.swaps),
        c(&counts.removals),
        c(&counts.reorientations)
    );
    // The corruptions must actually be exercised.
    assert!(complete * 2 >= cases, "{name}: only {complete} of {cases} plans complete");
    assert!(c(&counts.removals) * 10 >= complete * 9, "{name}: removals tested on {} of {complete}", c(&counts.removals));
    assert!(c(&counts.swaps) * 4 >= complete, "{name}: swaps tested on {} of {complete} complete plans", c(&counts.swaps));
    assert!(c(&counts.reorientations) * 2 >= complete, "{name}: re-orientations tested on {} of {complete}", c(&counts.reorientations));
}

#[test]
fn perturbed_grids() {
    run("grid", (2usize..=4, 2usize..=3, 6.0f64..12.0, any::<u64>()), |&(nx, nz, cell, seed)| (grid(nx, nz, cell, seed), seed));
}

#[test]
fn random_lattices() {
    run("lattice", (1usize..=2, 1usize..=2, 1usize..=2, 8.0f64..14.0, any::<u64>()), |&(a, b, c, cell, seed)| (lattice(a, b, c, cell, seed), seed));
}

#[test]
fn random_polygon_tubes() {
    run("tube", (3usize..=6, 2usize..=4, 6.0f64..12.0, any::<u64>()), |&(sides, levels, step, seed)| (tube(sides, levels, step, seed), seed));
}
