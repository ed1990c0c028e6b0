//! Redundant-arc removal (section 4.3): drops every arc of G' whose removal closes no
//! node, in ascending height of the arc's end node. Orders nothing.
//!
//! Whether an arc (v, ·) can go depends only on v's open orientations and on the arcs of
//! v tried before it, so each node's out-arcs are pruned on their own, in parallel, in
//! the global order restricted to them: the result is that of the paper's single pass.

use super::peel::Peeled;
use crate::collide::CollisionGraph;
use rayon::prelude::*;

/// Removes redundant arcs from `p.kept` in place, trying arcs in ascending `key(arc)`
/// (the paper: the height of the arc's end node), ties by arc id. Returns the number of
/// arcs removed.
pub(crate) fn prune(g: &CollisionGraph, p: &mut Peeled, key: impl Fn(usize) -> f64 + Sync) -> usize {
    // Each node's out-arcs are one run of arc ids, so each node writes its own run of
    // `kept` (no list of removed arcs, which on a big graph is most of its arcs).
    let mut runs: Vec<&mut [bool]> = Vec::with_capacity(g.nodes());
    let mut rest = &mut p.kept[..];
    for v in 0..g.nodes() {
        let (run, tail) = rest.split_at_mut(g.out_arc_ids(v).len());
        runs.push(run);
        rest = tail;
    }
    p.open
        .par_nodes()
        .zip(runs.into_par_iter())
        .enumerate()
        .map(|(v, (mut node, kept))| {
            let base = g.out_arc_ids(v).start;
            let mut order: Vec<(f64, usize)> = g.out_arcs(v).filter(|&(a, _)| kept[a - base]).map(|(a, _)| (key(a), a)).collect();
            order.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            let mut gone = 0;
            // In order, with the sets read ahead (they lie sparsely in the arrays).
            g.for_each_arc_set(&order, |&(_, arc)| arc, |&(_, arc), set| {
                if node.remove_arc_if_redundant(set) {
                    kept[arc - base] = false;
                    gone += 1;
                }
            });
            gone
        })
        .sum()
}
