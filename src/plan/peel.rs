//! Peeling (section 4.2, Algorithm 1): finds a feasible acyclic subgraph G' of the
//! collision graph by peeling, level by level, the open nodes of maximum label (the
//! edges to print last), adding back the arcs that point into them. Orders nothing.
//!
//! Bookkeeping is incremental, as the paper suggests: per node and orientation a counter
//! of the *absent* outgoing arcs whose R_c holds that orientation; an orientation is open
//! for a node when its counter is zero and it is outside the node's self and platform
//! sets. Adding an arc back decrements counters; each arc is added at most once. A node
//! gets its counters only when its label's turn may come (`peel_with` says when), so a
//! peeling from the top never counts the arcs between nodes far below it.
//!
//! The counters are bit-sliced: plane p of a node holds bit p of all its counters, one
//! bit per orientation, so adding or removing an arc is a ripple-carry add of its set,
//! a few word operations per 64 orientations instead of one counter per orientation.

use crate::collide::{ArcSet, CollisionGraph};
use crate::mesh::EdgeId;

/// Per-node open-orientation bookkeeping shared by peeling and pruning.
#[derive(Debug, Clone)]
pub(crate) struct OpenSets {
    words: usize,
    /// Bit planes of the counters of absent out-arcs: plane p of node v is
    /// `counts[(v * planes + p) * words ..][.. words]`, bit k of it being bit p of the
    /// number of v's absent out-arcs colliding in orientation k.
    counts: Vec<u64>,
    /// Planes per node: enough for the largest out-degree.
    planes: usize,
    /// `zero[v * words ..]`: orientations whose counter is zero, as a bitset.
    zero: Vec<u64>,
    /// `closed[(2 v + end) * words ..]`: self ∪ platform set of v drawn from `end`.
    closed: Vec<u64>,
    /// Open orientations per node and start end: |zero ∖ closed_end|.
    pub open: Vec<[u32; 2]>,
}

/// One node's share of [`OpenSets`]: everything an arc (v, ·) added or removed touches.
/// Nodes are independent of each other, which lets pruning run node by node in parallel.
pub(crate) struct NodeSets<'a> {
    /// The node's counter planes, `planes × words`.
    counts: &'a mut [u64],
    zero: &'a mut [u64],
    /// Both ends' closed sets, `words` each.
    closed: &'a [u64],
    open: &'a mut [u32; 2],
}

impl OpenSets {
    /// Every counter zero, for nodes whose out-arcs number at most `degree` (so many
    /// arcs absent at once never overflow the planes): each node's zero set the whole of
    /// D and its open orientations those outside its closed sets, until
    /// [`NodeSets::count_absent`] counts its arcs.
    pub fn zeroed(g: &CollisionGraph, degree: usize) -> OpenSets {
        let n = g.nodes();
        let nd = g.dirs();
        let words = g.words();
        let planes = (usize::BITS - degree.leading_zeros()).max(1) as usize;
        let last = if nd % 64 == 0 { u64::MAX } else { (1u64 << (nd % 64)) - 1 };
        let mut zero = vec![u64::MAX; n * words];
        for node in zero.chunks_exact_mut(words) {
            node[words - 1] = last;
        }
        let mut closed = vec![0u64; 2 * n * words];
        for v in 0..n {
            for end in 0..2 {
                let at = (2 * v + end) * words;
                for (i, (s, p)) in g.self_set(v, end).iter().zip(g.platform_set(v)).enumerate() {
                    closed[at + i] = s | p;
                }
            }
        }
        let mut o = OpenSets { words, counts: vec![0u64; n * planes * words], planes, zero, closed, open: vec![[0, 0]; n] };
        for v in 0..n {
            let node = o.node(v);
            let open = node.lost_if_cleared(None);
            *node.open = open;
        }
        o
    }

