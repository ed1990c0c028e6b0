//! Joins runs of steps after the orientations are chosen (issue 15): moves a later run —
//! steps the G-code prints without a lift, one pose, each going on from the last end —
//! whole, forwards or reversed, earlier in the order, to go on from where an earlier run
//! ends or to end where a later one begins. A move is made only when it saves starts and
//! every step stays printable: each keeps an open chosen orientation, starts from a held
//! vertex, and hangs no strand beyond the long rule's limits where it did not before.
//! Never adds rotation. Builds no strips and chooses no orientation but the pose a moved
//! run takes from the run it joins.
//!
//! # Why a move is safe
//! Moving run C from positions `cs..ce` to `p < cs` changes what is printed before three
//! groups of steps:
//! - C's own steps see fewer printed edges (those before `p`, and C's earlier steps), so
//!   an orientation open for them before stays open when C keeps its direction and pose;
//!   otherwise each step's pose is tested against the arcs to what is now before it.
//! - The steps in `p..cs` now see C: their chosen orientations must lie outside R_c of
//!   the arcs into C's edges.
//! - The steps after `ce` see the same edges.
//!
//! Rotation: C takes the pose of the step before `p` or after it, so no turn is added
//! there, and where C leaves, the turn between its neighbours is at most the two turns
//! into and out of C (the triangle inequality on the sphere).

use std::ops::Range;

use super::peel::bit;
use super::strips::{may_hang_free, open_after, record_hold, RawStep};
use crate::collide::CollisionGraph;
use crate::mesh::WireMesh;

/// Passes over the runs after the first; each pass tries every run once.
const MAX_PASSES: usize = 4;

/// The runs of `steps` the G-code prints without a lift: each step goes on from the last
/// step's end in its orientation.
fn runs(steps: &[RawStep], chosen: &[usize]) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=steps.len() {
        if i == steps.len() || steps[i].from != steps[i - 1].to || chosen[i] != chosen[i - 1] {
            out.push(start..i);
            start = i;
        }
    }
    out
}

/// A move of run `run` (forwards or `reversed`) to just before position `at`, in pose
/// `pose`, saving `gain` starts. `front`: it goes on from the run ending at `at`;
/// `back`: the run starting at `at` goes on from it; `closes`: its old neighbours join.
#[derive(Debug, Clone)]
struct Move {
    run: Range<usize>,
    at: usize,
    reversed: bool,
    pose: usize,
    front: bool,
    back: bool,
    closes: bool,
}

impl Move {
    fn gain(&self) -> usize {
        usize::from(self.front) + usize::from(self.back) + usize::from(self.closes)
    }

    /// The new order as (old index, from, to), lazily.
    fn order<'a>(&'a self, steps: &'a [RawStep]) -> impl Iterator<Item = (usize, usize, usize)> + 'a {
        let Range { start: cs, end: ce } = self.run.clone();
        let rev = self.reversed;
        let moved = (cs..ce).map(move |k| if rev { cs + ce - 1 - k } else { k });
        (0..self.at)
            .map(move |i| (i, steps[i].from, steps[i].to))
            .chain(moved.map(move |i| if rev { (i, steps[i].to, steps[i].from) } else { (i, steps[i].from, steps[i].to) }))
            .chain((self.at..cs).chain(ce..steps.len()).map(move |i| (i, steps[i].from, steps[i].to)))
    }
}

/// What the join needs besides the steps.
pub(crate) struct Joiner<'a> {
    pub mesh: &'a WireMesh,
    pub graph: &'a CollisionGraph,
    pub platform: &'a [bool],
}

