//! Builds the collision graph of section 4.1: a node per mesh edge, an arc (a, b) with
//! R_c(a, b) = the orientations in which printing a after b collides, and per node the
//! self sets S_c^1, S_c^2 and the platform set. Knows no mesh formats, orders nothing;
//! [`GraphCache`] (`cache`) keeps built graphs on disk for later runs.
//!
//! Orientation sets are bitsets over D stored in flat `u64` words (one allocation for
//! all arcs: a graph can hold millions of arcs, and a `FixedBitSet` per arc would double
//! the memory). An arc keeps only the span of words from its first non-zero word to its
//! last ([`ArcSet`]): an arc's orientations lie in a cap, and D is ordered by tilt, so a
//! span is about half of D's words (2.5 of 5 on a 6,348-edge sphere); its source is not
//! stored but found in the nodes' runs of out-arcs. The broad phase is a BVH (`obvhs`)
//! over edge bounding boxes grown by the nozzle's reach (skipped when the grown box holds
//! the whole model), and drops edges lying wholly deeper below the printed one than the
//! nozzle reaches below its tip; orientation culling keeps, per
//! pair, only the orientations within the nozzle's angular reach of the pair's cone of
//! directions ([`crate::geom::DirIndex`]).
//! Pairs run in parallel over nodes with `rayon`; results are collected in node order, so
//! the graph is the same on any number of threads.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use glam::{DVec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::ploc::{PlocBuilder, PlocSearchDistance, SortPrecision};
use rayon::prelude::*;
use serde::Serialize;

use crate::geom::{self, DirFrame, DirIndex, DirectionCone, NozzleShape};
use crate::mesh::{EdgeId, WireMesh};
use crate::printer::{Orientations, Printer};

mod cache;
pub use cache::GraphCache;

/// How collisions are detected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Exact in the tip position and the point on the other edge (the default).
    Exact,
    /// The paper's method: the tip sampled at `samples` points along each edge.
    Sampled {
        /// Tip positions per edge (at least 2: the endpoints).
        samples: usize,
    },
}

/// Reads `exact` or `sampled` (the `--method` values; `sampled` with the paper's 3 tip
/// samples per edge, which [`Method::with_samples`] changes).
impl std::str::FromStr for Method {
    type Err = String;

    fn from_str(s: &str) -> Result<Method, String> {
        match s {
            "exact" => Ok(Method::Exact),
            "sampled" => Ok(Method::Sampled { samples: 3 }),
            _ => Err(format!("`{s}` is not a collision method (exact, sampled)")),
        }
    }
}

impl Method {
    /// `Sampled` with `samples` tip positions per edge (at least 2); `Exact` unchanged.
    pub fn with_samples(self, samples: usize) -> Method {
        match self {
            Method::Sampled { .. } => Method::Sampled { samples: samples.max(2) },
            Method::Exact => Method::Exact,
        }
    }
}

/// Options for [`collide`].
#[derive(Clone, Copy, Default)]
pub struct CollideOptions<'a> {
    /// `None` means [`Method::Exact`].
    pub method: Option<Method>,
    /// Called now and then with (nodes done, nodes in all), from any thread.
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
    /// Set to stop early with [`CollideError::Interrupted`].
    pub cancel: Option<&'a AtomicBool>,
    /// Where graphs built before are read from, and this one is kept for later runs.
    pub cache: Option<&'a GraphCache>,
}

/// Why the graph was not built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CollideError {
    /// The cancel flag was raised.
    #[error("interrupted while building the collision graph")]
    Interrupted,
}

/// Figures about a build, as `wireplan collide --json` prints them.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct CollideStats {
    /// `exact` or `sampled-N`.
    pub method: String,
    /// Nodes (mesh edges).
    pub nodes: usize,
    /// Orientations in D.
    pub orientations: usize,
    /// Ordered pairs (a, b) that survived the broad phase: b within the nozzle's reach of
    /// a, and not wholly deeper below a than the nozzle reaches below its tip.
    pub pairs_considered: u64,
    /// Pair-orientation kernel evaluations after culling.
    pub orientation_tests: u64,
    /// Of those, evaluations the culling's inner and outer tests could not decide, which
    /// ran the full exact kernel.
    pub kernel_calls: u64,
    /// Arcs (pairs with a non-empty R_c).
    pub arcs: usize,
    /// Mean |R_c| over arcs.
    pub mean_orientations_per_arc: f64,
    /// Nodes with no open orientation even in the empty graph (self and platform sets
    /// cover D from both ends): they can never be printed.
    pub closed_in_empty_graph: usize,
    /// Wall time, milliseconds (not written into schedules unless asked).
    pub millis: f64,
    /// Bytes held by the graph's arrays.
    pub graph_bytes: usize,
    /// Read from a [`GraphCache`] rather than built (the other figures are the build's;
    /// `millis` is the read). Written only when true.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub from_cache: bool,
}

/// The collision graph. Node ids are [`EdgeId`]s; arc ids index the arc arrays.
#[derive(Debug, Clone)]
pub struct CollisionGraph {
    dirs: usize,
    words: usize,
    out_start: Vec<u32>,
    arc_target: Vec<u32>,
    /// `arc_words[arc_span[k] .. arc_span[k + 1]]`: arc k's words from its first non-zero
    /// one, which is word `arc_first[k]` of the set.
    arc_span: Vec<u32>,
    arc_first: Vec<u8>,
    arc_words: Vec<u64>,
    in_start: Vec<u32>,
    in_arcs: Vec<u32>,
    self_bits: Vec<u64>,
    platform_bits: Vec<u64>,
    stats: CollideStats,
}

/// An arc id.
pub type ArcId = usize;

/// R_c of one arc: the words of its bitset over D from `first` on (the words before and
/// after `words` are zero). Bit k of word i is orientation 64 i + k.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArcSet<'a> {
    /// Index of the first stored word.
    pub first: usize,
    /// The stored words.
    pub words: &'a [u64],
}

