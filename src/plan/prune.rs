//! Redundant-arc removal (section 4.3): drops every arc of G' whose removal closes no
//! node, in ascending height of the arc's end node. Orders nothing.
//!
//! Whether an arc (v, ·) can go depends only on v's open orientations and on the arcs of
//! v tried before it, so each node's out-arcs are pruned on their own, in parallel, in
//! the global order restricted to them: the result is that of the paper's single pass.

use super::peel::Peeled;
use crate::collide::CollisionGraph;
use rayon::prelude::*;

/// A node whose kept arcs number at least 1/DENSE_RANKS of the nodes has them ordered by
/// putting each in its end's rank slot and reading the slots (one pass over as many slots
/// as nodes) rather than by a sort.
const DENSE_RANKS: usize = 16;

/// Removes redundant arcs from `p.kept` in place, trying arcs in ascending `key(arc)`,
/// ties by arc id. Returns the number of arcs removed.
pub(crate) fn prune(g: &CollisionGraph, p: &mut Peeled, key: impl Fn(usize) -> f64 + Sync) -> usize {
    prune_in(g, p, |v, kept, order, _| {
        let base = g.out_arc_ids(v).start;
        let mut keyed: Vec<(f64, usize)> = g.out_arcs(v).filter(|&(a, _)| kept[a - base]).map(|(a, _)| (key(a), a)).collect();
        keyed.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        order.extend(keyed.into_iter().map(|(_, a)| a));
    })
}

/// [`prune`] with the key of an arc its end node's, `key[u]` (the paper: the height of
/// the arc's end node). The nodes are ranked once by (key, id); a node's arcs, whose ids
/// ascend with their end nodes, then sort by their end's rank as plain integers, in the
/// same order as by (key, arc id).
pub(crate) fn prune_by_target(g: &CollisionGraph, p: &mut Peeled, key: &[f64]) -> usize {
    prune_by_target_with(g, p, key, DENSE_RANKS)
}

/// [`prune_by_target`] with the choice between rank slots and a sort made by
/// `dense_ranks` (tests force either way).
pub(crate) fn prune_by_target_with(g: &CollisionGraph, p: &mut Peeled, key: &[f64], dense_ranks: usize) -> usize {
    let mut by_key: Vec<u32> = (0..g.nodes() as u32).collect();
    by_key.sort_unstable_by(|&a, &b| key[a as usize].total_cmp(&key[b as usize]).then(a.cmp(&b)));
    let mut rank = vec![0u32; g.nodes()];
    for (r, &u) in by_key.iter().enumerate() {
        rank[u as usize] = r as u32;
    }
    let n = g.nodes();
    prune_in(g, p, |v, kept, order, slots| {
        let ids = g.out_arc_ids(v);
        let targets = g.out_targets(v);
        let count = kept.iter().filter(|k| **k).count();
        if count.saturating_mul(dense_ranks) >= n {
            // Many arcs: each put in its end's rank slot (a node has one arc per end),
            // then the slots read in rank order.
            slots.resize(n, u32::MAX);
            for (k, &u) in targets.iter().enumerate() {
                if kept[k] {
                    slots[rank[u as usize] as usize] = k as u32;
                }
            }
            for slot in slots.iter_mut() {
                if *slot != u32::MAX {
                    order.push(ids.start + *slot as usize);
                    *slot = u32::MAX;
                }
            }
        } else {
            // (rank of the end node, offset of the arc in the node's run): out-degrees fit
            // in 32 bits as arc ids do.
            let mut keyed: Vec<u64> = targets.iter().enumerate().filter(|&(k, _)| kept[k]).map(|(k, &u)| (rank[u as usize] as u64) << 32 | k as u64).collect();
            keyed.sort_unstable();
            order.extend(keyed.into_iter().map(|x| ids.start + (x & u32::MAX as u64) as usize));
        }
    })
}

/// Prunes each node's kept out-arcs in the order `order_of(v, kept, order, scratch)`
/// appends to `order` (arc ids; `kept` is the node's run of `p.kept`; `scratch` is the
/// thread's to reuse), node by node in parallel.
fn prune_in(g: &CollisionGraph, p: &mut Peeled, order_of: impl Fn(usize, &[bool], &mut Vec<usize>, &mut Vec<u32>) + Sync) -> usize {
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
        .map_init(|| (Vec::new(), Vec::new()), |(order, scratch), (v, (mut node, kept))| {
            let base = g.out_arc_ids(v).start;
            order.clear();
            order_of(v, kept, order, scratch);
            let mut gone = 0;
            // In order, with the sets read ahead (they lie sparsely in the arrays).
            g.for_each_arc_set(order, |&arc| arc, |&arc, set| {
                if node.remove_arc_if_redundant(set) {
                    kept[arc - base] = false;
                    gone += 1;
                }
            });
            gone
        })
        .sum()
}
