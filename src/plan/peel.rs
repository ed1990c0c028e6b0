//! Peeling (section 4.2, Algorithm 1): finds a feasible acyclic subgraph G' of the
//! collision graph by peeling, level by level, the open nodes of maximum label (the
//! edges to print last), adding back the arcs that point into them. Orders nothing.
//!
//! Bookkeeping is incremental, as the paper suggests: per node and orientation a counter
//! of the *absent* outgoing arcs whose R_c holds that orientation; an orientation is open
//! for a node when its counter is zero and it is outside the node's self and platform
//! sets. Adding an arc back decrements counters; each arc is added at most once.

use crate::collide::CollisionGraph;
use crate::mesh::EdgeId;

/// Per-node open-orientation bookkeeping shared by peeling and pruning.
#[derive(Debug, Clone)]
pub(crate) struct OpenSets {
    pub dirs: usize,
    words: usize,
    /// `counts[v * dirs + k]`: absent out-arcs of v colliding in orientation k.
    counts: Vec<u32>,
    /// `zero[v * words ..]`: orientations whose counter is zero, as a bitset.
    zero: Vec<u64>,
    /// `closed[(2 v + end) * words ..]`: self ∪ platform set of v drawn from `end`.
    closed: Vec<u64>,
    /// Open orientations per node and start end: |zero ∖ closed_end|.
    pub open: Vec<[u32; 2]>,
}

impl OpenSets {
    /// Every arc absent (the empty graph G'_1), arcs to inactive nodes ignored.
    pub fn empty_graph(g: &CollisionGraph, active: &[bool]) -> OpenSets {
        use rayon::prelude::*;
        let n = g.nodes();
        let nd = g.dirs();
        let words = g.words();
        let mut counts = vec![0u32; n * nd];
        counts.par_chunks_mut(nd.max(1)).enumerate().for_each(|(v, row)| {
            if active[v] {
                for (arc, b) in g.out_arcs(v) {
                    if active[b] {
                        for_each_bit(g.arc_set(arc), |k| row[k] += 1);
                    }
                }
            }
        });
        let mut zero = vec![0u64; n * words];
        let mut closed = vec![0u64; 2 * n * words];
        for v in 0..n {
            for k in 0..nd {
                if counts[v * nd + k] == 0 {
                    zero[v * words + k / 64] |= 1 << (k % 64);
                }
            }
            for end in 0..2 {
                let at = (2 * v + end) * words;
                for (i, (s, p)) in g.self_set(v, end).iter().zip(g.platform_set(v)).enumerate() {
                    closed[at + i] = s | p;
                }
            }
        }
        let mut o = OpenSets { dirs: nd, words, counts, zero, closed, open: vec![[0, 0]; n] };
        for v in 0..n {
            o.open[v] = o.lost_if_cleared(v, None);
        }
        o
    }

    /// Per end, |set ∩ zero ∖ closed_end| (`None`: the whole of D).
    fn lost_if_cleared(&self, v: EdgeId, set: Option<&[u64]>) -> [u32; 2] {
        let w = self.words;
        let z = &self.zero[v * w..(v + 1) * w];
        let mut r = [0u32; 2];
        for (end, slot) in r.iter_mut().enumerate() {
            let c = &self.closed[(2 * v + end) * w..(2 * v + end + 1) * w];
            *slot = (0..w).map(|i| (z[i] & !c[i] & set.map_or(u64::MAX, |s| s[i])).count_ones()).sum();
        }
        r
    }

    /// Whether node v has an open orientation from either end.
    pub fn is_open(&self, v: EdgeId) -> bool {
        self.open[v][0] > 0 || self.open[v][1] > 0
    }

    /// Adds arc (v, ·) with orientation set `set` back into G'.
    pub fn add_arc(&mut self, v: EdgeId, set: &[u64]) {
        let (nd, w) = (self.dirs, self.words);
        // D has at most 4096 orientations (the profile's limit): 64 words.
        let mut newly = [0u64; 64];
        for_each_bit(set, |k| {
            let c = &mut self.counts[v * nd + k];
            *c -= 1;
            if *c == 0 {
                newly[k / 64] |= 1 << (k % 64);
            }
        });
        for (i, n) in newly[..w].iter().enumerate() {
            self.zero[v * w + i] |= n;
        }
        let gained = self.lost_if_cleared(v, Some(&newly[..w]));
        self.open[v][0] += gained[0];
        self.open[v][1] += gained[1];
    }