impl<'a> ArcSet<'a> {
    /// The span of the bitset `set`: its words from the first non-zero one to the last
    /// (none when `set` is empty), as the graph stores an arc.
    pub fn spanning(set: &'a [u64]) -> ArcSet<'a> {
        let first = set.iter().position(|w| *w != 0).unwrap_or(0);
        let end = set.iter().rposition(|w| *w != 0).map_or(first, |l| l + 1);
        ArcSet { first, words: &set[first..end] }
    }
    /// (word index, word) of the stored words, ascending.
    #[inline]
    pub fn iter(&self) -> impl Iterator<Item = (usize, u64)> + '_ {
        self.words.iter().enumerate().map(move |(i, &w)| (self.first + i, w))
    }
    /// Whether orientation `k` is in the set.
    #[inline]
    pub fn contains(&self, k: usize) -> bool {
        (k / 64).checked_sub(self.first).and_then(|i| self.words.get(i)).is_some_and(|w| w >> (k % 64) & 1 == 1)
    }
    /// ORs the set into the `words`-long bitset `into`.
    #[inline]
    pub fn or_into(&self, into: &mut [u64]) {
        for (d, s) in into[self.first..self.first + self.words.len()].iter_mut().zip(self.words) {
            *d |= s;
        }
    }
    /// The whole bitset, `words` long.
    pub fn to_words(&self, words: usize) -> Vec<u64> {
        let mut v = vec![0; words];
        self.or_into(&mut v);
        v
    }
}

impl CollisionGraph {
    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.out_start.len() - 1
    }
    /// Number of orientations in D.
    pub fn dirs(&self) -> usize {
        self.dirs
    }
    /// `u64` words per orientation set.
    pub fn words(&self) -> usize {
        self.words
    }
    /// Number of arcs.
    pub fn arcs(&self) -> usize {
        self.arc_target.len()
    }
    /// Outgoing arcs of `a` as (arc, b): printing a after b collides in R_c(arc). Sorted by b.
    pub fn out_arcs(&self, a: EdgeId) -> impl Iterator<Item = (ArcId, EdgeId)> + '_ {
        self.out_arc_ids(a).map(move |k| (k, self.arc_target[k] as usize))
    }
    /// The ids of `a`'s outgoing arcs: consecutive, and the nodes' runs follow each other
    /// in node order from arc 0.
    pub fn out_arc_ids(&self, a: EdgeId) -> std::ops::Range<ArcId> {
        self.out_start[a] as usize..self.out_start[a + 1] as usize
    }
    /// Incoming arcs of `b` as (arc, a). Sorted by a.
    pub fn in_arcs(&self, b: EdgeId) -> impl Iterator<Item = (ArcId, EdgeId)> + '_ {
        self.in_arcs_from(b, 0)
    }
    /// [`CollisionGraph::in_arcs`] of `b` from the `from`-th on (fewer than
    /// [`CollisionGraph::in_degree`]: none).
    pub fn in_arcs_from(&self, b: EdgeId, from: usize) -> impl Iterator<Item = (ArcId, EdgeId)> + '_ {
        let (s, e) = (self.in_start[b] as usize, self.in_start[b + 1] as usize);
        let s = (s + from).min(e);
        // The sources ascend with the arc ids: each is searched for from the last one on
        // (no source per arc is stored), the first one from the node before its own.
        let mut src = match from {
            0 => 0,
            _ => self.in_arcs.get(s).map_or(0, |&k| self.arc_ends(k as usize).0),
        };
        self.in_arcs[s..e].iter().map(move |&k| {
            src = source_from(&self.out_start, src, k as usize);
            (k as usize, src)
        })
    }
    /// The position among `b`'s in-arcs (sorted by source, from the `from`-th on) of the
    /// first whose source `keep` takes and whose R_c holds orientation `k`, if any.
    ///
    /// The same answer as `in_arcs_from(b, from).position(..)`, found faster where few
    /// sources are taken: the sets of a batch of taken arcs are looked up together, so
    /// their loads (one set after another far apart in memory) overlap rather than wait
    /// one by one, and a source `keep` refuses costs no load of its set at all.
    pub fn first_in_arc_holding(&self, b: EdgeId, from: usize, k: usize, keep: impl Fn(EdgeId) -> bool) -> Option<usize> {
        const BATCH: usize = 8;
        let holds = |arc: usize| self.arc_set(arc).contains(k);
        let mut batch = [(0usize, 0usize); BATCH];
        let mut len = 0;
        let mut first = true;
        for (pos, (arc, src)) in self.in_arcs_from(b, from).enumerate() {
            if !keep(src) {
                continue;
            }
            // The first taken arc alone: a search that ends at once reads no more.
            if first {
                first = false;
                if holds(arc) {
                    return Some(from + pos);
                }
                continue;
            }
            batch[len] = (from + pos, arc);
            len += 1;
            if len == BATCH {
                let hit: [bool; BATCH] = std::array::from_fn(|i| holds(batch[i].1));
                if let Some(i) = hit.iter().position(|h| *h) {
                    return Some(batch[i].0);
                }
                len = 0;
            }
        }
        batch[..len].iter().find(|&&(_, arc)| holds(arc)).map(|&(pos, _)| pos)
    }
    /// How many arcs come into `b`.
    pub fn in_degree(&self, b: EdgeId) -> usize {
        (self.in_start[b + 1] - self.in_start[b]) as usize
    }
    /// Target of an arc (without [`CollisionGraph::arc_ends`]' search for the source).
    #[inline]
    pub fn arc_target(&self, arc: ArcId) -> EdgeId {
        self.arc_target[arc] as usize
    }
    /// Source and target of an arc; the source is searched for in the nodes' runs.
    pub fn arc_ends(&self, arc: ArcId) -> (EdgeId, EdgeId) {
        (self.out_start.partition_point(|&x| x as usize <= arc) - 1, self.arc_target[arc] as usize)
    }
    /// R_c of an arc.
    #[inline]
    pub fn arc_set(&self, arc: ArcId) -> ArcSet<'_> {
        let (s, e) = (self.arc_span[arc] as usize, self.arc_span[arc + 1] as usize);
        ArcSet { first: self.arc_first[arc] as usize, words: &self.arc_words[s..e] }
    }
    /// Targets of `a`'s outgoing arcs, ascending, one per arc of [`CollisionGraph::out_arc_ids`].
    #[inline]
    pub fn out_targets(&self, a: EdgeId) -> &[u32] {
        &self.arc_target[self.out_start[a] as usize..self.out_start[a + 1] as usize]
    }

    /// Calls `f` with each item of `items`, in order, and the R_c of its arc (`arc_of`),
    /// reading a batch of sets ahead. Sets picked sparsely out of the arrays lie on cache
    /// lines of their own; loads of a whole batch issued before any is used overlap, where
    /// loads interleaved with the caller's branchy work wait one by one (peeling's scans
    /// spent half their time so).
    #[inline]
    pub fn for_each_arc_set<T>(&self, items: &[T], arc_of: impl Fn(&T) -> ArcId, mut f: impl FnMut(&T, ArcSet<'_>)) {
        const AHEAD: usize = 16;
        for batch in items.chunks(AHEAD) {
            let mut touched = 0u64;
            for item in batch {
                let arc = arc_of(item);
                let (s, e) = (self.arc_span[arc] as usize, self.arc_span[arc + 1] as usize);
                // Every arc has a non-empty span; its first and last words cover its lines.
                touched ^= self.arc_words[s] ^ self.arc_words[e - 1];
            }
            std::hint::black_box(touched);
            for item in batch {
                f(item, self.arc_set(arc_of(item)));
            }
        }
    }

    /// The arc from a to b, if any.
    pub fn find_arc(&self, a: EdgeId, b: EdgeId) -> Option<ArcId> {
        let (s, e) = (self.out_start[a] as usize, self.out_start[a + 1] as usize);
        self.arc_target[s..e].binary_search(&(b as u32)).ok().map(|k| s + k)
    }
    /// S_c^i of node `e` (`end` 0: drawn from `edges[e][0]`, 1: from `edges[e][1]`).
    pub fn self_set(&self, e: EdgeId, end: usize) -> &[u64] {
        let at = (2 * e + end) * self.words;
        &self.self_bits[at..at + self.words]
    }
    /// Orientations in which printing `e` takes the nozzle below the platform.
    pub fn platform_set(&self, e: EdgeId) -> &[u64] {
        &self.platform_bits[e * self.words..(e + 1) * self.words]
    }
    /// Figures about the build.
    pub fn stats(&self) -> &CollideStats {
        &self.stats
    }
}