    /// Node v's share.
    pub fn node(&mut self, v: EdgeId) -> NodeSets<'_> {
        let (c, w) = (self.planes * self.words, self.words);
        NodeSets {
            counts: &mut self.counts[v * c..(v + 1) * c],
            zero: &mut self.zero[v * w..(v + 1) * w],
            closed: &self.closed[2 * v * w..2 * (v + 1) * w],
            open: &mut self.open[v],
        }
    }

    /// Every node's share, in node order, for parallel work.
    pub fn par_nodes(&mut self) -> impl rayon::iter::IndexedParallelIterator<Item = NodeSets<'_>> {
        use rayon::prelude::*;
        let w = self.words.max(1);
        self.counts
            .par_chunks_mut(self.planes * w)
            .zip(self.zero.par_chunks_mut(w))
            .zip(self.closed.par_chunks(2 * w))
            .zip(self.open.par_iter_mut())
            .map(|(((counts, zero), closed), open)| NodeSets { counts, zero, closed, open })
    }

    /// Whether node v has an open orientation from either end.
    pub fn is_open(&self, v: EdgeId) -> bool {
        self.open[v][0] > 0 || self.open[v][1] > 0
    }
}

impl NodeSets<'_> {
    /// Per end, |set ∩ zero ∖ closed_end| (`None`: the whole of D).
    fn lost_if_cleared(&self, set: Option<ArcSet<'_>>) -> [u32; 2] {
        let w = self.zero.len();
        let mut r = [0u32; 2];
        for (end, slot) in r.iter_mut().enumerate() {
            let c = &self.closed[end * w..(end + 1) * w];
            *slot = match set {
                None => (0..w).map(|i| (self.zero[i] & !c[i]).count_ones()).sum(),
                Some(s) => s.iter().map(|(i, x)| (self.zero[i] & !c[i] & x).count_ones()).sum(),
            };
        }
        r
    }

    /// Open orientations per start end.
    #[cfg(test)]
    pub fn open(&self) -> [u32; 2] {
        *self.open
    }

    /// Counts the sets of `absent`, arcs (v, ·) not in G', into counters that are all
    /// zero (as [`OpenSets::zeroed`] left them), and sets the zero set and the open counts
    /// to match.
    pub fn count_absent<'s>(&mut self, absent: impl Iterator<Item = ArcSet<'s>>) {
        let w = self.zero.len();
        for set in absent {
            increment(self.counts, w, set);
        }
        // The zero set was the whole of D: what stays of it is where no plane holds a bit.
        for i in 0..w {
            self.zero[i] &= !self.counts.chunks_exact(w).fold(0, |acc, plane| acc | plane[i]);
        }
        *self.open = self.lost_if_cleared(None);
    }

    /// Adds an arc (v, ·) with orientation set `set` back into G'.
    pub fn add_arc(&mut self, set: ArcSet<'_>) {
        let w = self.zero.len();
        let mut gained = [0u32; 2];
        for_chunks(set, |at, chunk| {
            let newly = decrement_chunk(self.counts, w, at, chunk);
            for (i, newly) in (at..).zip(newly) {
                // Mostly no counter reaches zero: nothing opens.
                if newly != 0 {
                    self.zero[i] |= newly;
                    gained[0] += (newly & !self.closed[i]).count_ones();
                    gained[1] += (newly & !self.closed[w + i]).count_ones();
                }
            }
        });
        self.open[0] += gained[0];
        self.open[1] += gained[1];
    }

    /// Open orientations that removing an arc with `set` would close, per end.
    pub fn would_close(&self, set: ArcSet<'_>) -> [u32; 2] {
        self.lost_if_cleared(Some(set))
    }

    /// Removes an arc (v, ·) with orientation set `set` from G' when the node keeps an
    /// open orientation from some end (the redundancy test of section 4.3); says whether
    /// it did.
    ///
    /// Pruning only ever removes arcs, and an orientation a removed arc closes stays
    /// closed, so this keeps the zero set and the open counts and leaves the counters
    /// as they were: after it, [`NodeSets::add_arc`] must not be called on the node.
    pub fn remove_arc_if_redundant(&mut self, set: ArcSet<'_>) -> bool {
        let lost = self.would_close(set);
        let [o1, o2] = *self.open;
        let redundant = o1 > lost[0] || o2 > lost[1];
        if redundant {
            self.close(set, lost);
        }
        redundant
    }

    /// Removes an arc (v, ·) with orientation set `set` from G', counters too.
    #[cfg(test)]
    pub fn remove_arc(&mut self, set: ArcSet<'_>) {
        let lost = self.would_close(set);
        increment(self.counts, self.zero.len(), set);
        self.close(set, lost);
    }

    /// Closes the orientations of `set`, which closes `lost` open ones per end.
    fn close(&mut self, set: ArcSet<'_>, lost: [u32; 2]) {
        for (z, s) in self.zero[set.first..].iter_mut().zip(set.words) {
            *z &= !s;
        }
        self.open[0] -= lost[0];
        self.open[1] -= lost[1];
    }
}

