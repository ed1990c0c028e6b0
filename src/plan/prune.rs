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
    let kept = &p.kept;
    let removed: Vec<Vec<usize>> = p
        .open
        .par_nodes()
        .enumerate()
        .map(|(v, mut node)| {
            let mut order: Vec<(f64, usize)> = g.out_arcs(v).filter(|&(a, _)| kept[a]).map(|(a, _)| (key(a), a)).collect();
            order.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            let mut gone = Vec::new();
            for (_, arc) in order {
                let set = g.arc_set(arc);
                let lost = node.would_close(set);
                let [o1, o2] = node.open();
                if o1 > lost[0] || o2 > lost[1] {
                    node.remove_arc(set);
                    gone.push(arc);
                }
            }
            gone
        })
        .collect();
    let mut count = 0;
    for arc in removed.into_iter().flatten() {
        p.kept[arc] = false;
        count += 1;
    }
    count
}
