//! Redundant-arc removal (section 4.3): drops every arc of G' whose removal closes no
//! node, in ascending height of the arc's end node. Orders nothing.

use super::peel::Peeled;
use crate::collide::CollisionGraph;

/// Removes redundant arcs from `p.kept` in place, trying arcs in ascending `key(arc)`
/// (the paper: the height of the arc's end node). Returns the number of arcs removed.
pub(crate) fn prune(g: &CollisionGraph, p: &mut Peeled, key: impl Fn(usize) -> f64) -> usize {
    let mut order: Vec<(f64, usize)> = (0..g.arcs()).filter(|&a| p.kept[a]).map(|a| (key(a), a)).collect();
    order.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    let mut removed = 0;
    for (_, arc) in order {
        let (v, _) = g.arc_ends(arc);
        let set = g.arc_set(arc);
        let lost = p.open.would_close(v, set);
        let [o1, o2] = p.open.open[v];
        if o1 > lost[0] || o2 > lost[1] {
            p.open.remove_arc(v, set);
            p.kept[arc] = false;
            removed += 1;
        }
    }
    removed
}