/// `at[v]` of a node not peeled yet.
const UNPEELED: u32 = u32::MAX;

/// A level's arcs are found by scanning every unpeeled node's out-arcs when the level has
/// at least 1/SCAN_RATIO as many in-arcs as those scans would read: following an in-arc
/// costs a few cache misses, scanning an out-arc a few nanoseconds of streaming.
const SCAN_RATIO: usize = 64;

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
    /// Bookkeeping after peeling, for pruning (which keeps its zero sets and open counts
    /// up to date, not its counters).
    pub open: OpenSets,
}

/// Algorithm 1. `label[v]`: traversal distance from the platform (peel the largest first);
/// `active[v]`: nodes taking part (others are ignored with their arcs).
///
/// `single`: peel one node per level, the one of maximum (label, `tie`, id), instead of
/// every open node of maximum label (the paper's choice).
pub(crate) fn peel(g: &CollisionGraph, label: &[u64], active: &[bool], single: Option<&[u64]>) -> Peeled {
    peel_with(g, label, active, single, SCAN_RATIO)
}

/// [`peel`] with the choice between scanning and following in-arcs made by `scan_ratio`
/// (tests force either way).
fn peel_with(g: &CollisionGraph, label: &[u64], active: &[bool], single: Option<&[u64]>, scan_ratio: usize) -> Peeled {
    use rayon::prelude::*;
    let n = g.nodes();
    // Planes enough for the largest count: a node's number of active out-arcs.
    let degree = (0..n).into_par_iter().filter(|&v| active[v]).map(|v| g.out_targets(v).iter().filter(|&&b| active[b as usize]).count()).max().unwrap_or(0);
    let mut open = OpenSets::zeroed(g, degree);
    let mut level_of: Vec<Option<usize>> = vec![None; n];
    // The same as `level_of`, compact for the scans below.
    let mut at: Vec<u32> = vec![UNPEELED; n];
    let mut levels: Vec<Vec<EdgeId>> = Vec::new();
    // Only nodes that could be peeled next need their counters: the active nodes join, a
    // label at a time from the highest, when no node that has joined is open (a node that
    // has not joined has a lower label than every one that has, so it cannot be in the
    // level then). A node joins with the arcs to nodes not peeled yet counted, which is
    // what adding back those to the peeled ones would have left; from then on the levels
    // add its arcs back as they are peeled. By the end every active node has joined.
    let mut by_label: Vec<EdgeId> = (0..n).filter(|&v| active[v]).collect();
    by_label.sort_by_key(|&v| std::cmp::Reverse(label[v]));
    let mut joined_upto = 0;
    let mut joined = vec![false; n];
    // Out-arcs of the joined nodes not yet peeled: what a scan reads.
    let mut unpeeled_out: usize = 0;
    loop {
        // S^i: open, unpeeled nodes of maximum label, among those that have joined.
        let best = loop {
            let best = by_label[..joined_upto].iter().filter(|&&v| level_of[v].is_none() && open.is_open(v)).map(|&v| label[v]).max();
            if best.is_some() || joined_upto == by_label.len() {
                break best;
            }
            // The next label's nodes: every active node with it, none joined yet.
            let l = label[by_label[joined_upto]];
            let end = joined_upto + by_label[joined_upto..].partition_point(|&v| label[v] == l);
            let (joined_now, at) = (&joined, &at);
            open.par_nodes().enumerate().filter(|&(x, _)| active[x] && !joined_now[x] && label[x] == l).for_each(|(x, mut node)| {
                let absent = g.out_arcs(x).filter(|&(_, b)| active[b] && at[b] == UNPEELED).map(|(arc, _)| g.arc_set(arc));
                node.count_absent(absent);
            });
            for &v in &by_label[joined_upto..end] {
                joined[v] = true;
                unpeeled_out += g.out_arc_ids(v).len();
            }
            joined_upto = end;
        };
        let Some(best) = best else { break };
        let candidates = (0..n).filter(|&v| joined[v] && level_of[v].is_none() && open.is_open(v) && label[v] == best);
        let level: Vec<EdgeId> = match single {
            None => candidates.collect(),
            Some(tie) => candidates.max_by_key(|&v| (tie[v], v)).into_iter().collect(),
        };
        let i = levels.len();
        for &u in &level {
            level_of[u] = Some(i);
            at[u] = i as u32;
            unpeeled_out -= g.out_arc_ids(u).len();
        }
        // Add back arcs (x, u) into the level from joined nodes not yet peeled. Each arc is
        // met here once, when its end node is peeled, so none is added twice, and the
        // order of additions does not matter (counters are sums). Two ways to find them,
        // with the same result: a big level's in-arcs lie all over the arc arrays, so every
        // such node scans its own out-arcs instead (contiguous, in parallel); a small
        // level's in-arcs are followed one by one.
        let incoming: usize = level.iter().map(|&u| g.in_degree(u)).sum();
        if incoming.saturating_mul(scan_ratio) >= unpeeled_out {
            let (level_id, at, joined) = (i as u32, &at, &joined);
            // Targets ascend in each node's out-arcs, so only those between the level's
            // least and greatest ids are read (a level is often a band of nearby ids).
            let lo = level.iter().min().map_or(0, |&u| u as u32);
            let hi = level.iter().max().map_or(0, |&u| u as u32);
            open.par_nodes().enumerate().for_each_init(Vec::new, |matched, (x, mut node)| {
                if joined[x] && at[x] == UNPEELED {
                    // The arcs into the level first, then their sets, read ahead.
                    matched.clear();
                    let targets = g.out_targets(x);
                    let from = targets.partition_point(|&b| b < lo);
                    let first = g.out_arc_ids(x).start + from;
                    for (k, &b) in targets[from..].iter().take_while(|&&b| b <= hi).enumerate() {
                        if at[b as usize] == level_id {
                            matched.push(first + k);
                        }
                    }
                    g.for_each_arc_set(matched, |&arc| arc, |_, set| node.add_arc(set));
                }
            });
        } else {
            // By source, so that one node's arcs are added together, and their sets read
            // ahead.
            let mut incoming: Vec<(EdgeId, usize)> = level.iter().flat_map(|&u| g.in_arcs(u)).filter(|&(_, x)| joined[x] && level_of[x].is_none()).map(|(arc, x)| (x, arc)).collect();
            incoming.sort_unstable();
            g.for_each_arc_set(&incoming, |&(_, arc)| arc, |&(x, _), set| open.node(x).add_arc(set));
        }
        levels.push(level);
    }
    // G' holds the arcs added back above: (x, u) with u peeled while x was not.
    // Node by node: arc ids run through the nodes' out-arcs in order.
    let kept: Vec<bool> = (0..n)
        .into_par_iter()
        .flat_map_iter(|x| {
            let level_of = &level_of;
            g.out_arcs(x).map(move |(_, u)| match (level_of[u], level_of[x]) {
                (Some(lu), Some(lx)) => active[x] && lx > lu,
                (Some(_), None) => active[x],
                (None, _) => false,
            })
        })
        .collect();
    let remaining = (0..n).filter(|&v| active[v] && level_of[v].is_none()).collect();
    Peeled { levels, level_of, remaining, kept, open }
}

