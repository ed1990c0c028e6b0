//! Strips and orientations (section 5.3): prints a set of edges as greedy longest strips
//! honouring G' and support, computes each edge's open orientations from the actual
//! order (the paper's G'_4), then picks per strip the orientations of minimum total
//! rotation by a shortest path over (edge, orientation) layers. Chooses no edge sets.

use super::peel::bit;
use super::Traverser;
use crate::mesh::{EdgeId, VertexId};

/// A strip extension under consideration: (more to print, far end held), field, edge,
/// its open orientations.
type Candidate = ((usize, u8), f64, EdgeId, Vec<u16>);

/// One printed step before orientations are chosen.
#[derive(Debug, Clone)]
pub(crate) struct RawStep {
    pub edge: EdgeId,
    pub from: VertexId,
    pub to: VertexId,
    pub strip: usize,
    /// Open orientations at print time (ids into D).
    pub open: Vec<u16>,
}

impl Traverser<'_> {
    /// Open orientations for printing `e` from `from` now: outside the self and platform
    /// sets and outside R_c(e, b) for every printed b.
    pub(crate) fn open_now(&self, e: EdgeId, from: VertexId) -> Vec<u16> {
        let end = if self.input.mesh.edges()[e][0] == from { 0 } else { 1 };
        let g = self.input.graph;
        let mut blocked = vec![0u64; g.words()];
        for (w, (s, p)) in blocked.iter_mut().zip(g.self_set(e, end).iter().zip(g.platform_set(e))) {
            *w = s | p;
        }
        for (arc, b) in g.out_arcs(e) {
            if self.progress.printed[b] {
                for (w, r) in blocked.iter_mut().zip(g.arc_set(arc)) {
                    *w |= r;
                }
            }
        }
        (0..g.dirs()).filter(|&k| !bit(&blocked, k)).map(|k| k as u16).collect()
    }

    /// Whether every G' predecessor of `e` is printed.
    pub(crate) fn ready(&self, e: EdgeId) -> bool {
        self.rules.pred[e].iter().all(|&x| self.progress.printed[x as usize] || !self.rules.active[x as usize])
    }

    /// Prints as much of `set` as can be printed now, in greedy strips. Returns how many
    /// edges were printed.
    pub(crate) fn print_strips(&mut self, set: &[EdgeId]) -> usize {
        let mut todo: Vec<EdgeId> = set.iter().copied().filter(|&e| !self.progress.printed[e]).collect();
        todo.sort_by(|&a, &b| self.input.edge_field[a].total_cmp(&self.input.edge_field[b]).then(a.cmp(&b)));
        let mut in_set = vec![false; self.input.mesh.edges().len()];
        for &e in &todo {
            in_set[e] = true;
        }
        let mut printed = 0;
        loop {
            // Start: the lowest-field ready edge with a supported end and an open orientation.
            let mut start = None;
            for &e in &todo {
                if !in_set[e] || self.progress.printed[e] || !self.ready(e) {
                    continue;
                }
                let [a, b] = self.input.mesh.edges()[e];
                let mut ends: Vec<VertexId> = [a, b].into_iter().filter(|&v| self.progress.supported[v]).collect();
                ends.sort_by(|&x, &y| self.input.vertex_field[x].total_cmp(&self.input.vertex_field[y]).then(x.cmp(&y)));
                for v in ends {
                    let open = self.open_now(e, v);
                    if !open.is_empty() {
                        start = Some((e, v, open));
                        break;
                    }
                }
                if start.is_some() {
                    break;
                }
            }
            let Some((mut e, mut from, mut open)) = start else { break };
            let strip = self.counts.strips;
            self.counts.strips += 1;
            loop {
                let to = self.input.mesh.other_end(e, from);
                self.progress.printed[e] = true;
                in_set[e] = false;
                self.progress.supported[from] = true;
                self.progress.supported[to] = true;
                self.steps.push(RawStep { edge: e, from, to, strip, open });
                printed += 1;
                // Extend from `to`: prefer an edge whose far end has more to print, then
                // (physical sanity) one whose far end is already held, so the strand
                // bridges rather than hangs, then the lowest field value.
                let mut best: Option<Candidate> = None;
                for &f in self.input.mesh.vertex_edges(to) {
                    if !in_set[f] || self.progress.printed[f] || !self.ready(f) {
                        continue;
                    }
                    let o = self.open_now(f, to);
                    if o.is_empty() {
                        continue;
                    }
                    let far = self.input.mesh.other_end(f, to);
                    let more = self.input.mesh.vertex_edges(far).iter().filter(|&&h| h != f && in_set[h] && !self.progress.printed[h]).count();
                    let key = (more.min(1), self.progress.supported[far] as u8);
                    let fld = self.input.edge_field[f];
                    let better = match &best {
                        None => true,
                        Some((k, bf, id, _)) => key > *k || (key == *k && (fld < *bf || (fld == *bf && f < *id))),
                    };
                    if better {
                        best = Some((key, fld, f, o));
                    }
                }
                match best {
                    Some((_, _, f, o)) => {
                        e = f;
                        from = to;
                        open = o;
                    }
                    None => break,
                }
            }
        }
        printed
    }
}

/// Chooses an orientation per step: per strip, the path through the open sets of minimum
/// total rotation (plus a small preference for low tilt), starting from the previous
/// strip's last orientation.
pub(crate) fn choose_orientations(steps: &[RawStep], dirs: &[glam::DVec3]) -> Vec<usize> {
    let nd = dirs.len();
    // Angles between orientations, once: the layered search looks them up many times.
    let table: Vec<f64> = (0..nd * nd).map(|i| dirs[i / nd].dot(dirs[i % nd]).clamp(-1.0, 1.0).acos()).collect();
    let angle = |a: usize, b: usize| table[a * nd + b];
    let tilts: Vec<f64> = dirs.iter().map(|d| d.z.clamp(-1.0, 1.0).acos()).collect();
    let tilt = |a: usize| tilts[a];
    let tilt_weight = 1e-3;
    let mut chosen = vec![0usize; steps.len()];
    let mut prev: usize = 0; // +z
    let mut i = 0;
    while i < steps.len() {
        let mut j = i;
        while j < steps.len() && steps[j].strip == steps[i].strip {
            j += 1;
        }
        // Layers i..j.
        let mut cost: Vec<f64> = steps[i].open.iter().map(|&k| angle(prev, k as usize) + tilt_weight * tilt(k as usize)).collect();
        let mut back: Vec<Vec<usize>> = vec![Vec::new()];
        for s in i + 1..j {
            let cur = &steps[s].open;
            let last = &steps[s - 1].open;
            let mut ncost = vec![f64::INFINITY; cur.len()];
            let mut nb = vec![0usize; cur.len()];
            for (ci, &c) in cur.iter().enumerate() {
                for (li, &l) in last.iter().enumerate() {
                    let v = cost[li] + angle(l as usize, c as usize);
                    if v < ncost[ci] {
                        ncost[ci] = v;
                        nb[ci] = li;
                    }
                }
                ncost[ci] += tilt_weight * tilt(c as usize);
            }
            cost = ncost;
            back.push(nb);
        }
        let mut at = (0..cost.len()).fold(0, |b, x| if cost[x] < cost[b] { x } else { b });
        for s in (i..j).rev() {
            chosen[s] = steps[s].open[at] as usize;
            if s > i {
                at = back[s - i][at];
            }
        }
        prev = chosen[j - 1];
        i = j;
    }
    chosen
}