/// The node whose run of out-arcs in `out_start` holds arc `k`, searched for from node
/// `from` on (`out_start[from] <= k`) by galloping: the in-arcs of a node have ascending
/// sources a few nodes apart, so the search mostly ends at the first or second probe.
#[inline]
fn source_from(out_start: &[u32], from: usize, k: usize) -> usize {
    let (mut lo, mut hi, mut step) = (from, from + 1, 1);
    while hi < out_start.len() && out_start[hi] as usize <= k {
        lo = hi;
        hi = lo + step;
        step *= 2;
    }
    let hi = hi.min(out_start.len());
    lo + out_start[lo + 1..hi].partition_point(|&x| x as usize <= k)
}

/// Lanes of a wide block, whose flags [`geom::ProbeLanes::classify`] writes a byte each.
const LANES: usize = geom::WIDE_LANES;

/// The lowest bit of each of a word's eight bytes: one bit per lane of a block's flags.
const LANE_BITS: u64 = 0x0101_0101_0101_0101;

/// The lane mask (bit l for lane l) of a word with bits only at [`LANE_BITS`] (lane l's
/// at bit 8l): the multiplier moves bit 8l to bit 56 + l, and its other products land
/// on distinct bits below 56 or above 63, so none carries into the top byte.
#[inline(always)]
fn lanes_of_bytes(x: u64) -> u32 {
    (x.wrapping_mul(0x0102_0408_1020_4080) >> 56) as u32
}

/// One node's out-arcs and sets, as a worker of [`collide`] builds them.
struct NodeOut {
    /// Arc targets, ascending, and their R_c spans back to back (no allocation per
    /// arc): the first non-zero word's index and the span's length per arc.
    targets: Vec<u32>,
    first: Vec<u8>,
    len: Vec<u8>,
    bits: Vec<u64>,
    self_bits: Vec<u64>,
    platform: Vec<u64>,
    pairs: u64,
    tests: u64,
    kernels: u64,
    /// Orientations over all arcs (for the mean), counted here, in parallel.
    bits_set: u64,
}

impl NodeOut {
    /// Tests a far pair over its cap and keeps the arc when it has orientations.
    fn far_arc(&mut self, b: usize, far: &geom::FarHead, index: &DirIndex, bits: &mut [u64]) {
        let (axis, cos_limit, sin_limit) = far.cap();
        let (tests, hits) = far.mark_hits(&index.wide_run(axis, cos_limit, sin_limit), bits);
        self.tests += tests;
        if hits > 0 {
            self.bits_set += hits;
            self.push_arc(b, bits);
        }
    }

    /// Keeps the arc to `b` with orientations `bits`, counting them; leaves `bits` zero.
    fn push_counted(&mut self, b: usize, bits: &mut [u64]) {
        self.bits_set += bits.iter().map(|w| u64::from(w.count_ones())).sum::<u64>();
        self.push_arc(b, bits);
    }

    /// Keeps the arc to `b` with orientations `bits` (counted by the caller); leaves
    /// `bits` zero.
    fn push_arc(&mut self, b: usize, bits: &mut [u64]) {
        let span = ArcSet::spanning(bits);
        let (first, len) = (span.first, span.words.len());
        self.targets.push(b as u32);
        // D has at most 4096 orientations (the profile's limit): 64 words.
        self.first.push(first as u8);
        self.len.push(len as u8);
        // Word by word: a span is a few words, and `extend_from_slice` calls `memcpy` for
        // each (4 % of a 6,348-edge sphere's graph). Taken: `bits` is left all zero for
        // the next pair.
        for w in &mut bits[first..first + len] {
            self.bits.push(std::mem::take(w));
        }
    }
}

/// The graph's flat arrays as the blocks of nodes are appended, in node order.
#[derive(Default)]
struct Flat {
    out_start: Vec<u32>,
    arc_target: Vec<u32>,
    arc_first: Vec<u8>,
    arc_span: Vec<u32>,
    arc_words: Vec<u64>,
    self_bits: Vec<u64>,
    platform_bits: Vec<u64>,
    pairs: u64,
    tests: u64,
    kernels: u64,
    total_bits: u64,
}

impl Flat {
    /// Appends the nodes of `outs`, the next ones in node order.
    fn append(&mut self, outs: Vec<NodeOut>) {
        let arcs_here: usize = outs.iter().map(|o| o.targets.len()).sum();
        self.arc_target.reserve(arcs_here);
        self.arc_first.reserve(arcs_here);
        self.arc_span.reserve(arcs_here);
        self.arc_words.reserve(outs.iter().map(|o| o.bits.len()).sum());
        for o in outs {
            self.arc_target.extend_from_slice(&o.targets);
            self.arc_first.extend_from_slice(&o.first);
            for &l in &o.len {
                let at = self.arc_span.last().copied().unwrap_or(0) as usize + l as usize;
                // u32 like the arc ids: a graph of 2^32 words (32 GiB) is beyond any
                // machine this runs on long before.
                self.arc_span.push(at as u32);
            }
            self.arc_words.extend_from_slice(&o.bits);
            self.out_start.push(self.arc_target.len() as u32);
            self.self_bits.extend_from_slice(&o.self_bits);
            self.platform_bits.extend_from_slice(&o.platform);
            self.pairs += o.pairs;
            self.tests += o.tests;
            self.kernels += o.kernels;
            self.total_bits += o.bits_set;
        }
    }
}