/// Words of a set the counter kernels take at once: a set's span is cut into chunks of
/// at most this many, each handled by a kernel of its exact length, which the compiler
/// unrolls and vectorises with no branch inside. (Stopping at the last plane a carry
/// reaches saves little and costs a mispredicted branch per word.)
const CHUNK: usize = 4;

/// Calls `f(first word, chunk)` for the chunks of `set`'s span, in order.
#[inline]
fn for_chunks(set: ArcSet<'_>, mut f: impl FnMut(usize, &[u64])) {
    for (c, chunk) in set.words.chunks(CHUNK).enumerate() {
        f(set.first + c * CHUNK, chunk);
    }
}

/// Adds one to the bit-sliced counters (`planes × words`) of the orientations in `set`.
/// The planes are enough for every count, so no carry leaves the last one.
fn increment(planes: &mut [u64], words: usize, set: ArcSet<'_>) {
    for_chunks(set, |at, chunk| match *chunk {
        [a] => increment_n(planes, words, at, [a]),
        [a, b] => increment_n(planes, words, at, [a, b]),
        [a, b, c] => increment_n(planes, words, at, [a, b, c]),
        [a, b, c, d] => increment_n(planes, words, at, [a, b, c, d]),
        _ => unreachable!("chunks of 1 to {CHUNK} words"),
    });
}

