//! The planner: from a placed mesh and its collision graph to a [`Schedule`]. Stages,
//! one module each: peeling (4.2), redundant-arc removal (4.3), ordering by advancing
//! contours (5, 5.1) with minimum-cut smooth contours (5.2), strips and
//! minimum-rotation orientations (5.3). Reads no files and builds no collision graph.

mod contour;
mod join;
mod order;
mod peel;
mod prune;
mod strips;
mod touch;

use std::collections::VecDeque;
use std::time::Instant;


use crate::collide::CollisionGraph;
use crate::mesh::{EdgeId, VertexId, WireMesh};
use crate::printer::{Orientations, Printer};
use crate::schedule::{PlatformAngles, Reason, Schedule, Stats, Status, Step, Timings, Unprinted};

use order::Traversal;
use strips::{LongStrips, RawStep};
pub use strips::StripRule;
pub use touch::TouchOptions;
use crate::tolerance::{STRIP_POSE_WEIGHT, STRIP_ROTATION_BUDGET};

/// The scalar field that guides the contours (section 5.2) and the order within sets.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Field {
    /// Height above the platform (the paper's choice).
    #[default]
    Height,
    /// Geodesic distance from the platform along the mesh's edges (Dijkstra, mm): the
    /// contours follow the surface from where it touches the platform.
    Geodesic,
    /// Distance along a user-given direction (unit vector, printing frame).
    Direction([f64; 3]),
}

/// Reads `height`, `geodesic` or a non-zero direction `X,Y,Z` (the `--field` values).
impl std::str::FromStr for Field {
    type Err = String;

    fn from_str(s: &str) -> Result<Field, String> {
        match s {
            "height" => Ok(Field::Height),
            "geodesic" => Ok(Field::Geodesic),
            _ => {
                let parts: Vec<f64> = s.split(',').map(|p| p.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| format!("`{s}` is not height, geodesic or a direction X,Y,Z"))?;
                match parts[..] {
                    [x, y, z] if (x * x + y * y + z * z) > 1e-12 && [x, y, z].iter().all(|c| c.is_finite()) => Ok(Field::Direction([x, y, z])),
                    _ => Err(format!("`{s}` is not height, geodesic or a non-zero direction X,Y,Z")),
                }
            }
        }
    }
}

impl Field {
    /// A short name for reports.
    pub fn name(&self) -> String {
        match self {
            Field::Height => "height".into(),
            Field::Geodesic => "geodesic".into(),
            Field::Direction([x, y, z]) => format!("direction({x},{y},{z})"),
        }
    }

    /// The field's value at every vertex of `mesh`; `platform` marks the sources of the
    /// geodesic field. Vertices the geodesic cannot reach get the largest finite value.
    pub fn values(&self, mesh: &WireMesh, platform: &[bool]) -> Vec<f64> {
        match *self {
            Field::Height => mesh.vertices().iter().map(|p| p.z).collect(),
            Field::Direction(d) => {
                let d = glam::DVec3::from(d).normalize_or(glam::DVec3::Z);
                mesh.vertices().iter().map(|p| p.dot(d)).collect()
            }
            Field::Geodesic => {
                use std::cmp::Reverse;
                use std::collections::BinaryHeap;
                let nv = mesh.vertices().len();
                let mut dist = vec![f64::INFINITY; nv];
                let mut heap = BinaryHeap::new();
                for v in 0..nv {
                    if platform[v] {
                        dist[v] = 0.0;
                        heap.push(Reverse((0u64, v)));
                    }
                }
                // Distances as integer nanometres keep the heap total-ordered.
                while let Some(Reverse((d, v))) = heap.pop() {
                    let d = d as f64 * 1e-6;
                    if d > dist[v] {
                        continue;
                    }
                    for &e in mesh.vertex_edges(v) {
                        let w = mesh.other_end(e, v);
                        let nd = d + mesh.vertices()[v].distance(mesh.vertices()[w]);
                        if nd < dist[w] {
                            dist[w] = nd;
                            heap.push(Reverse(((nd * 1e6) as u64, w)));
                        }
                    }
                }
                let max = dist.iter().copied().filter(|d| d.is_finite()).fold(0.0, f64::max);
                dist.into_iter().map(|d| if d.is_finite() { d } else { max }).collect()
            }
        }
    }
}