/// Builds the collision graph of `mesh` (already placed) for `printer`'s nozzle over `dirs`,
/// or reads it from `opts.cache` when that holds the graph of the same inputs (and keeps a
/// graph it built there).
///
/// # Errors
/// [`CollideError::Interrupted`] when the cancel flag is raised.
pub fn collide(mesh: &WireMesh, printer: &Printer, dirs: &Orientations, opts: &CollideOptions<'_>) -> Result<CollisionGraph, CollideError> {
    let start = Instant::now();
    let method = opts.method.unwrap_or(Method::Exact);
    let n = mesh.edges().len();
    let grid = index_grid(n);
    let Some(cache) = opts.cache else { return build(mesh, printer, dirs, method, grid, opts) };
    let key = GraphCache::key(mesh, printer, dirs, method);
    if let Some(mut g) = cache.load(&key, n, dirs.len()) {
        g.stats.millis = start.elapsed().as_secs_f64() * 1000.0;
        if let Some(p) = opts.progress {
            p(n, n);
        }
        return Ok(g);
    }
    let g = build(mesh, printer, dirs, method, grid, opts)?;
    cache.store(&key, &g);
    Ok(g)
}

/// Cells per cube face of the orientation index ([`DirIndex`]) for a graph of `edges`
/// edges. Any grid gives the same graph (a cap's list is a superset, every lane decided
/// exactly); the grid sets only the cost. A coarse grid's cells are wider, so caps hold
/// more lanes, but its lists are fewer: 384 cells of about 18 KB (7 MB) at 8 against 1,536
/// (27 MB) at 16, and a model with few pairs per cell reads nearly all of them. Measured
/// (`wireplan collide`, wall, two grids alternately, medians; benches/README.md): the
/// bundled bunny 101 ms at 16 against 84 ms at 8; the icosphere 0.61 s against 0.56 s (5 %
/// more instructions, fewer cache misses and page faults); the 6,348-edge quad sphere
/// 4.09 s against 4.42 s, and 4.05 s at 16 against 4.07 s at 12 (its graph's own memory
/// dwarfs the index's).
fn index_grid(edges: usize) -> usize {
    if edges < 3000 { 8 } else { 12 }
}

