//! Baselines that wireplan is compared against: breadth-first and ascending-height orders
//! with the best free orientation per edge (the paper's Figure 4), an On-the-Fly-Print-style
//! fixed order by height bands, and WirePrint-style horizontal slicing for a vertical nozzle
//! (Figure 12). Each yields a [`Schedule`] that `check` judges; an edge a baseline cannot
//! print is listed in `unprinted` with the reason, never hidden. No peeling, no look-ahead,
//! no files; the collision graph is built by the caller.
//!
//! All of them share one greedy executor, [`execute`]: the edges are taken in the
//! baseline's order, and at its turn an edge is
//!
//! - printed from a supported end (a platform vertex or a vertex of an edge printed
//!   earlier) in the best orientation that is free at that moment: not in the platform set,
//!   not in the self set for that start, and not in R_c(e, b) for any edge b printed before
//!   (`blocked = self_set(e, end) | platform_set(e) | ∪ arc_set(e→b)`). "Best" is the
//!   orientation closest to the previous step's (+z before the first step), ties to the
//!   least tilt, then to the lower index in D; between two supported ends the better
//!   orientation wins, ties to the end where the previous step stopped (longer strips);
//! - skipped into `unprinted` when it has a supported end but no free orientation from any
//!   supported end (the red edges of Figure 4);
//! - deferred to the end of the order, once, when neither end is supported; if it is still
//!   unsupported at its second turn it is skipped into `unprinted`.
//!
//! A schedule with every edge printed has status `complete`, otherwise `stuck`.

pub mod bfs;
pub mod fixed;
pub mod height;
pub mod wireprint;

use std::collections::VecDeque;

use glam::DVec3;

use crate::collide::{full_set, CollisionGraph};
use crate::mesh::{EdgeId, VertexId, WireMesh};
use crate::printer::{Orientations, Printer};
use crate::schedule::{PlatformAngles, Reason, Schedule, Stats, Status, Step, Unprinted};

/// One entry of a baseline's order: the edge and, optionally, the end it should be drawn
/// from (tried first; the other end is tried when that one is unsupported or closed).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Turn {
    /// The edge.
    pub edge: EdgeId,
    /// Preferred start vertex, if the baseline has one.
    pub from: Option<VertexId>,
}

impl Turn {
    /// An entry without a preferred start.
    pub fn any(edge: EdgeId) -> Turn {
        Turn { edge, from: None }
    }
}