/// How the collision constraints are chosen (sections 4.2 and 4.3). Every choice gives a
/// feasible acyclic subgraph when one exists; they differ in how well it suits the
/// traversal, which is where the paper's method can fail (Figure 11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Constraints {
    /// The paper: hop labels, every open node of maximum label per level, redundant arcs
    /// tried in ascending height of their end node.
    #[default]
    Paper,
    /// Redundant arcs that most contradict the traversal (their source farther from the
    /// platform than their end) are tried first.
    TraversalFirst,
    /// One node per peeling level (maximum label, then height), so constraints follow the
    /// reverse traversal closely; arcs pruned as the paper does.
    FineLevels,
    /// One node per level with seeded tie-breaks, and a seeded arc-removal order.
    Seeded(u64),
}

impl Constraints {
    /// A short name for reports.
    pub fn name(&self) -> String {
        match self {
            Constraints::Paper => "paper".into(),
            Constraints::TraversalFirst => "traversal-first-pruning".into(),
            Constraints::FineLevels => "fine-levels".into(),
            Constraints::Seeded(s) => format!("seeded-{s}"),
        }
    }
}

/// A deterministic 64-bit mix (SplitMix64) for seeded tie-breaks.
fn mix(seed: u64, x: u64) -> u64 {
    let mut z = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ x.wrapping_add(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Options for [`plan`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlanOptions {
    /// Guiding field for the contours.
    pub field: Field,
    /// How the collision constraints are chosen.
    pub constraints: Constraints,
    /// Use the minimum-cut contour refinement of 5.2 (Algorithm 2 alone when false).
    pub min_cut: bool,
    /// Write per-stage timings into `stats` (they make the JSON differ run to run).
    pub timings: bool,
    /// `--stiffness order`: orientations chosen with each touch's compliance priced in.
    pub touch: Option<TouchOptions>,
    /// How strips are built: the long rule (default) or the paper's.
    pub strips: StripRule,
}

impl Default for PlanOptions {
    fn default() -> PlanOptions {
        PlanOptions { field: Field::Height, constraints: Constraints::Paper, min_cut: true, timings: false, touch: None, strips: StripRule::default() }
    }
}

/// What the traversal reads about the model: the placed mesh, its collision graph and
/// what [`plan`] derived from them beforehand. Never changed once built.
pub(crate) struct Inputs<'a> {
    mesh: &'a WireMesh,
    graph: &'a CollisionGraph,
    /// Vertices on the platform: supported from the start.
    platform: Vec<bool>,
    /// The guiding field at each vertex.
    vertex_field: Vec<f64>,
    /// The guiding field at each edge: the mean of its ends'.
    edge_field: Vec<f64>,
    /// The angle between every pair of the orientation set D (ids index it).
    angles: strips::Angles,
    /// The mean edge length, mm.
    mean_edge: f64,
}

/// The collision constraints the traversal honours, from peeling and pruning. Never
/// changed once built.
pub(crate) struct Precedence {
    /// Edges that take part: in a component touching the platform, and not in R.
    active: Vec<bool>,
    /// G' after pruning: `succ[v]` must be printed after v, `pred[v]` before.
    succ: Vec<Vec<u32>>,
    pred: Vec<Vec<u32>>,
}

/// How far the traversal has got: what is printed and which vertices hold.
pub(crate) struct Progress {
    /// Edges printed so far: exactly the edges of the traversal's steps, set where a step
    /// is pushed (`strips::BlockedSets` relies on it).
    printed: Vec<bool>,
    /// Vertices that hold: on the platform or an end of a printed edge.
    supported: Vec<bool>,
    /// Free strands in a row that a vertex hangs on: 0 on the platform or at an end of
    /// a strand printed between two held ends (long strip rule).
    chain: Vec<u8>,
    /// Where the last strip ended and the orientation it keeps (long strip rule).
    last_end: Option<VertexId>,
    last_dir: u16,
}

/// Figures of the traversal for `stats`; no decision reads them.
#[derive(Default)]
pub(crate) struct Counters {
    /// Strips started (the next strip's number).
    strips: usize,
    /// Rounds of the advancing contour.
    iterations: usize,
    /// Rounds refined by the minimum cut of 5.2.
    refined_steps: usize,
    /// Rounds of a mesh with faces where the minimum cut printed nothing and Algorithm 2
    /// went on alone.
    fallbacks: usize,
    /// Long strips that ended because every printable next edge needed another
    /// orientation (a platform turn).
    pose_ends: usize,
}

/// The traversal shared by the ordering and strip modules: reads `input` and `rules`
/// (borrowed immutably), writes `progress`, `steps` and `counts`.
pub(crate) struct Traverser<'a> {
    input: &'a Inputs<'a>,
    rules: &'a Precedence,
    /// How strips are built: the paper's rule (`None`) or one way of long strips.
    long: Option<LongStrips>,
    progress: Progress,
    /// The printed steps in order, orientations not yet chosen.
    steps: Vec<RawStep>,
    counts: Counters,
    /// What [`Traverser::open_now`] keeps between calls.
    blocked: std::cell::RefCell<strips::BlockedSets>,
    /// Where each search of [`Traverser::closes_for_others`] for (f, k) stopped: the
    /// position, among f's in-arcs, of the one that closes k for an unprinted edge, or
    /// f's in-degree when none does.
    closing: std::cell::RefCell<std::collections::HashMap<(EdgeId, u16), u32, foldhash::fast::FixedState>>,
}

impl<'a> Traverser<'a> {
    /// Nothing printed yet: only the platform vertices hold.
    fn new(input: &'a Inputs<'a>, rules: &'a Precedence, long: Option<LongStrips>) -> Traverser<'a> {
        let progress = Progress {
            printed: vec![false; input.mesh.edges().len()],
            supported: input.platform.clone(),
            chain: vec![0; input.mesh.vertices().len()],
            last_end: None,
            last_dir: 0,
        };
        let blocked = std::cell::RefCell::new(strips::BlockedSets::new(input.mesh.edges().len(), input.graph.words()));
        Traverser { input, rules, long, progress, steps: Vec::new(), counts: Counters::default(), blocked, closing: Default::default() }
    }
}

/// One traversal with its orientations, for choosing among strip rules.
struct Run {
    outcome: Traversal,
    progress: Progress,
    steps: Vec<RawStep>,
    counts: Counters,
    /// The orientation id of each step.
    chosen: Vec<usize>,
    order_ms: f64,
    orient_ms: f64,
}

impl Run {
    /// The extrusion starts the G-code will have: the first step, and every step that
    /// does not go on from where the last one ended in the same orientation (the G-code
    /// moves nowhere between two such steps, even across strips; any other pair gets a
    /// lift or a turn).
    fn starts(&self) -> usize {
        let s = &self.steps;
        usize::from(!s.is_empty()) + (1..s.len()).filter(|&i| s[i].from != s[i - 1].to || self.chosen[i] != self.chosen[i - 1]).count()
    }

    /// The fewest starts any orientations could give these steps: [`Run::starts`] without
    /// the orientation changes.
    fn starts_bound(&self) -> usize {
        let s = &self.steps;
        usize::from(!s.is_empty()) + (1..s.len()).filter(|&i| s[i].from != s[i - 1].to).count()
    }
}

/// Whether every way of long strips gets its orientations (tests compare the plans).
#[inline]
fn every_way() -> bool {
    #[cfg(test)]
    return tests::EVERY_WAY.with(|c| c.get());
    #[cfg(not(test))]
    false
}

/// Mutable borrows of `runs[i]` and `runs[j]`, i ≠ j.
fn take_two(runs: &mut [Run], i: usize, j: usize) -> (&mut Run, &mut Run) {
    let (lo, hi) = (i.min(j), i.max(j));
    let (a, b) = runs.split_at_mut(hi);
    let (x, y) = (&mut a[lo], &mut b[0]);
    if i < j { (x, y) } else { (y, x) }
}

/// The least (starts, index) over the ways that fit, visiting as few ways as it can:
/// `bounds[i]` is at most way i's starts; `visit` orients a batch of ways (two at a time,
/// for two threads) and says, per way, its starts when it fits. Ways are visited in
/// ascending (bound, index); once the next one's comes after the best found, no way left
/// can be less, and the search stops (`every`: it never stops early).
fn least_fitting(bounds: &[usize], every: bool, mut visit: impl FnMut(&[usize]) -> Vec<Option<usize>>) -> Option<(usize, usize)> {
    let mut queue: Vec<usize> = (0..bounds.len()).collect();
    queue.sort_by_key(|&i| (bounds[i], i));
    let (mut best, mut next): (Option<(usize, usize)>, usize) = (None, 0);
    loop {
        let may_win = |i: &usize| every || best.is_none_or(|b| (bounds[*i], *i) < b);
        let take: Vec<usize> = queue[next..].iter().copied().take(2).take_while(may_win).collect();
        if take.is_empty() {
            return best;
        }
        next += take.len();
        for (&i, starts) in take.iter().zip(visit(&take)) {
            if let Some(s) = starts {
                best = Some(best.map_or((s, i), |b| b.min((s, i))));
            }
        }
    }
}

/// The sum of angles between consecutive orientations, degrees (`stats.total_rotation_deg`).
fn rotation_deg(chosen: &[usize], dirs: &[glam::DVec3]) -> f64 {
    chosen.windows(2).map(|w| dirs[w[0]].dot(dirs[w[1]]).clamp(-1.0, 1.0).acos().to_degrees()).sum()
}

/// Plans `mesh` (placed in the printing frame) with its collision graph `graph`, built for
/// the same `printer` and orientation set `dirs`.
///
/// Never fails: an unprintable mesh gives a schedule with status `infeasible` or
/// `stuck`, its printable part, and every unprinted edge with the reason.
pub fn plan(mesh: &WireMesh, printer: &Printer, dirs: &Orientations, graph: &CollisionGraph, opts: &PlanOptions) -> Schedule {
    let t0 = Instant::now();
    let n = mesh.edges().len();
    let nv = mesh.vertices().len();
    let platform = crate::place::platform_vertices(mesh, printer.platform_tolerance_mm);

    // Traversal distance (hops) from the platform; edges out of reach are inactive.
    let mut hops = vec![u64::MAX; nv];
    let mut queue = VecDeque::new();
    for v in 0..nv {
        if platform[v] {
            hops[v] = 0;
            queue.push_back(v);
        }
    }
    while let Some(v) = queue.pop_front() {
        for &e in mesh.vertex_edges(v) {
            let w = mesh.other_end(e, v);
            if hops[w] == u64::MAX {
                hops[w] = hops[v] + 1;
                queue.push_back(w);
            }
        }
    }
    let active: Vec<bool> = mesh.edges().iter().map(|&[a, b]| hops[a] != u64::MAX && hops[b] != u64::MAX).collect();
    let label: Vec<u64> = mesh.edges().iter().map(|&[a, b]| hops[a].saturating_add(hops[b])).collect();
    let height: Vec<f64> = (0..n).map(|e| {
        let (p, q) = mesh.segment(e);
        0.5 * (p.z + q.z)
    }).collect();

    // Peel and prune.
    let t_peel = Instant::now();
    let tie: Option<Vec<u64>> = match opts.constraints {
        Constraints::Paper | Constraints::TraversalFirst => None,
        // Height in micrometres: higher edges are peeled first (printed last).
        Constraints::FineLevels => Some(height.iter().map(|h| (h.max(0.0) * 1000.0) as u64).collect()),
        Constraints::Seeded(seed) => Some((0..n as u64).map(|v| mix(seed, v)).collect()),
    };
    let mut peeled = peel::peel(graph, &label, &active, tie.as_deref());
    let arcs_after_peel = peeled.kept.iter().filter(|k| **k).count();
    let peel_ms = t_peel.elapsed().as_secs_f64() * 1e3;
    let t_prune = Instant::now();
    let removed = match opts.constraints {
        Constraints::Paper | Constraints::FineLevels => prune::prune_by_target(graph, &mut peeled, &height),
        Constraints::TraversalFirst => prune::prune(graph, &mut peeled, |a| {
            let (v, u) = graph.arc_ends(a);
            // Most contradicting first, then the paper's order.
            -(label[v] as f64 - label[u] as f64) * 1e6 + height[u]
        }),
        Constraints::Seeded(seed) => prune::prune(graph, &mut peeled, |a| mix(seed ^ 0xA5A5, a as u64) as f64),
    };
    let prune_ms = t_prune.elapsed().as_secs_f64() * 1e3;

    let core = cyclic_core(graph, &peeled.remaining);
    let in_r: Vec<bool> = {
        let mut v = vec![false; n];
        for &e in &peeled.remaining {
            v[e] = true;
        }
        v
    };
    // R takes no part in the traversal: its edges cannot be printed collision-free.
    let traversal_active: Vec<bool> = (0..n).map(|e| active[e] && !in_r[e]).collect();
    let mut succ = vec![Vec::new(); n];
    let mut pred = vec![Vec::new(); n];
    for arc in 0..graph.arcs() {
        if peeled.kept[arc] {
            let (v, u) = graph.arc_ends(arc);
            if traversal_active[v] && traversal_active[u] {
                succ[v].push(u as u32);
                pred[u].push(v as u32);
            }
        }
    }
    let vertex_field: Vec<f64> = opts.field.values(mesh, &platform);
    let edge_field: Vec<f64> = mesh.edges().iter().map(|&[a, b]| 0.5 * (vertex_field[a] + vertex_field[b])).collect();

    let mean_edge = (0..n).map(|e| {
        let (p, q) = mesh.segment(e);
        p.distance(q)
    }).sum::<f64>() / n.max(1) as f64;
    let input = Inputs { mesh, graph, platform: platform.clone(), vertex_field, edge_field, angles: strips::Angles::new(dirs.dirs()), mean_edge };
    let rules = Precedence { active: traversal_active, succ, pred };
    // One traversal: the paper's strips (`None`) or one way of long ones; its
    // orientations are chosen apart (`orient`), so that ways which cannot win skip them.
    let traverse = |long: Option<LongStrips>| {
        let t = Instant::now();
        let mut traverser = Traverser::new(&input, &rules, long);
        let outcome = if rules.active.iter().any(|a| *a) { traverser.traverse(opts.min_cut) } else { Traversal::Done };
        let Traverser { progress, steps, counts, .. } = traverser;
        let order_ms = t.elapsed().as_secs_f64() * 1e3;
        Run { outcome, progress, steps, counts, chosen: Vec::new(), order_ms, orient_ms: 0.0 }
    };
    let orient = |run: &mut Run, long: Option<LongStrips>| {
        let t = Instant::now();
        run.chosen = match long {
            None => strips::choose_orientations(&run.steps, dirs.dirs(), &input.angles),
            Some(_) => strips::choose_orientations_whole(&run.steps, &input.angles, STRIP_POSE_WEIGHT),
        };
        run.orient_ms = t.elapsed().as_secs_f64() * 1e3;
    };
    let mut chosen_run: Run;
    let mut strip_rule = None;
    if opts.strips == StripRule::Long {
        // Every way of long strips; the one with the fewest extrusion starts (counted as
        // the G-code will have them, `Run::starts`) whose rotation is within the budget of the paper's
        // strips, and that is complete where the paper's is (or prints as much). The
        // paper's run goes in the same parallel batch as the long ones.
        use rayon::prelude::*;
        // One job per traversal, the slowest started first so that the two cores finish
        // together (the guarded ways take a few times the others, and the paper's job
        // orients its strips too: their rotation sets the budget the long ways are held
        // to); back in order after.
        let ways: Vec<Option<LongStrips>> = std::iter::once(None).chain(LongStrips::FAMILY.iter().map(|&w| Some(w))).collect();
        let mut jobs: Vec<usize> = (0..ways.len()).collect();
        jobs.sort_by_key(|&i| (!ways[i].is_some_and(|w| w.guard), ways[i].is_some()));
        let mut done: Vec<(usize, Run)> = jobs
            .into_par_iter()
            .with_max_len(1)
            .map(|i| {
                let mut run = traverse(ways[i]);
                if ways[i].is_none() {
                    orient(&mut run, None);
                }
                (i, run)
            })
            .collect();
        done.sort_by_key(|(i, _)| *i);
        let mut runs: Vec<Run> = done.into_iter().map(|(_, r)| r).collect();
        let paper = runs.remove(0);
        let fits = |r: &Run, paper: &Run, budget: f64| {
            let done = matches!(r.outcome, Traversal::Done) || (!matches!(paper.outcome, Traversal::Done) && r.steps.len() >= paper.steps.len());
            done && rotation_deg(&r.chosen, dirs.dirs()) <= budget + 1e-9
        };
        // The ways two at a time, skipping those that cannot win.
        let bounds: Vec<usize> = runs.iter().map(Run::starts_bound).collect();
        let budget = STRIP_ROTATION_BUDGET * rotation_deg(&paper.chosen, dirs.dirs());
        let best = least_fitting(&bounds, every_way(), |batch| {
            match *batch {
                [i] => orient(&mut runs[i], Some(LongStrips::FAMILY[i])),
                [i, j] => {
                    let (ri, rj) = take_two(&mut runs, i, j);
                    rayon::join(|| orient(ri, Some(LongStrips::FAMILY[i])), || orient(rj, Some(LongStrips::FAMILY[j])));
                }
                _ => unreachable!("batches of one or two ways"),
            }
            #[cfg(test)]
            tests::ORIENTED.with(|c| c.set(c.get() + batch.len()));
            batch.iter().map(|&k| fits(&runs[k], &paper, budget).then(|| runs[k].starts())).collect()
        });
        let (order, orient) = runs.iter().fold((paper.order_ms, paper.orient_ms), |(a, b), r| (a + r.order_ms, b + r.orient_ms));
        match best {
            Some((starts, i)) if starts <= paper.starts() => {
                strip_rule = Some(LongStrips::FAMILY[i].name());
                chosen_run = runs.into_iter().nth(i).expect("index of a run");
            }
            Some(_) => {
                strip_rule = Some("paper (no long strips start less often)".to_string());
                chosen_run = paper;
            }
            None => {
                strip_rule = Some("paper (no long strips complete within the rotation budget)".to_string());
                chosen_run = paper;
            }
        }
        (chosen_run.order_ms, chosen_run.orient_ms) = (order, orient);
    } else {
        chosen_run = traverse(None);
        orient(&mut chosen_run, None);
    }
    let Run { outcome, progress, steps: mut raw_steps, mut counts, mut chosen, order_ms, mut orient_ms } = chosen_run;

    // Long rule: runs of the kept plan joined where a move saves starts (issue 15).
    let joins = (opts.strips == StripRule::Long).then(|| {
        let t = Instant::now();
        let moves = join::Joiner { mesh, graph, platform: &input.platform }.join(&mut raw_steps, &mut chosen);
        if moves > 0 {
            counts.strips = raw_steps.last().map_or(0, |s| s.strip + 1);
        }
        orient_ms += t.elapsed().as_secs_f64() * 1e3;
        moves
    });

    // `--stiffness order`: the orientations of the steps chosen above are chosen again with
    // the touches priced in (issue 16).
    let t_orient = Instant::now();
    let touch_costs = opts.touch.as_ref().and_then(|t| touch::TouchCosts::new(mesh, &input.platform, t, &raw_steps));
    if let Some(tc) = &touch_costs {
        chosen = touch::choose_orientations(&raw_steps, dirs.dirs(), &input.angles, tc);
        orient_ms += t_orient.elapsed().as_secs_f64() * 1e3;
    }

    // Status and unprinted edges with reasons.
    let status = if !peeled.remaining.is_empty() {
        Status::Infeasible
    } else if matches!(outcome, Traversal::Stuck(_)) || active.iter().any(|a| !a) {
        Status::Stuck
    } else {
        Status::Complete
    };
    let cut: Vec<EdgeId> = match &outcome {
        Traversal::Stuck(c) => c.clone(),
        Traversal::Done => Vec::new(),
    };
    let mut unprinted = Vec::new();
    for e in 0..n {
        if progress.printed[e] {
            continue;
        }
        let reason = if !active[e] {
            Reason::OffPlatform
        } else if in_r[e] && core.binary_search(&e).is_ok() {
            Reason::CyclicCore
        } else if in_r[e] {
            Reason::InR
        } else if cut.binary_search(&e).is_ok() {
            match rules.pred[e].iter().find(|&&x| !progress.printed[x as usize]) {
                Some(&x) => Reason::CutNeedsFirst { edge: x as EdgeId },
                None => Reason::CutNoOrientation,
            }
        } else {
            Reason::BeyondCut
        };
        unprinted.push(Unprinted { edge: e, reason });
    }

    // Physical sanity per step: the cantilever span (length of a strand whose far end
    // joins nothing yet) and the strand's angle to gravity (0° vertical, 90° level).
    let mut held = platform.clone();
    let mut physics = Vec::with_capacity(raw_steps.len());
    let (mut max_span, mut long) = (0.0f64, Vec::new());
    for (i, st) in raw_steps.iter().enumerate() {
        let (p, q) = (mesh.vertices()[st.from], mesh.vertices()[st.to]);
        let len = p.distance(q);
        let span = if held[st.to] { 0.0 } else { len };
        let gravity = ((q - p).z.abs() / len.max(1e-12)).clamp(0.0, 1.0).acos().to_degrees();
        max_span = max_span.max(span);
        if len > printer.gcode.max_strand_mm {
            long.push(i);
        }
        held[st.from] = true;
        held[st.to] = true;
        physics.push([round3(span), round3(gravity)]);
    }
    // Steps with orientations and platform angles.
    let mut steps = Vec::with_capacity(raw_steps.len());
    let mut total_rotation = 0.0;
    let mut prev_dir: Option<glam::DVec3> = None;
    let poses = crate::machine::poses(&printer.kinematics, chosen.iter().map(|&k| dirs.dirs()[k].to_array()));
    for ((s, &k), pose) in raw_steps.iter().zip(&chosen).zip(poses) {
        let w = dirs.dirs()[k];
        let pa = PlatformAngles::from(pose);
        if let Some(p) = prev_dir {
            total_rotation += p.dot(w).clamp(-1.0, 1.0).acos().to_degrees();
        }
        prev_dir = Some(w);
        steps.push(Step { edge: s.edge, from: s.from, to: s.to, orientation: w.to_array(), strip: s.strip, platform: pa });
    }

    // Orientation changes inside a strip: each lifts the nozzle and turns the platform.
    let pose_breaks = (1..raw_steps.len()).filter(|&i| raw_steps[i].strip == raw_steps[i - 1].strip && chosen[i] != chosen[i - 1]).count();

    let mut sched = Schedule::new(
        status,
        printer.clone(),
        mesh.vertices().iter().map(|v| v.to_array()).collect(),
        mesh.edges().to_vec(),
        mesh.faces().to_vec(),
    );
    sched.steps = steps;
    sched.unprinted = unprinted;
    let cs = graph.stats();
    sched.stats = Stats {
        edges: Some(n),
        orientations: Some(dirs.len()),
        collision_method: Some(cs.method.clone()),
        constraints: Some(opts.constraints.name()),
        field: Some(opts.field.name()),
        arcs: Some(graph.arcs()),
        arcs_after_peeling: Some(arcs_after_peel),
        arcs_after_pruning: Some(arcs_after_peel - removed),
        levels: Some(peeled.levels.len()),
        remaining_r: Some(peeled.remaining.clone()),
        cyclic_core: Some(core),
        blocking_cut: Some(cut),
        strips: Some(counts.strips),
        contour_iterations: Some(counts.iterations),
        min_cut_steps: Some(counts.refined_steps),
        algorithm2_fallbacks: Some(counts.fallbacks),
        total_rotation_deg: Some(round3(total_rotation)),
        // Written for the long rule only, so the paper's plans stay as they were.
        strip_rule,
        strip_pose_breaks: (opts.strips != StripRule::Paper).then_some(pose_breaks),
        strip_pose_ends: (opts.strips != StripRule::Paper).then_some(counts.pose_ends),
        strip_joins: joins,
        printed: Some(sched.steps.len()),
        max_cantilever_mm: Some(round3(max_span)),
        strands_over_max_strand: Some(long),
        unprinted: Some(sched.unprinted.len()),
        timings_ms: opts.timings.then(|| Timings {
            collide: round3(cs.millis),
            peel: round3(peel_ms),
            prune: round3(prune_ms),
            order: round3(order_ms),
            orient: round3(orient_ms),
            plan_total: round3(t0.elapsed().as_secs_f64() * 1e3),
        }),
        ..Stats::default()
    };
    sched.peel_levels = Some(peeled.level_of.clone());
    // Per step: [cantilever span mm, angle to gravity deg].
    sched.step_physics = Some(physics);
    sched
}

/// The edges of R that lie on a cycle of collision arcs inside R (strongly connected
/// components of more than one node): the cause of infeasibility, as in Figure 7.
fn cyclic_core(g: &CollisionGraph, r: &[EdgeId]) -> Vec<EdgeId> {
    use petgraph::graph::DiGraph;
    let mut sub: DiGraph<EdgeId, ()> = DiGraph::new();
    let mut node = std::collections::HashMap::new();
    for &e in r {
        node.insert(e, sub.add_node(e));
    }
    for &e in r {
        for (_, b) in g.out_arcs(e) {
            if let Some(&nb) = node.get(&b) {
                sub.add_edge(node[&e], nb, ());
            }
        }
    }
    let mut core: Vec<EdgeId> =
        petgraph::algo::tarjan_scc(&sub).into_iter().filter(|c| c.len() > 1).flatten().map(|n| sub[n]).collect();
    core.sort_unstable();
    core
}

fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

/// Levels of peeling, for pictures: `None` for edges in R or not active.
pub fn peel_levels(s: &Schedule) -> Vec<Option<usize>> {
    s.peel_levels.clone().unwrap_or_else(|| vec![None; s.edges.len()])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collide::{collide, CollideOptions};
    use crate::place::{place, PlaceOptions, UpAxis};
    use std::cell::Cell;

    thread_local! {
        /// Set: the long rule orients every way, skipping none.
        pub(super) static EVERY_WAY: Cell<bool> = const { Cell::new(false) };
        /// Ways of long strips oriented, counted on this thread.
        pub(super) static ORIENTED: Cell<usize> = const { Cell::new(0) };
    }

    /// The ways skipped for their bound on starts change no plan: each mesh planned with
    /// and without the skipping gives the same schedule, and some ways were skipped.
    #[test]
    fn ways_that_cannot_win_are_skipped_without_changing_the_plan() {
        use crate::generate as g;
        let printer = Printer::default();
        let dirs = printer.orientations();
        let meshes = [
            (g::quad_sphere(4, 40.0), Some(80.0)),
            (g::torus(20.0, 8.0, 16, 8, true), Some(80.0)),
            (g::random_polygon_mesh(5, 8, 8.0, 0.4, 0.3), None),
            (g::tube(15.0, 40.0, 12, 6), None),
            (g::klein_bottle(8.0, 24, 12), Some(80.0)),
        ];
        let (mut skipped, mut ways) = (0, 0);
        for (i, (raw, height)) in meshes.into_iter().enumerate() {
            let (m, _) = WireMesh::try_new(raw).unwrap();
            let opts = PlaceOptions { up: UpAxis::PosZ, extra_rotation: glam::DMat3::IDENTITY, unit_mm: 1.0, height_mm: height };
            let mesh = place(&m, &opts).unwrap().0;
            let graph = collide(&mesh, &printer, &dirs, &CollideOptions::default()).unwrap();
            let run = |every: bool| {
                EVERY_WAY.with(|c| c.set(every));
                ORIENTED.with(|c| c.set(0));
                let s = plan(&mesh, &printer, &dirs, &graph, &PlanOptions::default());
                (serde_json::to_string(&s).unwrap(), ORIENTED.with(|c| c.get()))
            };
            let (all, oriented_all) = run(true);
            let (some, oriented) = run(false);
            EVERY_WAY.with(|c| c.set(false));
            assert_eq!(oriented_all, LongStrips::FAMILY.len(), "mesh {i}");
            assert!(all == some, "mesh {i}: the plan changed when ways were skipped");
            skipped += oriented_all - oriented;
            ways += oriented_all;
        }
        assert!(skipped > 0, "no way skipped on any mesh: the test shows nothing");
        assert!(skipped < ways);
    }

    /// [`least_fitting`] against the least over every way, on random ways (bounds at
    /// most the starts, some ways unfit): the same answer, and fewer ways visited.
    #[test]
    fn least_fitting_finds_the_least_of_every_way() {
        let mut rng = crate::testutil::Lcg::new(11);
        let mut saved = 0;
        for round in 0..2000 {
            let n = 1 + (rng.next_u64() % 9) as usize;
            let starts: Vec<usize> = (0..n).map(|_| 20 + (rng.next_u64() % 30) as usize).collect();
            let bounds: Vec<usize> = starts.iter().map(|&s| s - (rng.next_u64() % 25).min(s as u64) as usize).collect();
            let fit: Vec<bool> = (0..n).map(|_| rng.next_u64() % 3 != 0).collect();
            let truth = (0..n).filter(|&i| fit[i]).map(|i| (starts[i], i)).min();
            for every in [false, true] {
                let mut visited = Vec::new();
                let got = least_fitting(&bounds, every, |batch| {
                    assert!((1..=2).contains(&batch.len()), "batch {batch:?}");
                    visited.extend_from_slice(batch);
                    batch.iter().map(|&k| fit[k].then_some(starts[k])).collect()
                });
                assert_eq!(got, truth, "round {round}, every {every}: bounds {bounds:?}, starts {starts:?}, fit {fit:?}");
                visited.sort_unstable();
                visited.dedup();
                if every {
                    assert_eq!(visited.len(), n);
                } else {
                    saved += n - visited.len();
                }
            }
        }
        assert!(saved > 0);
    }
}