    /// Open orientations of v that removing an arc with `set` would close, per end.
    pub fn would_close(&self, v: EdgeId, set: &[u64]) -> [u32; 2] {
        self.lost_if_cleared(v, Some(set))
    }

    /// Removes arc (v, ·) with orientation set `set` from G'.
    pub fn remove_arc(&mut self, v: EdgeId, set: &[u64]) {
        let lost = self.would_close(v, set);
        let (nd, w) = (self.dirs, self.words);
        for_each_bit(set, |k| self.counts[v * nd + k] += 1);
        for (i, s) in set.iter().enumerate() {
            self.zero[v * w + i] &= !s;
        }
        self.open[v][0] -= lost[0];
        self.open[v][1] -= lost[1];
    }
}

/// The result of peeling.
#[derive(Debug, Clone)]
pub(crate) struct Peeled {
    /// S^0, S^1, ...: S^0 is printed last.
    pub levels: Vec<Vec<EdgeId>>,
    /// Level of each node, `None` for nodes in R or inactive.
    pub level_of: Vec<Option<usize>>,
    /// R: active nodes never opened.
    pub remaining: Vec<EdgeId>,
    /// Per arc: whether it is in G'.
    pub kept: Vec<bool>,
    /// Bookkeeping after peeling, for pruning.
    pub open: OpenSets,
}

/// Algorithm 1. `label[v]`: traversal distance from the platform (peel the largest first);
/// `active[v]`: nodes taking part (others are ignored with their arcs).
///
/// `single`: peel one node per level, the one of maximum (label, `tie`, id), instead of
/// every open node of maximum label (the paper's choice).
pub(crate) fn peel(g: &CollisionGraph, label: &[u64], active: &[bool], single: Option<&[u64]>) -> Peeled {
    let n = g.nodes();
    let mut open = OpenSets::empty_graph(g, active);
    let mut kept = vec![false; g.arcs()];
    let mut level_of: Vec<Option<usize>> = vec![None; n];
    let mut levels: Vec<Vec<EdgeId>> = Vec::new();
    loop {
        // S^i: open, unpeeled nodes of maximum label.
        let mut best: Option<u64> = None;
        for v in 0..n {
            if active[v] && level_of[v].is_none() && open.is_open(v) {
                best = Some(best.map_or(label[v], |b| b.max(label[v])));
            }
        }
        let Some(best) = best else { break };
        let candidates = (0..n).filter(|&v| active[v] && level_of[v].is_none() && open.is_open(v) && label[v] == best);
        let level: Vec<EdgeId> = match single {
            None => candidates.collect(),
            Some(tie) => candidates.max_by_key(|&v| (tie[v], v)).into_iter().collect(),
        };
        let i = levels.len();
        for &u in &level {
            level_of[u] = Some(i);
        }
        // Add back arcs (x, u) into the level from nodes not yet peeled.
        for &u in &level {
            for (arc, x) in g.in_arcs(u) {
                if active[x] && level_of[x].is_none() && !kept[arc] {
                    kept[arc] = true;
                    open.add_arc(x, g.arc_set(arc));
                }
            }
        }
        levels.push(level);
    }
    let remaining = (0..n).filter(|&v| active[v] && level_of[v].is_none()).collect();
    Peeled { levels, level_of, remaining, kept, open }
}

/// Calls `f` for every set bit.
pub(crate) fn for_each_bit(words: &[u64], mut f: impl FnMut(usize)) {
    for (i, &w) in words.iter().enumerate() {
        let mut w = w;
        while w != 0 {
            let b = w.trailing_zeros() as usize;
            f(i * 64 + b);
            w &= w - 1;
        }
    }
}

/// Whether bit `k` is set.
pub(crate) fn bit(words: &[u64], k: usize) -> bool {
    words[k / 64] >> (k % 64) & 1 == 1
}