/// [`collide`] without the cache, over an index of `grid` cells per cube face.
fn build(mesh: &WireMesh, printer: &Printer, dirs: &Orientations, method: Method, grid: usize, opts: &CollideOptions<'_>) -> Result<CollisionGraph, CollideError> {
    let start = Instant::now();
    let shape = NozzleShape::planning(&printer.nozzle);
    let nd = dirs.len();
    let words = nd.div_ceil(64);
    let frames: Vec<DirFrame> = dirs.dirs().iter().map(|w| DirFrame::new(*w)).collect();
    let index = DirIndex::new(dirs.dirs(), grid);
    let n = mesh.edges().len();
    let reach = shape.reach();
    let sampled = geom::SampledNozzle::new(&shape);

    // Broad phase: BVH over edge boxes.
    let boxes: Vec<Aabb> = (0..n)
        .map(|e| {
            let (p, q) = mesh.segment(e);
            let lo = p.min(q).as_vec3();
            let hi = p.max(q).as_vec3();
            Aabb::new(Vec3A::from(lo), Vec3A::from(hi))
        })
        .collect();
    let indices: Vec<u32> = (0..n as u32).collect();
    let bvh = PlocBuilder::new().build(PlocSearchDistance::Minimum, &boxes, indices, SortPrecision::U64, 1);
    // The whole model's box: a node whose grown box holds it has every edge as a
    // candidate, in id order, without a traversal or a sort (in a model smaller than the
    // nozzle's reach, every node).
    let scene = boxes.iter().fold(Aabb::empty(), |acc, b| acc.union(b));
    let all: Vec<u32> = (0..n as u32).collect();
    // Every tip lies on or above its edge's lowest point, and the nozzle reaches at most
    // `depth` below its tip: an edge whose top is lower than that is never hit.
    let depth = shape.depth_below_tip();
    // Every edge's ends side by side: each pair reads its partner's in one place.
    let ends: Vec<(DVec3, DVec3)> = (0..n).map(|e| mesh.segment(e)).collect();
    let top: Vec<f64> = ends.iter().map(|(p, q)| p.z.max(q.z)).collect();

    let done = AtomicUsize::new(0);
    let step = (n / 100).max(1);
    let cancelled = || opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed));

    let node_out = |a: usize| -> Option<NodeOut> {
            if cancelled() {
                return None;
            }
            let (a0, a1) = mesh.segment(a);
            let mut out = NodeOut { targets: Vec::new(), first: Vec::new(), len: Vec::new(), bits: Vec::new(), self_bits: vec![0; 2 * words], platform: vec![0; words], pairs: 0, tests: 0, kernels: 0, bits_set: 0 };
            // Self and platform sets.
            let low = a0.z.min(a1.z);
            for (k, f) in frames.iter().enumerate() {
                if geom::self_collides_nozzle_segment(&shape, f, a0, a1) {
                    out.self_bits[k / 64] |= 1 << (k % 64);
                }
                if geom::self_collides_nozzle_segment(&shape, f, a1, a0) {
                    out.self_bits[words + k / 64] |= 1 << (k % 64);
                }
                if geom::collides_nozzle_platform(&shape, f.w, low) {
                    out.platform[k / 64] |= 1 << (k % 64);
                }
            }
            // Candidate partners.
            let r = reach as f32;
            let grow = Vec3A::splat(r);
            let query = Aabb::new(boxes[a].min - grow, boxes[a].max + grow);
            let mut found: Vec<u32> = Vec::new();
            let partners: &[u32] = if query.min.cmple(scene.min).all() && query.max.cmpge(scene.max).all() {
                &all
            } else {
                bvh.aabb_traverse(query, |bvh, node| {
                    let node = &bvh.nodes[node as usize];
                    let first = node.first_index as usize;
                    for i in first..first + node.prim_count as usize {
                        found.push(bvh.primitive_indices[i]);
                    }
                    true
                });
                found.sort_unstable();
                &found
            };
            let deep = low - depth;
            // Room for an arc to every partner, of a span of three words (a span is about
            // half of an orientation set's words): the arrays seldom grow, and pages of room
            // never written are never touched.
            out.targets.reserve(partners.len());
            out.first.reserve(partners.len());
            out.len.reserve(partners.len());
            out.bits.reserve(partners.len() * words.min(3));
            let mut bits = vec![0u64; words];
            let mut flags: Vec<u8> = Vec::with_capacity(nd + 4);
            for &b in partners {
                let b = b as usize;
                if b == a || top[b] < deep {
                    continue;
                }
                let (b0, b1) = ends[b];
                // Every pair leaves `bits` zero: a pair that hits takes its words into
                // the arc, one that misses sets none.
                debug_assert!(bits.iter().all(|w| *w == 0));
                // Most pairs are far: P lies in the ball about its centre through its
                // farthest corner, and that ball alone shows it (no segment distance,
                // no corner cone).
                if method == Method::Exact {
                    let corners = [b0 - a0, b1 - a0, b1 - a1, b0 - a1];
                    let centre = (corners[0] + corners[2]) * 0.5;
                    let half = 0.5 * (corners[2] - corners[0]).length_squared().max((corners[3] - corners[1]).length_squared()).sqrt();
                    let dist = centre.length();
                    let (lo, hi) = (dist - half, dist + half);
                    if lo > reach {
                        continue;
                    }
                    if lo > shape.far_from && hi < shape.head_end {
                        let sin_half = half / dist;
                        let cone = DirectionCone { axis: centre / dist, cos_half: (1.0 - sin_half * sin_half).max(0.0).sqrt() };
                        if let Some(far) = geom::FarHead::new(&shape, &corners, &cone, lo, hi) {
                            out.pairs += 1;
                            out.far_arc(b, &far, &index, &mut bits);
                            continue;
                        }
                    }
                }
                let d = geom::distance_segment_segment(a0, a1, b0, b1);
                if d > reach {
                    continue;
                }
                out.pairs += 1;
                let mut any = false;
                match method {
                    Method::Exact => {
                        let corners = [b0 - a0, b1 - a0, b1 - a1, b0 - a1];
                        let d_max = corners.iter().map(|c| c.length_squared()).fold(0.0f64, f64::max).sqrt();
                        let cone = DirectionCone::of_points(&corners);
                        // Far pairs: only the head's radius matters, a few dot products
                        // per orientation decide.
                        if let Some(far) = geom::FarHead::new(&shape, &corners, &cone, d, d_max) {
                            out.far_arc(b, &far, &index, &mut bits);
                            continue;
                        }
                        let cone_half = cone.half_angle();
                        // Per part: the angle from the pair's direction cone within which
                        // that part of the nozzle can reach P.
                        let cos_of = |a: Option<f64>| match a {
                            None => 2.0,
                            Some(a) if a + cone_half >= std::f64::consts::PI => -2.0,
                            Some(a) => (a + cone_half).cos(),
                        };
                        let reach_cone = geom::angular_reach_cone(&shape, d);
                        let reach_head = geom::angular_reach_head(&shape, d, d_max);
                        let (cos_cone, cos_head) = (cos_of(reach_cone), cos_of(reach_head));
                        let Some(spread) = (match (reach_cone, reach_head) {
                            (Some(x), Some(y)) => Some(x.max(y)),
                            (x, y) => x.or(y),
                        }) else {
                            continue;
                        };
                        let limit = spread + cone_half;
                        let gram = geom::AxisGram::new(&corners);
                        let slack = crate::tolerance::KERNEL_SLACK_MM;
                        let head_by_axis = d_max < shape.head_end;
                        let (head_r2, head_z) = ((shape.head_radius + slack).powi(2), shape.head_start - slack);
                        let unbounded = geom::NearCone::unbounded(&shape, &corners);
                        // A pair that shares a vertex (P's plane through the tip, so no
                        // unbounded cone): the sector of P's directions instead.
                        let sector = if unbounded.is_none() { geom::TipSector::new(&shape, &corners) } else { None };
                        // Near pairs: decided exactly on the sphere of directions.
                        if let Some(near) = geom::NearCone::new(&shape, &corners, d, d_max) {
                            let limit = reach_cone.unwrap_or(0.0) + cone_half;
                            let cap = index.cap_within(cone.axis, limit);
                            let (tests, hit) = near.mark_hits(&cap, &mut bits);
                            out.tests += tests;
                            any = hit;
                            if any {
                                out.push_counted(b, &mut bits);
                            }
                            continue;
                        }
                        // Which parts may reach, and the probes, eight orientations at a
                        // time; the exact tests for what the probes leave open.
                        let lanes = geom::ProbeLanes::new(&shape, &corners, cone.axis, cos_cone, cos_head);
                        let run = index.wide_run_within(cone.axis, limit);
                        let len = lanes.classify(&run, &mut flags);
                        // A block's eight flags at a time: its probe hits set at once, the
                        // exact tests only for lanes with a part on and no probe hit (the
                        // flags hold PROBE_HIT only with a part on, and nothing for lanes
                        // not in the cap).
                        for (j, block) in run.blocks[..len.div_ceil(LANES)].iter().enumerate() {
                            let word = u64::from_le_bytes(flags[LANES * j..LANES * (j + 1)].try_into().expect("a block's flags"));
                            let on = (word | word >> 1) & LANE_BITS;
                            if on == 0 {
                                continue;
                            }
                            out.tests += u64::from(on.count_ones());
                            let probed = (word >> 2) & LANE_BITS;
                            if probed != 0 {
                                any = true;
                                run.set_lanes(j, lanes_of_bytes(probed), &mut bits);
                            }
                            let mut open = on & !probed;
                            while open != 0 {
                                let l = open.trailing_zeros() as usize / 8;
                                open &= open - 1;
                                let fl = flags[LANES * j + l];
                                let (cone_on, head_on) = (fl & geom::CONE_ON != 0, fl & geom::HEAD_ON != 0);
                                let k = block.ids[l] as usize;
                                let w = dirs.dirs()[k];
                                // The head by P's distance from the axis above the head's
                                // bottom, when P stays below its top; the kernel for the rest.
                                let head_hit = head_on && head_by_axis && gram.along(w).within_above(head_r2, head_z);
                                let hit = head_hit || {
                                    let head_on = head_on && !head_by_axis;
                                    // The cone without its length limit misses: so does the cone.
                                    let cone_on = cone_on && unbounded.as_ref().is_none_or(|c| c.hits(w)) && sector.as_ref().is_none_or(|s| s.may_hit(w));
                                    (cone_on || head_on) && {
                                        out.kernels += 1;
                                        geom::collides_swept_nozzle_segment_parts(&shape, &frames[k], (a0, a1), (b0, b1), cone_on, head_on)
                                    }
                                };
                                if hit {
                                    bits[k / 64] |= 1 << (k % 64);
                                    any = true;
                                }
                            }
                        }
                    }
                    Method::Sampled { samples } => {
                        // The polygon kernel's answer at each tip sample, culled and in lanes.
                        let c = sampled.mark_hits(&index, &frames, (a0, a1), samples, (b0, b1), &mut bits);
                        out.tests += c.tests;
                        out.kernels += c.kernels;
                        any = c.any;
                    }
                }
                if any {
                    out.push_counted(b, &mut bits);
                }
            }
            let c = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(p) = opts.progress {
                if c % step == 0 || c == n {
                    p(c, n);
                }
            }
            Some(out)
    };

    // Nodes run in parallel blocks; each block's arcs go straight into the flat arrays,
    // so only two blocks' buffers exist beside the graph (peak memory ≈ the graph). A
    // block is appended while the next one is computed: appending is a serial copy into
    // memory touched for the first time (a big graph's arcs are hundreds of MB), which
    // would otherwise leave the other core idle.
    let mut flat = Flat { out_start: vec![0u32], arc_span: vec![0], ..Flat::default() };
    flat.self_bits.reserve(2 * n * words);
    flat.platform_bits.reserve(n * words);
    let block = 128;
    let mut pending: Vec<NodeOut> = Vec::new();
    for start in (0..n).step_by(block) {
        let (outs, ()) = rayon::join(
            || (start..(start + block).min(n)).into_par_iter().map(node_out).collect::<Option<Vec<NodeOut>>>(),
            || flat.append(std::mem::take(&mut pending)),
        );
        match outs {
            Some(outs) if !cancelled() => pending = outs,
            _ => return Err(CollideError::Interrupted),
        }
    }
    flat.append(pending);
    let Flat { out_start, arc_target, arc_first, arc_span, arc_words, self_bits, platform_bits, pairs, tests, kernels, total_bits } = flat;
    let total_arcs = arc_target.len();
    let (in_start, in_arcs) = incoming(n, &arc_target);

    let full = full_set(nd);
    let mut closed = 0;
    for e in 0..n {
        let p = &platform_bits[e * words..(e + 1) * words];
        let s1 = &self_bits[2 * e * words..(2 * e + 1) * words];
        let s2 = &self_bits[(2 * e + 1) * words..(2 * e + 2) * words];
        let covered = |s: &[u64]| s.iter().zip(p).zip(&full).all(|((a, b), f)| (a | b) & f == *f);
        if covered(s1) && covered(s2) {
            closed += 1;
        }
    }
    let graph_bytes = 4 * (out_start.len() + arc_target.len() + arc_span.len() + in_start.len() + in_arcs.len())
        + arc_first.len()
        + 8 * (arc_words.len() + self_bits.len() + platform_bits.len());
    let stats = CollideStats {
        method: match method {
            Method::Exact => "exact".to_string(),
            Method::Sampled { samples } => format!("sampled-{}", samples.max(2)),
        },
        nodes: n,
        orientations: nd,
        pairs_considered: pairs,
        orientation_tests: tests,
        kernel_calls: kernels,
        arcs: total_arcs,
        mean_orientations_per_arc: if total_arcs > 0 { total_bits as f64 / total_arcs as f64 } else { 0.0 },
        closed_in_empty_graph: closed,
        millis: start.elapsed().as_secs_f64() * 1000.0,
        graph_bytes,
        from_cache: false,
    };
    Ok(CollisionGraph { dirs: nd, words, out_start, arc_target, arc_span, arc_first, arc_words, in_start, in_arcs, self_bits, platform_bits, stats })
}