/// [`increment`] of the `L` words from word `at`: a ripple carry through every plane.
#[inline(always)]
fn increment_n<const L: usize>(planes: &mut [u64], words: usize, at: usize, set: [u64; L]) {
    let mut carry = set;
    for plane in planes.chunks_exact_mut(words) {
        let word: &mut [u64; L] = (&mut plane[at..at + L]).try_into().expect("a chunk of L words");
        for j in 0..L {
            let next = word[j] & carry[j];
            word[j] ^= carry[j];
            carry[j] = next;
        }
    }
    debug_assert!(carry.iter().all(|c| *c == 0), "counter overflow");
}

/// Subtracts one from the bit-sliced counters of the orientations in `set` (each at least
/// one) and marks in `newly` (one word per word of the set's span) those that reached zero.
#[cfg(test)]
fn decrement(planes: &mut [u64], words: usize, set: ArcSet<'_>, newly: &mut [u64]) {
    for_chunks(set, |at, chunk| {
        for (slot, z) in newly[at - set.first..].iter_mut().zip(decrement_chunk(planes, words, at, chunk)) {
            *slot = z;
        }
    });
}

/// Subtracts one from the counters of the orientations in `chunk` (words `at..`, each
/// counter at least one); returns, per word of the chunk, those that reached zero.
#[inline]
fn decrement_chunk(planes: &mut [u64], words: usize, at: usize, chunk: &[u64]) -> impl Iterator<Item = u64> {
    let mut out = [0u64; CHUNK];
    let len = chunk.len();
    match *chunk {
        [a] => out[..1].copy_from_slice(&decrement_n(planes, words, at, [a])),
        [a, b] => out[..2].copy_from_slice(&decrement_n(planes, words, at, [a, b])),
        [a, b, c] => out[..3].copy_from_slice(&decrement_n(planes, words, at, [a, b, c])),
        [a, b, c, d] => out = decrement_n(planes, words, at, [a, b, c, d]),
        _ => unreachable!("chunks of 1 to {CHUNK} words"),
    }
    out.into_iter().take(len)
}