/// Runs the greedy executor (module docs) over `order` and returns the schedule, with
/// `name` and the counts by reason in `stats`. Edges missing from `order` are appended in
/// index order; repeated entries are ignored.
pub fn execute(mesh: &WireMesh, printer: &Printer, dirs: &Orientations, graph: &CollisionGraph, order: &[Turn], name: &str) -> Schedule {
    let n = mesh.edges().len();
    let words = graph.words();
    let full = full_set(dirs.len());
    let d = dirs.dirs();
    let mut supported = crate::place::platform_vertices(mesh, printer.platform_tolerance_mm);
    let mut printed = vec![false; n];
    let mut queued = vec![false; n];
    let mut blocked = vec![0u64; n * words];
    let mut queue: VecDeque<(Turn, bool)> = VecDeque::with_capacity(n);
    for t in order {
        if t.edge < n && !queued[t.edge] {
            queued[t.edge] = true;
            queue.push_back((*t, false));
        }
    }
    for (e, q) in queued.iter().enumerate() {
        if !q {
            queue.push_back((Turn::any(e), false));
        }
    }
    let mut steps: Vec<Step> = Vec::with_capacity(n);
    let mut unprinted = Vec::new();
    let (mut no_orientation, mut unsupported, mut deferred) = (0usize, 0usize, 0usize);
    let mut prev_w = DVec3::Z;
    let mut prev_to: Option<VertexId> = None;
    let mut strip = 0usize;
    let mut total_rotation = 0.0;
    while let Some((turn, retried)) = queue.pop_front() {
        let e = turn.edge;
        let [a, b] = mesh.edges()[e];
        let ends: Vec<VertexId> = match turn.from {
            Some(v) if v == b => vec![b, a],
            _ => vec![a, b],
        };
        let starts: Vec<VertexId> = ends.iter().copied().filter(|&v| supported[v]).collect();
        if starts.is_empty() {
            if retried {
                unsupported += 1;
                unprinted.push(Unprinted { edge: e, reason: Reason::Unsupported });
            } else {
                deferred += 1;
                queue.push_back((turn, true));
            }
            continue;
        }
        // Best (start, orientation): closest to the previous orientation, then least tilt,
        // then continuity, then the order of `starts` (preferred end first).
        let mut best: Option<(VertexId, usize, f64, f64, bool)> = None;
        for &s in &starts {
            let end = usize::from(s != a);
            let self_set = graph.self_set(e, end);
            let plat = graph.platform_set(e);
            let bl = &blocked[e * words..(e + 1) * words];
            let mut pick: Option<(usize, f64, f64)> = None;
            for (k, w) in d.iter().enumerate() {
                let (wi, bi) = (k / 64, 1u64 << (k % 64));
                if full[wi] & bi == 0 || (self_set[wi] | plat[wi] | bl[wi]) & bi != 0 {
                    continue;
                }
                let c = w.dot(prev_w);
                if pick.is_none_or(|(_, pc, pz)| c > pc || (c == pc && w.z > pz)) {
                    pick = Some((k, c, w.z));
                }
            }
            if let Some((k, c, z)) = pick {
                let cont = prev_to == Some(s);
                let better = match best {
                    None => true,
                    Some((_, _, bc, bz, bcont)) => c > bc || (c == bc && (z > bz || (z == bz && cont && !bcont))),
                };
                if turn.from.is_some() && best.is_some() {
                    // A preferred start that is open wins outright.
                    continue;
                }
                if better {
                    best = Some((s, k, c, z, cont));
                }
            }
        }
        let Some((from, k, _, _, _)) = best else {
            no_orientation += 1;
            unprinted.push(Unprinted { edge: e, reason: Reason::NoFreeOrientation });
            continue;
        };
        let to = if from == a { b } else { a };
        let w = d[k];
        if prev_to != Some(from) && !steps.is_empty() {
            strip += 1;
        }
        if !steps.is_empty() {
            total_rotation += prev_w.dot(w).clamp(-1.0, 1.0).acos().to_degrees();
        }
        steps.push(Step { edge: e, from, to, orientation: w.to_array(), strip, platform: PlatformAngles { b_deg: 0.0, c_deg: 0.0 } });
        prev_w = w;
        prev_to = Some(to);
        printed[e] = true;
        supported[a] = true;
        supported[b] = true;
        for (arc, x) in graph.in_arcs(e) {
            if !printed[x] {
                graph.arc_set(arc).or_into(&mut blocked[x * words..(x + 1) * words]);
            }
        }
    }
    unprinted.sort_by_key(|u| u.edge);
    let status = if unprinted.is_empty() { Status::Complete } else { Status::Stuck };
    let mut s = Schedule::new(status, printer.clone(), mesh.vertices().iter().map(|v| v.to_array()).collect(), mesh.edges().to_vec(), mesh.faces().to_vec());
    s.stats = Stats {
        baseline: Some(name.to_string()),
        edges: Some(n),
        orientations: Some(dirs.len()),
        printed: Some(steps.len()),
        unprinted: Some(unprinted.len()),
        no_free_orientation: Some(no_orientation),
        unsupported: Some(unsupported),
        deferred: Some(deferred),
        strips: Some(if steps.is_empty() { 0 } else { strip + 1 }),
        total_rotation_deg: Some((total_rotation * 1000.0).round() / 1000.0),
        ..Stats::default()
    };
    s.steps = steps;
    crate::machine::assign_poses(&mut s);
    s.unprinted = unprinted;
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collide::{collide, CollideOptions};
    use crate::generate;

    use crate::testutil::placed;

    #[test]
    fn executor_defers_once_then_drops_unsupported_and_passes_check() {
        // A tetrahedron plus a floating edge that touches nothing: the floating edge is
        // deferred once and then listed as unsupported; the rest is printed and valid.
        let mut raw = generate::tetrahedron(30.0);
        let base = raw.positions.len();
        raw.positions.extend([DVec3::new(40.0, 0.0, 10.0), DVec3::new(50.0, 0.0, 10.0)]);
        raw.lines.push([base, base + 1]);
        let mesh = placed(raw);
        let p = Printer { orientation_count: 60, ..Printer::default() };
        let dirs = p.orientations();
        let g = collide(&mesh, &p, &dirs, &CollideOptions::default()).unwrap();
        // Worst order on purpose: the floating edge and the rising edges first.
        let mut order: Vec<Turn> = (0..mesh.edges().len()).rev().map(Turn::any).collect();
        order.insert(0, Turn::any(order.len() - 1));
        let s = execute(&mesh, &p, &dirs, &g, &order, "test");
        assert_eq!(s.status, Status::Stuck);
        assert_eq!(s.unprinted.len(), 1);
        assert_eq!(s.unprinted[0].reason, Reason::Unsupported);
        assert_eq!(s.steps.len(), 6);
        let r = crate::check::check_schedule(&s);
        assert!(r.valid, "{:?}", r.violations);
        assert!(s.stats.deferred.unwrap() >= 1);
    }
}