/// Incoming arcs grouped by target, sources ascending (arc ids ascend with source): the
/// start of each target's run (`n + 1` entries) and the runs.
///
/// In parallel: the counts by chunks of arcs, then the runs by one band of targets per
/// thread, the bands holding about as many arcs each and every band writing only its own
/// part of the runs (each band reads all the targets, which streams; the writes are what
/// is scattered). The result does not depend on the number of threads.
fn incoming(n: usize, arc_target: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let count = || vec![0u32; n + 1];
    let mut in_start = arc_target
        .par_chunks(1 << 20)
        .fold(count, |mut c, chunk| {
            for &b in chunk {
                c[b as usize + 1] += 1;
            }
            c
        })
        .reduce(count, |mut a, b| {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
            a
        });
    for i in 0..n {
        in_start[i + 1] += in_start[i];
    }
    let total = arc_target.len();
    let bands = rayon::current_num_threads();
    // Band j: the targets from `edges[j]` on, the arcs into them `in_start[edges[j]]..`.
    let mut edges: Vec<usize> = (0..bands).map(|j| in_start.partition_point(|&s| (s as usize) * bands < total * j).saturating_sub(1).min(n)).collect();
    edges[0] = 0;
    edges.push(n);
    edges.dedup();
    let mut in_arcs = vec![0u32; total];
    let mut parts: Vec<(usize, usize, &mut [u32])> = Vec::with_capacity(edges.len());
    let mut rest = &mut in_arcs[..];
    for w in edges.windows(2) {
        let (part, tail) = rest.split_at_mut((in_start[w[1]] - in_start[w[0]]) as usize);
        parts.push((w[0], w[1], part));
        rest = tail;
    }
    parts.into_par_iter().for_each(|(lo, hi, part)| {
        let base = in_start[lo];
        let mut fill: Vec<u32> = in_start[lo..hi].iter().map(|&s| s - base).collect();
        for (k, &b) in arc_target.iter().enumerate() {
            let b = b as usize;
            if (lo..hi).contains(&b) {
                let at = &mut fill[b - lo];
                part[*at as usize] = k as u32;
                *at += 1;
            }
        }
    });
    (in_start, in_arcs)
}