impl Joiner<'_> {
    /// Steps whose start is not held, or whose strand hangs beyond the long rule's limits,
    /// in the order given (indices into it).
    fn faults(&self, order: impl Iterator<Item = (usize, usize, usize)>) -> Option<Vec<usize>> {
        let nv = self.mesh.vertices().len();
        let mut supported = self.platform.to_vec();
        let mut chain = vec![0u8; nv];
        let mut hanging = Vec::new();
        for (i, from, to) in order {
            if !supported[from] {
                return None;
            }
            if !supported[to] {
                let d = self.mesh.vertices()[to] - self.mesh.vertices()[from];
                if !may_hang_free(chain[from] as usize, d) {
                    hanging.push(i);
                }
            }
            record_hold(&mut supported, &mut chain, from, to);
        }
        hanging.sort_unstable();
        Some(hanging)
    }

    /// Whether `mv` keeps every step printable: the steps it passes keep their chosen
    /// orientations, the moved steps have its pose open, starts are held and no strand
    /// hangs that did not before (`hanging`, sorted old indices).
    fn allows(&self, mv: &Move, steps: &[RawStep], chosen: &[usize], pos: &[usize], hanging: &[usize]) -> bool {
        let g = self.graph;
        let Range { start: cs, end: ce } = mv.run.clone();
        let passed = mv.at..cs;
        // Starts held and strands within the hanging limits: the cheapest test, and the
        // one most moves fail.
        match self.faults(mv.order(steps)) {
            None => return false,
            Some(now) if !now.iter().all(|i| hanging.binary_search(i).is_ok()) => return false,
            Some(_) => {}
        }
        // The steps passed: outside R_c of their arcs into the moved edges, found from
        // whichever side has fewer arcs to look at.
        for st in &steps[cs..ce] {
            let c = st.edge;
            let ins = g.in_degree(c);
            if passed.len() * 16 < ins {
                for k in passed.clone() {
                    if g.find_arc(steps[k].edge, c).is_some_and(|arc| g.arc_set(arc).contains(chosen[k])) {
                        return false;
                    }
                }
            } else {
                for (arc, src) in g.in_arcs(c) {
                    let k = pos[src];
                    if passed.contains(&k) && g.arc_set(arc).contains(chosen[k]) {
                        return false;
                    }
                }
            }
        }
        // The moved steps, when their direction or pose changes.
        if mv.reversed || mv.pose != chosen[cs] {
            let new_index = |k: usize| if mv.reversed { ce - 1 - k } else { k - cs };
            for (k, st) in steps.iter().enumerate().take(ce).skip(cs) {
                let from = if mv.reversed { st.to } else { st.from };
                let end = usize::from(self.mesh.edges()[st.edge][0] != from);
                if bit(g.self_set(st.edge, end), mv.pose) || bit(g.platform_set(st.edge), mv.pose) {
                    return false;
                }
                for (arc, t) in g.out_arcs(st.edge) {
                    let kt = pos[t];
                    let before = kt < mv.at || ((cs..ce).contains(&kt) && new_index(kt) < new_index(k));
                    if before && g.arc_set(arc).contains(mv.pose) {
                        return false;
                    }
                }
            }
        }
        true
    }

    /// The moves of run `ri` worth making, most saved starts first.
    fn candidates(&self, ri: usize, runs: &[Range<usize>], steps: &[RawStep], chosen: &[usize]) -> Vec<Move> {
        let c = runs[ri].clone();
        let (sv, ev) = (steps[c.start].from, steps[c.end - 1].to);
        let first = |r: &Range<usize>| (steps[r.start].from, chosen[r.start]);
        let last = |r: &Range<usize>| (steps[r.end - 1].to, chosen[r.end - 1]);
        // Its old neighbours join once it leaves.
        let closes = ri > 0 && ri + 1 < runs.len() && last(&runs[ri - 1]) == first(&runs[ri + 1]);
        let mut out = Vec::new();
        for ai in 0..ri {
            // Before run `ai + 1` (or where C is, when that is C).
            let at = runs[ai].end;
            let (end, pose) = last(&runs[ai]);
            let next = if ai + 1 < ri { Some(&runs[ai + 1]) } else { runs.get(ri + 1) };
            for reversed in [false, true] {
                let (start_v, end_v) = if reversed { (ev, sv) } else { (sv, ev) };
                if reversed && sv == ev {
                    continue;
                }
                let front = end == start_v;
                // The back join alone: C takes the next run's pose.
                let back_pose = next.map(first).filter(|&(v, _)| v == end_v).map(|(_, k)| k);
                let moves_away = ai + 1 < ri;
                let mut push = |pose: usize, front: bool, back: bool| {
                    let mv = Move { run: c.clone(), at, reversed, pose, front, back, closes: closes && moves_away };
                    if mv.gain() > 0 {
                        out.push(mv);
                    }
                };
                if front {
                    push(pose, true, back_pose == Some(pose));
                } else if let Some(bp) = back_pose {
                    push(bp, false, true);
                }
            }
        }
        // Before the first run: C starts on the platform and the first run goes on from it.
        if ri > 0 {
            for reversed in [false, true] {
                let (start_v, end_v) = if reversed { (ev, sv) } else { (sv, ev) };
                let (v, pose) = first(&runs[0]);
                if v == end_v && self.platform[start_v] {
                    let mv = Move { run: c.clone(), at: 0, reversed, pose, front: false, back: true, closes };
                    out.push(mv);
                }
            }
        }
        // Most starts saved first; then the earliest place, forwards before reversed.
        out.sort_by_key(|m| (std::cmp::Reverse(m.gain()), m.at, m.reversed));
        out
    }

    /// Makes `mv`: reorders the steps, their poses and strip labels, and updates the open
    /// sets of the steps whose printed-before edges changed.
    fn apply(&self, mv: &Move, steps: &mut Vec<RawStep>, chosen: &mut Vec<usize>, label: &mut Vec<usize>, pos: &[usize]) {
        let g = self.graph;
        let Range { start: cs, end: ce } = mv.run.clone();
        // The steps passed no longer have the orientations in R_c of their arcs into C.
        for k in cs..ce {
            for (arc, src) in g.in_arcs(steps[k].edge) {
                let j = pos[src];
                if (mv.at..cs).contains(&j) {
                    let set = g.arc_set(arc);
                    steps[j].open.retain(|&o| !set.contains(o as usize));
                }
            }
        }
        // Labels: C joins the strip it goes on from, else the one it leads into.
        let c_label = if mv.front { label[mv.at - 1] } else if mv.at < cs { label[mv.at] } else { label.get(ce).copied().unwrap_or(label[cs]) };
        let m = ce - cs;
        let order: Vec<(usize, usize, usize)> = mv.order(steps).collect();
        let mut new_steps = Vec::with_capacity(steps.len());
        let mut new_chosen = Vec::with_capacity(steps.len());
        let mut new_label = Vec::with_capacity(steps.len());
        for (i, from, to) in order {
            let moved = (cs..ce).contains(&i);
            let open = if moved { Vec::new() } else { std::mem::take(&mut steps[i].open) };
            new_steps.push(RawStep { edge: steps[i].edge, from, to, strip: steps[i].strip, open });
            new_chosen.push(if moved { mv.pose } else { chosen[i] });
            new_label.push(if moved { c_label } else { label[i] });
        }
        // One strip: C and the run that goes on from it; C's old neighbours when they join
        // (the last step before C's old place and the first after it).
        let mut merge = |keep: usize, with: usize| {
            let (keep, with) = (new_label[keep], new_label[with]);
            new_label.iter_mut().filter(|l| **l == with).for_each(|l| *l = keep);
        };
        if mv.back && mv.at + m < new_steps.len() {
            merge(mv.at, mv.at + m);
        }
        if mv.closes && ce < new_steps.len() {
            merge(cs - 1 + m, ce);
        }
        // The moved steps' open sets, against what is now printed before each.
        let mut before = vec![false; self.mesh.edges().len()];
        for (k, st) in new_steps.iter_mut().enumerate() {
            if (mv.at..mv.at + (ce - cs)).contains(&k) {
                st.open = open_after(self.graph, self.mesh, st.edge, st.from, &before);
            }
            before[st.edge] = true;
        }
        *steps = new_steps;
        *chosen = new_chosen;
        *label = new_label;
    }

    /// Joins runs of `steps` (poses `chosen`) while a move saves starts, and numbers the
    /// strips again so that each is one run of joined steps. Returns the moves made.
    pub(crate) fn join(&self, steps: &mut Vec<RawStep>, chosen: &mut Vec<usize>) -> usize {
        let n = self.mesh.edges().len();
        let mut label: Vec<usize> = steps.iter().map(|s| s.strip).collect();
        let mut moves = 0;
        for _ in 0..MAX_PASSES {
            let before = moves;
            let mut ri = 1;
            let mut state = None;
            loop {
                let (rs, pos, hanging) = state.get_or_insert_with(|| {
                    let mut pos = vec![usize::MAX; n];
                    for (k, st) in steps.iter().enumerate() {
                        pos[st.edge] = k;
                    }
                    // A plan with a start that is not held (none the traversal makes) is
                    // left as it is: every move would be refused.
                    let hanging = self.faults(steps.iter().enumerate().map(|(i, s)| (i, s.from, s.to)));
                    let rs = if hanging.is_some() { runs(steps, chosen) } else { Vec::new() };
                    (rs, pos, hanging.unwrap_or_default())
                });
                if ri >= rs.len() {
                    break;
                }
                match self.candidates(ri, rs, steps, chosen).into_iter().find(|mv| self.allows(mv, steps, chosen, pos, hanging)) {
                    Some(mv) => {
                        let pos = std::mem::take(pos);
                        self.apply(&mv, steps, chosen, &mut label, &pos);
                        state = None;
                        moves += 1;
                    }
                    None => ri += 1,
                }
            }
            if moves == before {
                break;
            }
        }
        // Strips: a new one wherever the label changes or a step does not go on from the
        // last end.
        let mut id = 0;
        for i in 0..steps.len() {
            if i > 0 && (label[i] != label[i - 1] || steps[i].from != steps[i - 1].to) {
                id += 1;
            }
            steps[i].strip = id;
        }
        moves
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collide::{collide, CollideOptions};
    use crate::generate as gen;
    use crate::place::{place, PlaceOptions, UpAxis};
    use crate::plan::{plan, PlanOptions, StripRule};
    use crate::printer::Printer;

    fn starts(steps: &[RawStep], chosen: &[usize]) -> usize {
        runs(steps, chosen).len()
    }

    fn rotation(chosen: &[usize], dirs: &[glam::DVec3]) -> f64 {
        chosen.windows(2).map(|w| dirs[w[0]].dot(dirs[w[1]]).clamp(-1.0, 1.0).acos()).sum()
    }

    /// The paper's strips of generated meshes, joined: fewer starts (at least one per
    /// move), no more rotation, the same edges, every step's pose open against all that
    /// is printed before it (recomputed from scratch, and equal to the open set kept),
    /// every start held, no new strand beyond the hanging limits, and strips that are
    /// numbered in order and join end to start.
    #[test]
    fn joined_runs_save_starts_and_keep_every_step_printable() {
        let printer = Printer::default();
        let dirs = printer.orientations();
        let meshes = [
            ("random polygon mesh #5", gen::random_polygon_mesh(5, 8, 8.0, 0.4, 0.3), None),
            ("quad sphere n=4", gen::quad_sphere(4, 40.0), Some(80.0)),
            ("torus standing 16x8", gen::torus(20.0, 8.0, 16, 8, true), Some(80.0)),
            ("tube 12x6", gen::tube(15.0, 40.0, 12, 6), None),
        ];
        let mut moved = 0;
        for (name, raw, height) in meshes {
            let (m, _) = WireMesh::try_new(raw).unwrap();
            let opts = PlaceOptions { up: UpAxis::PosZ, extra_rotation: glam::DMat3::IDENTITY, unit_mm: 1.0, height_mm: height };
            let mesh = place(&m, &opts).unwrap().0;
            let graph = collide(&mesh, &printer, &dirs, &CollideOptions::default()).unwrap();
            let s = plan(&mesh, &printer, &dirs, &graph, &PlanOptions { strips: StripRule::Paper, ..PlanOptions::default() });
            let platform = crate::place::platform_vertices(&mesh, printer.platform_tolerance_mm);
            let id = |w: [f64; 3]| dirs.dirs().iter().position(|d| d.to_array() == w).unwrap();
            let mut printed = vec![false; mesh.edges().len()];
            let mut steps = Vec::new();
            for st in &s.steps {
                steps.push(RawStep { edge: st.edge, from: st.from, to: st.to, strip: st.strip, open: open_after(&graph, &mesh, st.edge, st.from, &printed) });
                printed[st.edge] = true;
            }
            let mut chosen: Vec<usize> = s.steps.iter().map(|st| id(st.orientation)).collect();
            let joiner = Joiner { mesh: &mesh, graph: &graph, platform: &platform };
            let order = |steps: &[RawStep]| steps.iter().enumerate().map(|(i, s)| (i, s.from, s.to)).collect::<Vec<_>>();
            let hanging = joiner.faults(order(&steps).into_iter()).unwrap().len();
            let (starts0, rot0) = (starts(&steps, &chosen), rotation(&chosen, dirs.dirs()));
            let mut edges0: Vec<usize> = steps.iter().map(|s| s.edge).collect();
            let moves = joiner.join(&mut steps, &mut chosen);
            moved += moves;
            assert!(starts(&steps, &chosen) + moves <= starts0, "{name}: {moves} moves, starts {starts0} → {}", starts(&steps, &chosen));
            assert!(rotation(&chosen, dirs.dirs()) <= rot0 + 1e-9, "{name}: rotation grew");
            let mut edges: Vec<usize> = steps.iter().map(|s| s.edge).collect();
            edges0.sort_unstable();
            edges.sort_unstable();
            assert_eq!(edges, edges0, "{name}");
            let mut printed = vec![false; mesh.edges().len()];
            for (i, st) in steps.iter().enumerate() {
                let open = open_after(&graph, &mesh, st.edge, st.from, &printed);
                assert!(open.binary_search(&(chosen[i] as u16)).is_ok(), "{name}: step {i} in a closed pose");
                assert_eq!(st.open, open, "{name}: step {i}'s open set");
                printed[st.edge] = true;
                if i > 0 {
                    assert!(st.strip == steps[i - 1].strip || st.strip == steps[i - 1].strip + 1, "{name}: strip numbers at step {i}");
                    assert!(st.strip != steps[i - 1].strip || st.from == steps[i - 1].to, "{name}: strip {} breaks at step {i}", st.strip);
                }
            }
            assert_eq!(steps[0].strip, 0);
            let faults = joiner.faults(order(&steps).into_iter()).unwrap_or_else(|| panic!("{name}: a start is not held"));
            assert!(faults.len() <= hanging, "{name}: {} strands beyond the hanging limits, {hanging} before", faults.len());
        }
        assert!(moved > 0, "no run joined on any mesh: the test shows nothing");
    }

    /// Runs break where a step does not go on from the last end, or changes pose.
    #[test]
    fn runs_break_at_lifts_and_turns() {
        let step = |from, to| RawStep { edge: 0, from, to, strip: 0, open: Vec::new() };
        let steps = [step(0, 1), step(1, 2), step(2, 3), step(5, 6), step(6, 7)];
        assert_eq!(runs(&steps, &[0, 0, 1, 1, 1]), vec![0..2, 2..3, 3..5]);
        assert_eq!(runs(&steps, &[0; 5]), vec![0..3, 3..5]);
        assert!(runs(&[], &[]).is_empty());
    }
}