/// The `L` words' part of [`decrement_chunk`]: a ripple borrow through every plane, and
/// the union of the planes after it (a counter is zero where no plane holds its bit).
#[inline(always)]
fn decrement_n<const L: usize>(planes: &mut [u64], words: usize, at: usize, set: [u64; L]) -> [u64; L] {
    let mut borrow = set;
    let mut any = [0u64; L];
    for plane in planes.chunks_exact_mut(words) {
        let word: &mut [u64; L] = (&mut plane[at..at + L]).try_into().expect("a chunk of L words");
        for j in 0..L {
            let next = !word[j] & borrow[j];
            word[j] ^= borrow[j];
            borrow[j] = next;
            any[j] |= word[j];
        }
    }
    debug_assert!(borrow.iter().all(|b| *b == 0), "counter underflow");
    let mut zero = set;
    for j in 0..L {
        zero[j] &= !any[j];
    }
    zero
}

/// Whether bit `k` is set.
pub(crate) fn bit(words: &[u64], k: usize) -> bool {
    words[k / 64] >> (k % 64) & 1 == 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collide::{collide, CollideOptions};
    use crate::printer::Printer;
    use crate::testutil::Lcg;

    #[test]
    fn bit_sliced_counters_count() {
        // Random sets added and removed against plain counters, 130 orientations (three
        // words, the last partial) and five planes (counts up to 31).
        let (words, planes) = (3, 5);
        let mut sliced = vec![0u64; planes * words];
        let mut plain = [0u32; 130];
        let mut rng = Lcg::new(7);
        let mut added: Vec<Vec<u64>> = Vec::new();
        for round in 0..400 {
            let remove = !added.is_empty() && (added.len() >= 31 || rng.next_u64() % 3 == 0);
            if remove {
                let set = added.swap_remove((rng.next_u64() % added.len() as u64) as usize);
                let mut newly = vec![0u64; words];
                let span = ArcSet::spanning(&set);
                decrement(&mut sliced, words, span, &mut newly[span.first..span.first + span.words.len()]);
                for (k, count) in plain.iter_mut().enumerate().take(130) {
                    if bit(&set, k) {
                        *count -= 1;
                        assert_eq!(bit(&newly, k), *count == 0, "round {round}, orientation {k}");
                    } else {
                        assert!(!bit(&newly, k));
                    }
                }
            } else {
                let mut set = vec![rng.next_u64() & rng.next_u64(), rng.next_u64(), rng.next_u64() & 3];
                set[1] &= rng.next_u64();
                // Spans of one, two and three words, as the graph stores them.
                match rng.next_u64() % 4 {
                    0 => set[0] = 0,
                    1 => set[2] = 0,
                    2 => (set[0], set[2]) = (0, 0),
                    _ => {}
                }
                increment(&mut sliced, words, ArcSet::spanning(&set));
                for (k, c) in plain.iter_mut().enumerate() {
                    *c += bit(&set, k) as u32;
                }
                added.push(set);
            }
            for (k, &c) in plain.iter().enumerate() {
                let v: u32 = (0..planes).map(|p| (bit(&sliced[p * words..(p + 1) * words], k) as u32) << p).sum();
                assert_eq!(v, c, "round {round}, orientation {k}");
            }
        }
    }

    /// A graph with many near and far pairs and several levels.
    fn graph() -> (CollisionGraph, Vec<u64>) {
        let mesh = crate::collide::tests::grid_mesh(7, 5, 6.0, 1.5);
        let p = Printer { orientation_count: 150, ..Printer::default() };
        let g = collide(&mesh, &p, &p.orientations(), &CollideOptions::default()).unwrap();
        // Labels that peel in several levels of several nodes each.
        let label = (0..g.nodes() as u64).map(|v| v % 7).collect();
        (g, label)
    }

    #[test]
    fn scanning_and_following_in_arcs_peel_alike() {
        let (g, label) = graph();
        let mut active = vec![true; g.nodes()];
        active[3] = false;
        let tie: Vec<u64> = (0..g.nodes() as u64).map(|v| v * 37 % 11).collect();
        for single in [None, Some(&tie[..])] {
            let follow = peel_with(&g, &label, &active, single, 0);
            let scan = peel_with(&g, &label, &active, single, usize::MAX);
            assert!(follow.levels.len() > 3, "too few levels to test: {}", follow.levels.len());
            assert_eq!(follow.levels, scan.levels);
            assert_eq!(follow.kept, scan.kept);
            assert_eq!(follow.open.open, scan.open.open);
            assert_eq!(follow.open.counts, scan.open.counts);
            assert!(follow.kept.iter().any(|k| *k));
        }
    }

    /// Algorithm 1 as written: every node's plain counters set up front from all its
    /// arcs, every open node looked at each level, the arcs into a level added back from
    /// every unpeeled node.
    fn peel_plainly(g: &CollisionGraph, label: &[u64], active: &[bool], single: Option<&[u64]>) -> (Vec<Vec<EdgeId>>, Vec<Vec<u32>>) {
        let (n, nd) = (g.nodes(), g.dirs());
        let mut count = vec![vec![0u32; nd]; n];
        for v in (0..n).filter(|&v| active[v]) {
            for (arc, b) in g.out_arcs(v) {
                if active[b] {
                    (0..nd).filter(|&k| g.arc_set(arc).contains(k)).for_each(|k| count[v][k] += 1);
                }
            }
        }
        let open = |count: &[u32], v: EdgeId| (0..2).any(|end| (0..nd).any(|k| count[k] == 0 && !bit(g.self_set(v, end), k) && !bit(g.platform_set(v), k)));
        let mut peeled = vec![false; n];
        let mut levels = Vec::new();
        loop {
            let ready: Vec<EdgeId> = (0..n).filter(|&v| active[v] && !peeled[v] && open(&count[v], v)).collect();
            let Some(best) = ready.iter().map(|&v| label[v]).max() else { break };
            let candidates = ready.into_iter().filter(|&v| label[v] == best);
            let level: Vec<EdgeId> = match single {
                None => candidates.collect(),
                Some(tie) => candidates.max_by_key(|&v| (tie[v], v)).into_iter().collect(),
            };
            for &u in &level {
                peeled[u] = true;
            }
            for x in (0..n).filter(|&x| active[x] && !peeled[x]) {
                for (arc, b) in g.out_arcs(x) {
                    if level.contains(&b) {
                        (0..nd).filter(|&k| g.arc_set(arc).contains(k)).for_each(|k| count[x][k] -= 1);
                    }
                }
            }
            levels.push(level);
        }
        (levels, count)
    }

    /// Nodes joining a label at a time peel as Algorithm 1 does, and leave every active
    /// node's counters, zero set and open counts as it does (pruning reads them): on the
    /// grid with labels in many classes, with and without single levels and inactive
    /// nodes, and on a sphere peeled by height (the plan's labels).
    #[test]
    fn joining_by_label_peels_as_algorithm_1() {
        let (g, label) = graph();
        let sphere = crate::testutil::placed(crate::generate::quad_sphere(5, 20.0));
        let p = Printer::default();
        let gs = collide(&sphere, &p, &p.orientations(), &CollideOptions::default()).unwrap();
        let height: Vec<u64> = (0..gs.nodes()).map(|e| (sphere.segment(e).0.z + sphere.segment(e).1.z) as u64).collect();
        let mut partly = vec![true; g.nodes()];
        partly[3] = false;
        partly[17] = false;
        let tie: Vec<u64> = (0..g.nodes() as u64).map(|v| v * 37 % 11).collect();
        let cases = [(&g, &label, vec![true; g.nodes()], None), (&g, &label, partly.clone(), None), (&g, &label, partly, Some(&tie[..])), (&gs, &height, vec![true; gs.nodes()], None)];
        for (case, (g, label, active, single)) in cases.into_iter().enumerate() {
            let (levels, count) = peel_plainly(g, label, &active, single);
            let mut peeled = peel(g, label, &active, single);
            assert!(levels.len() > 3, "case {case}: too few levels to test: {}", levels.len());
            assert_eq!(peeled.levels, levels, "case {case}");
            for v in (0..g.nodes()).filter(|&v| active[v]) {
                let node = peeled.open.node(v);
                let w = g.words();
                let planes = node.counts.len() / w;
                for (k, &plain) in count[v].iter().enumerate() {
                    let sliced: u32 = (0..planes).map(|p| (bit(&node.counts[p * w..(p + 1) * w], k) as u32) << p).sum();
                    assert_eq!(sliced, plain, "case {case}: node {v}, orientation {k}");
                    assert_eq!(bit(node.zero, k), plain == 0, "case {case}: node {v}, orientation {k}");
                }
                let open: Vec<u32> = (0..2).map(|end| (0..g.dirs()).filter(|&k| count[v][k] == 0 && !bit(g.self_set(v, end), k) && !bit(g.platform_set(v), k)).count() as u32).collect();
                assert_eq!(node.open[..], open[..], "case {case}: node {v}");
            }
        }
    }

    #[test]
    fn pruning_by_end_node_rank_equals_pruning_by_arc_key() {
        // A sphere on the platform, peeled by height: pruning keeps some arcs there.
        let mesh = crate::testutil::placed(crate::generate::quad_sphere(6, 20.0));
        let p = Printer::default();
        let g = collide(&mesh, &p, &p.orientations(), &CollideOptions::default()).unwrap();
        let label: Vec<u64> = (0..g.nodes()).map(|e| (mesh.segment(e).0.z + mesh.segment(e).1.z) as u64).collect();
        let active = vec![true; g.nodes()];
        // Many ties, broken by arc id either way.
        let key: Vec<f64> = (0..g.nodes()).map(|u| ((u * 13) % 17) as f64).collect();
        let mut by_arc = peel(&g, &label, &active, None);
        let (mut by_slots, mut by_sort) = (by_arc.clone(), by_arc.clone());
        let removed = super::super::prune::prune(&g, &mut by_arc, |a| key[g.arc_target(a)]);
        // Every node's arcs put in rank slots, and every node's sorted.
        assert_eq!(super::super::prune::prune_by_target_with(&g, &mut by_slots, &key, usize::MAX), removed);
        assert_eq!(super::super::prune::prune_by_target_with(&g, &mut by_sort, &key, 0), removed);
        assert!(removed > 0 && by_arc.kept.iter().any(|k| *k), "pruned {removed}");
        for by_end in [by_slots, by_sort] {
            assert_eq!(by_arc.kept, by_end.kept);
            assert_eq!(by_arc.open.open, by_end.open.open);
        }
    }

    #[test]
    fn pruning_node_by_node_equals_the_single_pass() {
        let (g, label) = graph();
        let active = vec![true; g.nodes()];
        let key = |a: usize| ((g.arc_ends(a).1 * 13) % 17) as f64;
        let mut p = peel(&g, &label, &active, None);
        let mut reference = p.clone();
        let removed = super::super::prune::prune(&g, &mut p, key);
        // The paper's single pass over all arcs in ascending key.
        let mut order: Vec<(f64, usize)> = (0..g.arcs()).filter(|&a| reference.kept[a]).map(|a| (key(a), a)).collect();
        order.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let mut count = 0;
        for (_, arc) in order {
            let (v, _) = g.arc_ends(arc);
            let mut node = reference.open.node(v);
            let lost = node.would_close(g.arc_set(arc));
            let [o1, o2] = node.open();
            if o1 > lost[0] || o2 > lost[1] {
                node.remove_arc(g.arc_set(arc));
                reference.kept[arc] = false;
                count += 1;
            }
        }
        assert!(removed > 0);
        assert_eq!(removed, count);
        assert_eq!(p.kept, reference.kept);
        assert_eq!(p.open.open, reference.open.open);
    }
}