/// The bitset with every one of `n` orientations set.
pub fn full_set(n: usize) -> Vec<u64> {
    let words = n.div_ceil(64);
    let mut v = vec![u64::MAX; words];
    if n % 64 != 0 {
        v[words - 1] = (1u64 << (n % 64)) - 1;
    }
    v
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use glam::DVec3;
    use crate::mesh::RawMesh;
    use crate::place::{place, PlaceOptions, UpAxis};

    pub(crate) fn grid_mesh(nx: usize, ny: usize, size: f64, bump: f64) -> WireMesh {
        let mut positions = Vec::new();
        for j in 0..=ny {
            for i in 0..=nx {
                let x = i as f64 * size;
                let y = j as f64 * size;
                let z = bump * ((i * 7 + j * 3) % 5) as f64;
                positions.push(DVec3::new(x, y, z + 5.0 * (i as f64)));
            }
        }
        let mut faces = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let v = |i: usize, j: usize| j * (nx + 1) + i;
                faces.push(vec![v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)]);
            }
        }
        crate::testutil::placed(RawMesh { positions, faces, ..RawMesh::default() })
    }

    /// A generated quad sphere of `n` (`generate::quad_sphere`) placed +z up, 80 mm tall.
    fn placed_sphere(n: usize) -> WireMesh {
        let (m, _) = WireMesh::try_new(crate::generate::quad_sphere(n, 30.0)).unwrap();
        let opts = PlaceOptions { up: UpAxis::PosZ, extra_rotation: glam::DMat3::IDENTITY, unit_mm: 1.0, height_mm: Some(80.0) };
        place(&m, &opts).unwrap().0
    }

    /// Every lane mask comes back from its bytes (lane l's bit at bit 8l).
    #[test]
    fn lane_masks_come_back_from_their_bytes() {
        for m in 0u32..256 {
            let bytes = (0..LANES).fold(0u64, |w, l| w | u64::from(m >> l & 1) << (8 * l));
            assert_eq!(lanes_of_bytes(bytes), m);
        }
    }

    #[test]
    fn culled_exact_graph_equals_unculled_exact() {
        // Culling and the per-pair fast paths (far pairs by the head's radius, near pairs
        // by the cone on the sphere, the head by P's distance from the axis) must agree
        // with the polygon kernel on every pair × orientation: a small grid of near pairs
        // and a wide, bumpy one where most pairs are far.
        for mesh in [grid_mesh(5, 4, 6.0, 1.5), grid_mesh(9, 6, 8.0, 3.0)] {
            unculled_equals_culled(&mesh);
        }
    }

    #[test]
    fn the_index_grid_changes_no_bit_of_the_graph() {
        // The grids `index_grid` picks and two others: the same arcs, sets and self and
        // platform sets, on a bumpy grid of far pairs and on a placed quad sphere (caps
        // in every cell, wholly below the orientations or reaching over them all).
        let p = Printer::default();
        let d = p.orientations();
        for mesh in [grid_mesh(9, 6, 8.0, 3.0), placed_sphere(5)] {
            let graphs: Vec<CollisionGraph> = [3, 8, 12, 16].iter().map(|&grid| build(&mesh, &p, &d, Method::Exact, grid, &CollideOptions::default()).unwrap()).collect();
            let at = |g: &CollisionGraph| (g.out_start.clone(), g.arc_target.clone(), g.arc_first.clone(), g.arc_span.clone(), g.arc_words.clone(), g.self_bits.clone(), g.platform_bits.clone());
            assert!(graphs[0].arcs() > 500, "a graph of some size ({} arcs)", graphs[0].arcs());
            for g in &graphs[1..] {
                assert!(at(g) == at(&graphs[0]), "the graphs differ");
            }
            // A coarser grid tests more lanes: the grids did differ in their work.
            assert!(graphs[0].stats().orientation_tests > graphs[3].stats().orientation_tests);
        }
        assert_eq!((index_grid(468), index_grid(6348)), (8, 12));
    }

    #[test]
    fn first_in_arc_holding_finds_what_the_plain_search_finds() {
        // Every node, start, orientation and a few filters (all sources, none, about a
        // third and about seven in eight of them, so searches end in the first arc, in
        // a full batch, in the last part batch or nowhere).
        let mesh = grid_mesh(9, 6, 8.0, 3.0);
        let p = Printer::default();
        let d = p.orientations();
        let g = collide(&mesh, &p, &d, &CollideOptions::default()).unwrap();
        let n = mesh.edges().len();
        assert!((0..n).any(|b| g.in_degree(b) > 20), "some in-degree spans several batches");
        let mix = |e: usize, salt: usize| (e.wrapping_mul(2654435761) ^ salt.wrapping_mul(40503)) % 8;
        let filters: [&dyn Fn(EdgeId) -> bool; 4] = [&|_| true, &|_| false, &|e| mix(e, 1) < 3, &|e| mix(e, 2) < 7];
        let mut found = 0;
        for b in 0..n {
            for from in [0, 1, 5, 9, g.in_degree(b) / 2, g.in_degree(b)] {
                for k in 0..d.len() {
                    for keep in filters {
                        let plain = g.in_arcs_from(b, from).position(|(arc, e)| keep(e) && g.arc_set(arc).contains(k)).map(|i| from.min(g.in_degree(b)) + i);
                        assert_eq!(g.first_in_arc_holding(b, from, k, keep), plain, "node {b} from {from} orientation {k}");
                        found += usize::from(plain.is_some());
                    }
                }
            }
        }
        assert!(found > 1000, "the searches found arcs ({found})");
    }

    fn unculled_equals_culled(mesh: &WireMesh) {
        let mesh = mesh.clone();
        let p = Printer { orientation_count: 120, ..Printer::default() };
        let d = p.orientations();
        let g = collide(&mesh, &p, &d, &CollideOptions::default()).unwrap();
        let shape = NozzleShape::planning(&p.nozzle);
        let frames: Vec<DirFrame> = d.dirs().iter().map(|w| DirFrame::new(*w)).collect();
        let n = mesh.edges().len();
        let mut arcs = 0;
        for a in 0..n {
            for b in 0..n {
                if a == b {
                    continue;
                }
                let (a0, a1) = mesh.segment(a);
                let (b0, b1) = mesh.segment(b);
                let mut set = vec![0u64; g.words()];
                for (k, f) in frames.iter().enumerate() {
                    if geom::collides_swept_nozzle_segment(&shape, f, a0, a1, b0, b1) {
                        set[k / 64] |= 1 << (k % 64);
                    }
                }
                match g.find_arc(a, b) {
                    Some(arc) => {
                        arcs += 1;
                        assert_eq!(g.arc_set(arc).to_words(g.words()), set, "arc {a}->{b}");
                    }
                    None => assert!(set.iter().all(|w| *w == 0), "missing arc {a}->{b}"),
                }
            }
        }
        assert_eq!(arcs, g.arcs());
        assert!(g.arcs() > 0);
        // In-arcs mirror out-arcs, and a run read from any point on is its tail.
        for b in 0..n {
            let run: Vec<(ArcId, EdgeId)> = g.in_arcs(b).collect();
            assert_eq!(run.len(), g.in_degree(b));
            for &(arc, a) in &run {
                assert_eq!(g.arc_ends(arc), (a, b));
            }
            for from in 0..=run.len() + 1 {
                assert_eq!(g.in_arcs_from(b, from).collect::<Vec<_>>(), run[from.min(run.len())..], "node {b} from {from}");
            }
        }
    }

    #[test]
    fn exact_is_a_superset_of_sampled_and_deterministic_across_threads() {
        let mesh = grid_mesh(6, 5, 5.0, 2.0);
        let p = Printer::default();
        let d = p.orientations();
        let exact = collide(&mesh, &p, &d, &CollideOptions::default()).unwrap();
        let sampled = collide(&mesh, &p, &d, &CollideOptions { method: Some(Method::Sampled { samples: 3 }), ..Default::default() }).unwrap();
        let mut strictly_more = 0;
        for arc in 0..sampled.arcs() {
            let (a, b) = sampled.arc_ends(arc);
            let e = exact.find_arc(a, b).expect("exact misses an arc the sampled mode found");
            for (x, s) in exact.arc_set(e).to_words(exact.words()).iter().zip(sampled.arc_set(arc).to_words(sampled.words())) {
                assert_eq!(x & s, s, "arc {a}->{b}: sampled bit not in exact set");
                strictly_more += (x & !s).count_ones();
            }
        }
        assert!(strictly_more > 0, "sampling should miss some collisions on this grid");
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let g1 = one.install(|| collide(&mesh, &p, &d, &CollideOptions::default()).unwrap());
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let g2 = two.install(|| collide(&mesh, &p, &d, &CollideOptions::default()).unwrap());
        assert_eq!((&g1.arc_span, &g1.arc_first, &g1.arc_words), (&g2.arc_span, &g2.arc_first, &g2.arc_words));
        assert_eq!(g1.arc_target, g2.arc_target);
        assert_eq!(g1.self_bits, exact.self_bits);
    }

    /// The sampled graph (culling, lanes, the kernel in the band) against the
    /// straightforward sampled method: every ordered pair, every orientation, the polygon
    /// kernel at every tip sample. Bit for bit, on a near grid, a wide bumpy grid and a
    /// placed quad sphere, with 2 and 3 samples.
    #[test]
    fn sampled_graph_equals_the_straightforward_sampler() {
        let sphere = placed_sphere(3);
        let p = Printer::default();
        let d = p.orientations();
        let shape = NozzleShape::planning(&p.nozzle);
        let frames: Vec<DirFrame> = d.dirs().iter().map(|w| DirFrame::new(*w)).collect();
        for (mesh, samples) in [(grid_mesh(5, 4, 6.0, 1.5), 3), (grid_mesh(9, 6, 8.0, 3.0), 3), (sphere, 3), (grid_mesh(4, 3, 7.0, 2.0), 2)] {
            let g = collide(&mesh, &p, &d, &CollideOptions { method: Some(Method::Sampled { samples }), ..Default::default() }).unwrap();
            let n = mesh.edges().len();
            let mut arcs = 0;
            for a in 0..n {
                let (a0, a1) = mesh.segment(a);
                for b in (0..n).filter(|b| *b != a) {
                    let (b0, b1) = mesh.segment(b);
                    let mut set = vec![0u64; g.words()];
                    for (k, f) in frames.iter().enumerate() {
                        let hit = (0..samples).any(|i| {
                            let tip = a0 + (a1 - a0) * (i as f64 / (samples - 1) as f64);
                            geom::collides_nozzle_segment(&shape, f, tip, b0, b1)
                        });
                        if hit {
                            set[k / 64] |= 1 << (k % 64);
                        }
                    }
                    match g.find_arc(a, b) {
                        Some(arc) => {
                            arcs += 1;
                            assert_eq!(g.arc_set(arc).to_words(g.words()), set, "arc {a}->{b}");
                        }
                        None => assert!(set.iter().all(|w| *w == 0), "missing arc {a}->{b}"),
                    }
                }
            }
            assert_eq!(arcs, g.arcs());
            assert!(g.arcs() > 0);
            assert!(g.stats().kernel_calls * 100 < g.stats().orientation_tests, "{:?}", g.stats());
        }
    }

    #[test]
    fn arc_sets_are_tight_spans_and_sources_are_found_without_storing_them() {
        let mesh = grid_mesh(6, 5, 5.0, 2.0);
        let p = Printer::default();
        let g = collide(&mesh, &p, &p.orientations(), &CollideOptions::default()).unwrap();
        assert!(g.arcs() > 0);
        let mut short = 0;
        for arc in 0..g.arcs() {
            let s = g.arc_set(arc);
            assert!(s.words.first().is_some_and(|w| *w != 0) && s.words.last().is_some_and(|w| *w != 0), "arc {arc}: {s:?}");
            assert!(s.first + s.words.len() <= g.words());
            short += usize::from(s.words.len() < g.words());
            let dense = s.to_words(g.words());
            for k in 0..64 * g.words() + 70 {
                assert_eq!(s.contains(k), k < 64 * g.words() && dense[k / 64] >> (k % 64) & 1 == 1, "arc {arc}, orientation {k}");
            }
        }
        assert!(short > 0, "every span is all of D's words: the test shows nothing");
        for a in 0..g.nodes() {
            for (arc, b) in g.out_arcs(a) {
                assert_eq!(g.arc_ends(arc), (a, b));
            }
        }
        // Runs with empty nodes between, searched for from every node at or before the one.
        let out_start = [0u32, 0, 3, 3, 3, 7, 8, 8, 8, 20];
        for k in 0..20 {
            let v = (0..out_start.len() - 1).find(|&v| out_start[v] as usize <= k && k < out_start[v + 1] as usize).unwrap();
            for from in (0..=v).filter(|&f| out_start[f] as usize <= k) {
                assert_eq!(source_from(&out_start, from, k), v, "arc {k} from node {from}");
            }
        }
    }

    #[test]
    fn incoming_runs_are_the_arcs_by_target_on_any_number_of_threads() {
        let mut rng = crate::testutil::Lcg::new(61);
        // Targets skewed towards low ids, some nodes with no in-arcs at all.
        let n = 40;
        let targets: Vec<u32> = (0..3000).map(|_| ((rng.next_u64() % 40) * (rng.next_u64() % 40) / 39) as u32).collect();
        let mut start = vec![0u32; n + 1];
        let mut runs = Vec::new();
        for b in 0..n {
            runs.extend((0..targets.len() as u32).filter(|&k| targets[k as usize] as usize == b));
            start[b + 1] = runs.len() as u32;
        }
        assert!(start.windows(2).any(|w| w[0] == w[1]), "a node without in-arcs");
        for threads in [1, 2, 3, 7] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            assert_eq!(pool.install(|| incoming(n, &targets)), (start.clone(), runs.clone()), "{threads} threads");
        }
    }

    #[test]
    fn cancel_stops_the_build() {
        let mesh = grid_mesh(4, 4, 5.0, 1.0);
        let flag = AtomicBool::new(true);
        let p = Printer::default();
        let r = collide(&mesh, &p, &p.orientations(), &CollideOptions { cancel: Some(&flag), ..Default::default() });
        assert_eq!(r.unwrap_err(), CollideError::Interrupted);
    }
}
