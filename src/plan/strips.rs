//! Strips and orientations (section 5.3): prints a set of edges as greedy longest strips
//! honouring G' and support, computes each edge's open orientations from the actual
//! order (the paper's G'_4), then picks per strip the orientations of minimum total
//! rotation by a shortest path over (edge, orientation) layers. Chooses no edge sets.
//!
//! Two strip rules ([`StripRule`]): the paper's keeps every strip inside the set it was
//! given; the long rule (issue 15) lets a strip run on into any edge that may be printed
//! now (G' ready, an end held, an open orientation shared with the strip so far, within
//! the hanging limits below), starts the next strip near where the last one ended, and
//! keeps one orientation, so one platform pose, through each strip.

use super::Traverser;
use crate::mesh::{EdgeId, VertexId};
use crate::tolerance::{STRIP_CHAIN_MAX_TILT_DEG, STRIP_MAX_CHAIN, STRIP_TURN_MM_PER_DEG};

/// The preference for low tilt in the orientation choice, per radian of tilt and step.
pub(crate) const TILT_WEIGHT: f64 = 1e-3;

/// How many edges a guarded start gives way to, one behind another.
const GUARD_DEPTH: usize = 4;

/// How strips are built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StripRule {
    /// Strips run on across the edge sets and contour steps where G', support, the open
    /// orientations and the hanging limits allow, one orientation per strip, the next
    /// strip started near the last end (issue 15).
    #[default]
    Long,
    /// The paper's: greedy strips inside each set E_0*, E_1*, E_2* separately.
    Paper,
}

impl StripRule {
    /// A short name for reports and the `--strips` values.
    pub fn name(&self) -> &'static str {
        match self {
            StripRule::Long => "long",
            StripRule::Paper => "paper",
        }
    }

}

/// One way of building long strips. The long rule plans with each of
/// [`LongStrips::FAMILY`] and keeps the plan with the fewest extrusion starts whose
/// rotation stays within [`STRIP_ROTATION_BUDGET`](crate::tolerance::STRIP_ROTATION_BUDGET)
/// of the paper's strips: running far ahead makes strips longer but can leave edges whose
/// open orientations narrow, and the best balance differs from mesh to mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LongStrips {
    /// Start the next strip nearest the last strip's end (a platform turn counted as
    /// [`STRIP_TURN_MM_PER_DEG`] of travel per degree); otherwise at the lowest field, as
    /// the paper does.
    pub nearest_start: bool,
    /// Prefer a next edge that keeps the strip's orientation over one of the set.
    pub keep_first: bool,
    /// How far, in mean edge lengths, a strip may run on into edges whose field is above
    /// the set's highest: `None` without bound; strips never leave the set at
    /// `f64::NEG_INFINITY`.
    pub reach: Option<f64>,
    /// Guard the edges left behind: a strip runs on only into an edge whose printing
    /// closes the strip's orientation for no unprinted edge, and a start that would close
    /// its orientation for one gives way to that edge when it can be printed now. Running
    /// ahead then takes from no edge a pose it could have kept, which matters most where
    /// the paper's strips never turn the platform (flat tori, tubes).
    pub guard: bool,
}

impl LongStrips {
    /// The ways tried, in order of preference at equal starts.
    pub(crate) const FAMILY: [LongStrips; 8] = [
        LongStrips { nearest_start: false, keep_first: false, reach: Some(1.0), guard: false },
        LongStrips { nearest_start: true, keep_first: false, reach: None, guard: false },
        LongStrips { nearest_start: true, keep_first: true, reach: None, guard: false },
        LongStrips { nearest_start: false, keep_first: false, reach: Some(1.0), guard: true },
        LongStrips { nearest_start: true, keep_first: false, reach: None, guard: true },
        LongStrips { nearest_start: false, keep_first: false, reach: Some(0.0), guard: false },
        LongStrips { nearest_start: false, keep_first: false, reach: Some(0.5), guard: false },
        LongStrips { nearest_start: false, keep_first: false, reach: Some(f64::NEG_INFINITY), guard: false },
    ];

    /// A short name for `stats.strip_rule`.
    pub(crate) fn name(&self) -> String {
        let start = if self.nearest_start { "nearest start" } else { "lowest start" };
        let keep = if self.keep_first { ", pose first" } else { "" };
        let guard = if self.guard { ", guarded" } else { "" };
        let reach = match self.reach {
            None => ", any reach".to_string(),
            Some(r) if r == f64::NEG_INFINITY => ", inside the set".to_string(),
            Some(r) => format!(", reach {r} edge"),
        };
        format!("long ({start}{keep}{reach}{guard})")
    }
}

/// Reads `long` or `paper` (the `--strips` values).
impl std::str::FromStr for StripRule {
    type Err = String;

    fn from_str(s: &str) -> Result<StripRule, String> {
        match s {
            "long" => Ok(StripRule::Long),
            "paper" => Ok(StripRule::Paper),
            _ => Err(format!("`{s}` is not a strip rule: long or paper")),
        }
    }
}

/// The orientations open for printing `e` from `from` after the edges in `printed`:
/// outside the self and platform sets and outside R_c(e, b) for every printed b.
pub(crate) fn open_after(g: &crate::collide::CollisionGraph, mesh: &crate::mesh::WireMesh, e: EdgeId, from: VertexId, printed: &[bool]) -> Vec<u16> {
    let mut blocked = vec![0; g.words()];
    block_by_printed(g, e, printed, &mut blocked);
    open_outside(g, mesh, e, from, &blocked)
}

/// ORs into `blocked` R_c(e, b) of every printed b.
fn block_by_printed(g: &crate::collide::CollisionGraph, e: EdgeId, printed: &[bool], blocked: &mut [u64]) {
    for (arc, b) in g.out_arcs(e) {
        if printed[b] {
            g.arc_set(arc).or_into(blocked);
        }
    }
}

/// The orientations outside `by_arcs`, e's self set drawn from `from` and its platform set.
fn open_outside(g: &crate::collide::CollisionGraph, mesh: &crate::mesh::WireMesh, e: EdgeId, from: VertexId, by_arcs: &[u64]) -> Vec<u16> {
    let end = usize::from(mesh.edges()[e][0] != from);
    let nd = g.dirs();
    // Word by word: the open bits of each word (those of orientations in D), lowest first.
    let open = |(i, ((s, p), a)): (usize, ((&u64, &u64), &u64))| {
        let valid = if 64 * (i + 1) <= nd { u64::MAX } else { (1u64 << (nd - 64 * i)) - 1 };
        !(s | p | a) & valid
    };
    let words = || g.self_set(e, end).iter().zip(g.platform_set(e)).zip(by_arcs).enumerate().map(open);
    let mut ids = Vec::with_capacity(words().map(|w| w.count_ones() as usize).sum());
    for (i, mut w) in words().enumerate() {
        while w != 0 {
            ids.push((64 * i) as u16 + w.trailing_zeros() as u16);
            w &= w - 1;
        }
    }
    ids
}

/// What a traversal keeps of [`open_after`]'s work: per edge, the union of R_c(e, b) over
/// the edges b of the first `seen[e]` steps. The printed edges are the steps' edges and
/// only grow, so a later query ORs in the sets of the steps since, each found by a binary
/// search among e's out-arcs, instead of reading every out-arc again.
pub(crate) struct BlockedSets {
    words: usize,
    bits: Vec<u64>,
    seen: Vec<u32>,
}

/// A binary search for one arc (and a read of its set, far from the last one) against
/// reading one out-arc in a stream, in the choice between bringing a kept set up to date
/// and building it again. Measured: the traversals of the 6,348-edge sphere took 2.0 s in
/// all with 16, 1.8 s with 64, 2.5 s building every set again.
const SEARCH_STEPS: usize = 64;

impl BlockedSets {
    pub(crate) fn new(nodes: usize, words: usize) -> BlockedSets {
        BlockedSets { words, bits: vec![0; nodes * words], seen: vec![0; nodes] }
    }

    /// e's union as of `steps` (whose edges are exactly the `printed` ones).
    fn update(&mut self, g: &crate::collide::CollisionGraph, e: EdgeId, steps: &[RawStep], printed: &[bool]) -> &[u64] {
        let row = &mut self.bits[e * self.words..(e + 1) * self.words];
        let seen = self.seen[e] as usize;
        if (steps.len() - seen) * SEARCH_STEPS < g.out_arc_ids(e).len() {
            for st in &steps[seen..] {
                if let Some(arc) = g.find_arc(e, st.edge) {
                    g.arc_set(arc).or_into(row);
                }
            }
        } else {
            row.fill(0);
            block_by_printed(g, e, printed, row);
        }
        self.seen[e] = steps.len() as u32;
        row
    }
}

/// The long rule's limits on a strand `d` (start to far end) to a free end, from a vertex
/// hanging on `chain` free strands in a row: at most [`STRIP_MAX_CHAIN`] in a row, and one
/// hung from a free tip rising within [`STRIP_CHAIN_MAX_TILT_DEG`] of vertical.
pub(crate) fn may_hang_free(chain: usize, d: glam::DVec3) -> bool {
    if chain + 1 > STRIP_MAX_CHAIN {
        return false;
    }
    chain == 0 || d.z >= d.length() * STRIP_CHAIN_MAX_TILT_DEG.to_radians().cos()
}

/// Records a strand printed from `from` to `to` in the holds: both ends hold, a strand
/// between two held ends leaves neither hanging, one to a free end hangs that end on one
/// more free strand than its start.
pub(crate) fn record_hold(supported: &mut [bool], chain: &mut [u8], from: VertexId, to: VertexId) {
    if supported[to] {
        chain[from] = 0;
        chain[to] = 0;
    } else {
        chain[to] = chain[from].saturating_add(1);
    }
    supported[from] = true;
    supported[to] = true;
}

/// A long-rule extension under consideration: its key (in the set, more to print, far end
/// held, keeps the strip's orientation; the last first with `keep_first`), field, edge,
/// its open orientations, those shared with the strip so far.
type LongCandidate = ((bool, bool, bool, bool), f64, EdgeId, Vec<u16>, Vec<u16>);

/// A long-rule strip start under consideration: its key (closes a pose of others under
/// the guard, travel cost), edge, end, its open orientations.
type LongStart = ((bool, f64), EdgeId, VertexId, Vec<u16>);

/// Orientations in both sorted lists.
fn shared(a: &[u16], b: &[u16]) -> Vec<u16> {
    let (mut i, mut j, mut out) = (0, 0, Vec::new());
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                out.push(a[i]);
                i += 1;
                j += 1;
            }
        }
    }
    out
}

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
    /// Open orientations for printing `e` from `from` now ([`open_after`] the printed edges).
    pub(crate) fn open_now(&self, e: EdgeId, from: VertexId) -> Vec<u16> {
        let mut kept = self.blocked.borrow_mut();
        let by_arcs = kept.update(self.input.graph, e, &self.steps, &self.progress.printed);
        open_outside(self.input.graph, self.input.mesh, e, from, by_arcs)
    }

    /// The unprinted edges of `set`, lowest field first (ties by id), and membership of
    /// them per edge.
    fn todo(&self, set: &[EdgeId]) -> (Vec<EdgeId>, Vec<bool>) {
        let mut todo: Vec<EdgeId> = set.iter().copied().filter(|&e| !self.progress.printed[e]).collect();
        todo.sort_by(|&a, &b| self.input.edge_field[a].total_cmp(&self.input.edge_field[b]).then(a.cmp(&b)));
        let mut in_set = vec![false; self.input.mesh.edges().len()];
        for &e in &todo {
            in_set[e] = true;
        }
        (todo, in_set)
    }

    /// The held ends of `e`, where a strip may start it: lowest field first (ties by id).
    fn held_ends(&self, e: EdgeId) -> Vec<VertexId> {
        let [a, b] = self.input.mesh.edges()[e];
        let mut ends: Vec<VertexId> = [a, b].into_iter().filter(|&v| self.progress.supported[v]).collect();
        ends.sort_by(|&x, &y| self.input.vertex_field[x].total_cmp(&self.input.vertex_field[y]).then(x.cmp(&y)));
        ends
    }

    /// Whether every G' predecessor of `e` is printed.
    pub(crate) fn ready(&self, e: EdgeId) -> bool {
        self.rules.pred[e].iter().all(|&x| self.progress.printed[x as usize] || !self.rules.active[x as usize])
    }

    /// Prints as much of `set` as can be printed now, in greedy strips by the traversal's
    /// strip rule. Returns how many edges were printed (the long rule counts the edges its
    /// strips took from outside `set` too).
    pub(crate) fn print_strips(&mut self, set: &[EdgeId]) -> usize {
        match self.long {
            None => self.print_paper_strips(set),
            Some(way) => self.print_long_strips(set, way),
        }
    }

    /// Records the printing of `e` from `from` in strip `strip`: printed, both ends held,
    /// the hanging chain at the far end, the step.
    fn print_step(&mut self, e: EdgeId, from: VertexId, strip: usize, open: Vec<u16>) -> VertexId {
        let to = self.input.mesh.other_end(e, from);
        record_hold(&mut self.progress.supported, &mut self.progress.chain, from, to);
        self.progress.printed[e] = true;
        self.progress.last_end = Some(to);
        self.steps.push(RawStep { edge: e, from, to, strip, open });
        to
    }

    /// Whether the long rule lets a strand from `at` to `far` hang there: a strand to a
    /// held end always, one to a free end within [`may_hang_free`].
    fn may_hang(&self, at: VertexId, far: VertexId) -> bool {
        if self.progress.supported[far] {
            return true;
        }
        let d = self.input.mesh.vertices()[far] - self.input.mesh.vertices()[at];
        may_hang_free(self.progress.chain[at] as usize, d)
    }

    /// Whether printing `f` now would close orientation `k` for an unprinted edge of the
    /// traversal (`k` in some R_c(g, f) with g unprinted).
    ///
    /// Each (f, k) asked keeps where its last search ended ([`Traverser::closing`]): the
    /// in-arc found then, or the end. The in-arcs before it could not close k then, and
    /// printed edges stay printed, so they cannot now: a search resumes there, and all the
    /// searches of one (f, k) read f's in-arcs once in all.
    fn closes_for_others(&self, f: EdgeId, k: u16) -> bool {
        let g = self.input.graph;
        let mut closing = self.closing.borrow_mut();
        let at = closing.entry((f, k)).or_insert(0);
        let unprinted = |e: EdgeId| self.rules.active[e] && !self.progress.printed[e];
        let answer = match g.first_in_arc_holding(f, *at as usize, k as usize, unprinted) {
            Some(i) => {
                *at = i as u32;
                true
            }
            None => {
                *at = g.in_degree(f) as u32;
                false
            }
        };
        // The unit tests' plans check every answer against the search from the start.
        #[cfg(test)]
        assert_eq!(answer, g.in_arcs(f).any(|(arc, e)| unprinted(e) && g.arc_set(arc).contains(k as usize)), "closes_for_others({f}, {k}) resumed");
        answer
    }

    /// The angle between orientations `a` and `b`, radians.
    fn angle(&self, a: u16, b: u16) -> f64 {
        self.input.angles.get(a as usize, b as usize)
    }

    /// The orientation of `open` (not empty) that the last strip's turns least to, then the
    /// least tilted: the one [`choose_orientations`] gives a strip that keeps one.
    fn nearest_dir(&self, open: &[u16]) -> u16 {
        let cost = |k: u16| self.angle(self.progress.last_dir, k) + TILT_WEIGHT * self.angle(0, k);
        open.iter().copied().fold(open[0], |b, k| if cost(k) < cost(b) { k } else { b })
    }

    /// The long rule: strips started in `set` (the next start the one nearest the last
    /// strip's end, a platform turn counted as [`STRIP_TURN_MM_PER_DEG`] of travel per degree) and run
    /// on into any edge printable now that shares an open orientation with the strip so
    /// far, edges of `set` first.
    fn print_long_strips(&mut self, set: &[EdgeId], way: LongStrips) -> usize {
        let (todo, mut in_set) = self.todo(set);
        let mut printed = 0;
        // How far beyond the set's highest field a strip may run on into other edges.
        let set_top = todo.iter().map(|&e| self.input.edge_field[e]).fold(f64::NEG_INFINITY, f64::max);
        let reach = way.reach.map_or(f64::INFINITY, |r| set_top + r * self.input.mean_edge);
        loop {
            let last = self.progress.last_end.map(|v| self.input.mesh.vertices()[v]);
            let mut start: Option<LongStart> = None;
            for &e in &todo {
                if !in_set[e] || self.progress.printed[e] || !self.ready(e) {
                    continue;
                }
                for v in self.held_ends(e) {
                    let open = self.open_now(e, v);
                    if open.is_empty() {
                        continue;
                    }
                    // With no strip before, the paper's choice: the lowest field (`todo`'s order).
                    let cost = match last {
                        None => 0.0,
                        Some(_) if !way.nearest_start => 0.0,
                        Some(p) => {
                            let turn = self.angle(self.progress.last_dir, self.nearest_dir(&open)).to_degrees();
                            p.distance(self.input.mesh.vertices()[v]) + STRIP_TURN_MM_PER_DEG * turn
                        }
                    };
                    // Under the guard, whether this start closes a pose is asked only where
                    // the answer decides: a start costing no less than a harmless one found
                    // before cannot win either way.
                    let decides = start.as_ref().is_none_or(|((closes, c), ..)| *closes || cost < *c);
                    let key = (way.guard && decides && self.closes_for_others(e, self.nearest_dir(&open)), cost);
                    if start.as_ref().is_none_or(|(c, ..)| key < *c) {
                        start = Some((key, e, v, open));
                    }
                    break;
                }
                // Every start costs the same (none before, or not by distance): the first
                // harmless one wins.
                if (last.is_none() || !way.nearest_start) && start.as_ref().is_some_and(|((closes, _), ..)| !closes) {
                    break;
                }
            }
            // Under the guard, a start that would close its pose for an unprinted edge
            // gives way to that edge when it can be printed now (it has no other chance
            // to keep the pose), and so on down a few such edges.
            if way.guard {
                for _ in 0..GUARD_DEPTH {
                    let Some(((true, c), e, _, open)) = &start else { break };
                    let k = self.nearest_dir(open) as usize;
                    let g = self.input.graph;
                    let victim = g.in_arcs(*e).filter(|&(arc, x)| self.rules.active[x] && !self.progress.printed[x] && g.arc_set(arc).contains(k) && self.ready(x)).find_map(|(_, x)| {
                        self.held_ends(x).into_iter().find_map(|w| {
                            let o = self.open_now(x, w);
                            o.binary_search(&(k as u16)).is_ok().then_some((x, w, o))
                        })
                    });
                    match victim {
                        Some((x, w, o)) => {
                            let closes = self.closes_for_others(x, self.nearest_dir(&o));
                            start = Some(((closes, *c), x, w, o));
                        }
                        None => break,
                    }
                }
            }
            let Some((_, mut e, mut from, mut open)) = start else { break };
            let strip = self.counts.strips;
            self.counts.strips += 1;
            let mut common = open.clone();
            let mut dir = self.nearest_dir(&common);
            loop {
                let to = self.print_step(e, from, strip, open);
                in_set[e] = false;
                printed += 1;
                let mut best: Option<LongCandidate> = None;
                let mut lost_pose = false;
                for &f in self.input.mesh.vertex_edges(to) {
                    if !self.rules.active[f] || self.progress.printed[f] || !self.ready(f) {
                        continue;
                    }
                    if !in_set[f] && self.input.edge_field[f] > reach {
                        continue;
                    }
                    let far = self.input.mesh.other_end(f, to);
                    if !self.may_hang(to, far) {
                        continue;
                    }
                    let o = self.open_now(f, to);
                    if o.is_empty() {
                        continue;
                    }
                    let keep = shared(&o, &common);
                    if keep.is_empty() {
                        lost_pose = true;
                        continue;
                    }
                    let keeps = keep.binary_search(&dir).is_ok();
                    if way.guard && self.closes_for_others(f, if keeps { dir } else { self.nearest_dir(&keep) }) {
                        continue;
                    }
                    let more = self.input.mesh.vertex_edges(far).iter().any(|&h| h != f && self.rules.active[h] && !self.progress.printed[h]);
                    let held = self.progress.supported[far];
                    let key = if way.keep_first { (keeps, in_set[f], more, held) } else { (in_set[f], more, held, keeps) };
                    let fld = self.input.edge_field[f];
                    let better = match &best {
                        None => true,
                        Some((k, bf, id, ..)) => key > *k || (key == *k && (fld < *bf || (fld == *bf && f < *id))),
                    };
                    if better {
                        best = Some((key, fld, f, o, keep));
                    }
                }
                match best {
                    Some((_, _, f, o, keep)) => {
                        e = f;
                        from = to;
                        open = o;
                        common = keep;
                        dir = self.nearest_dir(&common);
                    }
                    None => {
                        if lost_pose {
                            self.counts.pose_ends += 1;
                        }
                        break;
                    }
                }
            }
            self.progress.last_dir = dir;
        }
        printed
    }

    /// The paper's rule: greedy strips inside `set`.
    fn print_paper_strips(&mut self, set: &[EdgeId]) -> usize {
        let (todo, mut in_set) = self.todo(set);
        let mut printed = 0;
        loop {
            // Start: the lowest-field ready edge with a supported end and an open orientation.
            let mut start = None;
            for &e in &todo {
                if !in_set[e] || self.progress.printed[e] || !self.ready(e) {
                    continue;
                }
                for v in self.held_ends(e) {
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

/// The cheapest path through the steps' open sets, one orientation per step (a Viterbi
/// search over (step, orientation) layers): `first(k)` prices orientation `k` at
/// `steps[0]`, `arc(s, l, c, at)` the path that reaches `l` at step `s − 1` for `at` and
/// goes on to `c` at step `s`, and `node(s, c)` is added to `c` at step `s > 0` after the
/// cheapest arc into it. Ties go to the earlier candidate. Returns the orientation id per
/// step. The orientation choices below differ only in these prices.
///
/// An arc never costs less than the path it goes on from (`arc(s, l, c, at) ≥ at`), and
/// `change(s)` is a price every arc that changes orientation at step `s` pays at least
/// (`arc(s, l, c, at) ≥ at + change(s)` for `l ≠ c`, 0 when there is none). So where keeping
/// `c` costs less than the cheapest path so far plus that, keeping wins outright; otherwise
/// the arcs into `c` are priced from the cheapest path up, until a path plus `change(s)`
/// costs more than the best arc found — the same path as a scan of every pair.
pub(crate) fn cheapest_path(
    steps: &[RawStep],
    first: impl Fn(usize) -> f64,
    arc: impl Fn(usize, usize, usize, f64) -> f64,
    node: impl Fn(usize, usize) -> f64,
    change: impl Fn(usize) -> f64,
) -> Vec<usize> {
    if steps.is_empty() {
        return Vec::new();
    }
    let mut cost: Vec<f64> = steps[0].open.iter().map(|&k| first(k as usize)).collect();
    // back[s][c]: the index into steps[s - 1].open the cheapest path to (s, c) comes from.
    let mut back: Vec<Vec<u32>> = vec![Vec::new()];
    // The last step's paths by cost (then index), made when first needed at a step: their
    // (cost key, index into `last`), costs and orientations side by side for the scan.
    let mut by: Vec<(u64, u32)> = Vec::new();
    let (mut by_at, mut by_id): (Vec<f64>, Vec<usize>) = (Vec::new(), Vec::new());
    let mut ncost: Vec<f64> = Vec::new();
    for s in 1..steps.len() {
        let (cur, last) = (&steps[s].open, &steps[s - 1].open);
        debug_assert!(cur.windows(2).all(|w| w[0] < w[1]), "open sets are sorted");
        ncost.clear();
        ncost.resize(cur.len(), f64::INFINITY);
        let mut nb = vec![0u32; cur.len()];
        let floor = change(s);
        let bound = change_bound(&cost, floor);
        // `last` and `cur` are sorted: `li` walks to c's place in `last`.
        let mut li = 0;
        let mut sorted = false;
        for (ci, &c) in cur.iter().enumerate() {
            while li < last.len() && last[li] < c {
                li += 1;
            }
            let kept = (li < last.len() && last[li] == c).then(|| arc(s, c as usize, c as usize, cost[li]));
            match kept {
                Some(v) if floor > 0.0 && v < bound => {
                    ncost[ci] = v;
                    nb[ci] = li as u32;
                }
                _ => {
                    if let Some(v) = kept {
                        ncost[ci] = v;
                        nb[ci] = li as u32;
                    }
                    if !sorted {
                        sorted = true;
                        by.clear();
                        by.extend(cost.iter().enumerate().map(|(l, &x)| (ordered_bits(x), l as u32)));
                        by.sort_unstable();
                        by_at.clear();
                        by_at.extend(by.iter().map(|&(_, l)| cost[l as usize]));
                        by_id.clear();
                        by_id.extend(by.iter().map(|&(_, l)| last[l as usize] as usize));
                    }
                    // From the cheapest path up: a changing arc costs at least its path
                    // plus `floor`, so once that passes the best arc so far, none beats it.
                    let (mut best, mut from) = (ncost[ci], nb[ci]);
                    let skip = if kept.is_some() { li as u32 } else { u32::MAX };
                    for ((&at, &(_, lj)), &l) in by_at.iter().zip(&by).zip(&by_id) {
                        if at + floor.max(0.0) > best {
                            break;
                        }
                        if lj == skip {
                            continue;
                        }
                        let v = arc(s, l, c as usize, at);
                        if v < best || (v == best && lj < from) {
                            best = v;
                            from = lj;
                        }
                    }
                    (ncost[ci], nb[ci]) = (best, from);
                }
            }
            ncost[ci] += node(s, c as usize);
        }
        std::mem::swap(&mut cost, &mut ncost);
        back.push(nb);
    }
    backtrack(steps, &cost, &back)
}

/// What every changing arc into any orientation costs at least, with paths at `cost` and
/// `floor` the least price of a change (float sums are monotonic): a kept orientation
/// cheaper than this beats every change outright. −∞ (nothing is beaten) without a floor.
fn change_bound(cost: &[f64], floor: f64) -> f64 {
    if floor > 0.0 { cost.iter().copied().fold(f64::INFINITY, f64::min) + floor } else { f64::NEG_INFINITY }
}

/// The orientation per step of the cheapest path: from the last step's cheapest (the
/// first of equals) back through `back[s][c]`, the index into `steps[s - 1].open` the
/// cheapest path to (s, c) comes from.
fn backtrack(steps: &[RawStep], cost: &[f64], back: &[Vec<u32>]) -> Vec<usize> {
    let mut chosen = vec![0usize; steps.len()];
    let mut at = (0..cost.len()).fold(0, |b, x| if cost[x] < cost[b] { x } else { b });
    for s in (0..steps.len()).rev() {
        chosen[s] = steps[s].open[at] as usize;
        if s > 0 {
            at = back[s][at] as usize;
        }
    }
    chosen
}

/// [`cheapest_path`] for the prices of a rotation: the arc from `l` to `c` at step `s`
/// costs `at + angle(c, l)`, plus `extra(s)` when `l ≠ c` (the same sums in the same
/// order, so the same path bit for bit). Each (step, orientation) takes the least arc over
/// every orientation of the step before, four at a time (AVX2 where the CPU has it):
/// with the angles' table in hand, a pass over all of them costs less than the
/// generic search's scan from the cheapest path up, which in a plan's flat costs runs
/// through most of them anyway, a mispredicted branch at a time.
pub(crate) fn cheapest_rotation_path(steps: &[RawStep], angles: &Angles, first: impl Fn(usize) -> f64, extra: impl Fn(usize) -> f64, node: impl Fn(usize, usize) -> f64) -> Vec<usize> {
    if steps.is_empty() {
        return Vec::new();
    }
    let mut cost: Vec<f64> = steps[0].open.iter().map(|&k| first(k as usize)).collect();
    let mut back: Vec<Vec<u32>> = vec![Vec::new()];
    let mut arcs = Arcs { at: Vec::new(), ids: Vec::new(), nd: angles.nd };
    let mut ncost: Vec<f64> = Vec::new();
    for s in 1..steps.len() {
        let (cur, last) = (&steps[s].open, &steps[s - 1].open);
        debug_assert!(cur.windows(2).all(|w| w[0] < w[1]), "open sets are sorted");
        let floor = extra(s);
        let bound = change_bound(&cost, floor);
        arcs.set(&cost, last);
        ncost.clear();
        let mut nb = Vec::with_capacity(cur.len());
        let mut li = 0;
        for &c in cur {
            while li < last.len() && last[li] < c {
                li += 1;
            }
            // Keeping c beats every change outright: the search would end there too.
            let kept = (li < last.len() && last[li] == c).then(|| cost[li] + angles.get(c as usize, c as usize));
            let (best, from) = match kept {
                Some(v) if v < bound => (v, li as u32),
                _ => arcs.least(angles.row(c as usize), c, floor),
            };
            ncost.push(best + node(s, c as usize));
            nb.push(from);
        }
        std::mem::swap(&mut cost, &mut ncost);
        back.push(nb);
    }
    backtrack(steps, &cost, &back)
}

/// Lanes of [`Arcs::least`].
const ROTATION_LANES: usize = 4;

/// The arcs out of one step of [`cheapest_rotation_path`]: its paths' costs and
/// orientations, padded to whole lanes (padding at cost ∞, orientation 0), every
/// orientation below `nd`.
struct Arcs {
    at: Vec<f64>,
    ids: Vec<i32>,
    nd: usize,
}

impl Arcs {
    /// The paths to `last`'s orientations at `cost`.
    fn set(&mut self, cost: &[f64], last: &[u16]) {
        assert!(last.iter().all(|&k| usize::from(k) < self.nd), "orientation ids below the table's size");
        self.at.clear();
        self.at.extend_from_slice(cost);
        self.at.resize(cost.len().div_ceil(ROTATION_LANES) * ROTATION_LANES, f64::INFINITY);
        self.ids.clear();
        self.ids.extend(last.iter().map(|&k| i32::from(k)));
        self.ids.resize(self.at.len(), 0);
    }

    /// The least of `at[l] + row[ids[l]]`, plus `floor` where `ids[l] ≠ c`, over l, and
    /// the first l that attains it; `row` is the angles from `c`.
    fn least(&self, row: &[f64], c: u16, floor: f64) -> (f64, u32) {
        assert_eq!(row.len(), self.nd, "a row of the table");
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2, checked just above; every id is below nd, the
                // row's length (asserted in `set` and above).
                return unsafe { self.least_avx2(row, i32::from(c), floor) };
            }
        }
        self.least_lanes(row, i32::from(c), floor)
    }

    /// [`Arcs::least`] in plain code.
    fn least_lanes(&self, row: &[f64], c: i32, floor: f64) -> (f64, u32) {
        let (mut best, mut from) = (f64::INFINITY, 0u32);
        for (l, (&a, &k)) in self.at.iter().zip(&self.ids).enumerate() {
            let v = a + row[k as usize] + if k == c { 0.0 } else { floor };
            if v < best {
                (best, from) = (v, l as u32);
            }
        }
        (best, from)
    }

    /// [`Arcs::least_lanes`] in AVX2 intrinsics, four lanes to a register: each lane
    /// keeps its first least value, and the lanes' least (the first of equals) is the
    /// whole one's. The same sums as the plain code (no fused multiply-add).
    ///
    /// # Safety
    ///
    /// The CPU must have AVX2, and every id must index `row`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn least_avx2(&self, row: &[f64], c: i32, floor: f64) -> (f64, u32) {
        use std::arch::x86_64::*;
        let (cv, fv) = (_mm_set1_epi32(c), _mm256_set1_pd(floor));
        let (mut best, mut from) = (_mm256_set1_pd(f64::INFINITY), _mm256_setzero_pd());
        let (mut idx, four) = (_mm256_set_pd(3.0, 2.0, 1.0, 0.0), _mm256_set1_pd(ROTATION_LANES as f64));
        for (a, k) in self.at.chunks_exact(ROTATION_LANES).zip(self.ids.chunks_exact(ROTATION_LANES)) {
            // SAFETY: four values in each chunk; every id indexes `row` (the caller's
            // contract).
            let (a, k) = unsafe { (_mm256_loadu_pd(a.as_ptr()), _mm_loadu_si128(k.as_ptr().cast())) };
            let g = unsafe { _mm256_i32gather_pd::<8>(row.as_ptr(), k) };
            let same = _mm256_castsi256_pd(_mm256_cvtepi32_epi64(_mm_cmpeq_epi32(k, cv)));
            let v = _mm256_add_pd(_mm256_add_pd(a, g), _mm256_andnot_pd(same, fv));
            let lt = _mm256_cmp_pd::<_CMP_LT_OQ>(v, best);
            best = _mm256_blendv_pd(best, v, lt);
            from = _mm256_blendv_pd(from, idx, lt);
            idx = _mm256_add_pd(idx, four);
        }
        let (mut b, mut f) = ([0.0f64; ROTATION_LANES], [0.0f64; ROTATION_LANES]);
        // SAFETY: four f64s each.
        unsafe {
            _mm256_storeu_pd(b.as_mut_ptr(), best);
            _mm256_storeu_pd(f.as_mut_ptr(), from);
        }
        let mut w = 0;
        for j in 1..ROTATION_LANES {
            if b[j] < b[w] || (b[j] == b[w] && f[j] < f[w]) {
                w = j;
            }
        }
        (b[w], f[w] as u32)
    }
}

/// `x`'s bits mapped so that unsigned order is [`f64::total_cmp`]'s order.
fn ordered_bits(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 { !b } else { b | 1 << 63 }
}

/// Angles between orientations, made once per plan: the strip builder and the layered
/// searches of every way look them up many times.
pub(crate) struct Angles {
    nd: usize,
    table: Vec<f64>,
}

impl Angles {
    /// Every pair of `dirs`, radians.
    pub(crate) fn new(dirs: &[glam::DVec3]) -> Angles {
        let nd = dirs.len();
        // In parallel: 93,025 arc cosines for the default profile, on the way to the
        // traversals.
        use rayon::prelude::*;
        Angles { nd, table: (0..nd * nd).into_par_iter().with_min_len(4096).map(|i| dirs[i / nd].dot(dirs[i % nd]).clamp(-1.0, 1.0).acos()).collect() }
    }

    /// The angle between orientations `a` and `b`, radians. The same number either way
    /// round (the dot product's terms are summed in one order), so a search over many
    /// `b` for one `a` reads one row.
    #[inline]
    pub(crate) fn get(&self, a: usize, b: usize) -> f64 {
        self.table[a * self.nd + b]
    }

    /// Every angle from orientation `a`, by orientation.
    #[inline]
    pub(crate) fn row(&self, a: usize) -> &[f64] {
        &self.table[a * self.nd..(a + 1) * self.nd]
    }
}

/// Chooses an orientation per step for the long strip rule: the path through all the open
/// sets, strip after strip, of minimum total rotation (plus the preference for low tilt,
/// and `pose_weight` radians per change of orientation inside a strip), one shortest path
/// over every step's (step, orientation) layer rather than a greedy one per strip.
pub(crate) fn choose_orientations_whole(steps: &[RawStep], angles: &Angles, pose_weight: f64) -> Vec<usize> {
    let angle = |a: usize, b: usize| angles.get(a, b);
    let tilt = |a: usize| angle(0, a);
    cheapest_rotation_path(
        steps,
        angles,
        |k| angle(0, k) + TILT_WEIGHT * tilt(k),
        |s| if steps[s].strip == steps[s - 1].strip { pose_weight } else { 0.0 },
        |_, c| TILT_WEIGHT * tilt(c),
    )
}

/// The runs of `steps` in one strip each, as index ranges.
pub(crate) fn strip_runs(steps: &[RawStep]) -> Vec<std::ops::Range<usize>> {
    let mut runs = Vec::new();
    let mut i = 0;
    while i < steps.len() {
        let mut j = i;
        while j < steps.len() && steps[j].strip == steps[i].strip {
            j += 1;
        }
        runs.push(i..j);
        i = j;
    }
    runs
}

/// Chooses an orientation per step: per strip, the path through the open sets of minimum
/// total rotation (plus a small preference for low tilt), starting from the previous
/// strip's last orientation.
pub(crate) fn choose_orientations(steps: &[RawStep], dirs: &[glam::DVec3], angles: &Angles) -> Vec<usize> {
    let angle = |a: usize, b: usize| angles.get(a, b);
    let tilts: Vec<f64> = dirs.iter().map(|d| d.z.clamp(-1.0, 1.0).acos()).collect();
    let tilt = |a: usize| tilts[a];
    let mut chosen = Vec::with_capacity(steps.len());
    let mut prev: usize = 0; // +z
    for run in strip_runs(steps) {
        let part = cheapest_rotation_path(&steps[run], angles, |k| angle(prev, k) + TILT_WEIGHT * tilt(k), |_| 0.0, |_, c| TILT_WEIGHT * tilt(c));
        prev = *part.last().expect("a strip has a step");
        chosen.extend(part);
    }
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collide::{collide, CollideOptions};
    use crate::printer::Printer;
    use crate::testutil::Lcg;

    /// The rotation search takes the path the generic search takes with the same prices,
    /// bit for bit: random open sets (small and nearly full, overlapping and not), strips
    /// of random lengths, with and without a price per change inside a strip, and with
    /// every cost tied (one orientation open per step, or all at the same tilt).
    #[test]
    fn rotation_path_is_the_generic_path() {
        let dirs = Printer::default().orientations();
        let angles = Angles::new(dirs.dirs());
        let nd = dirs.len();
        let mut rng = Lcg::new(83);
        let mut changed = 0;
        for case in 0..300 {
            let len = 1 + (rng.next_u64() % 40) as usize;
            let mut strip = 0;
            let steps: Vec<RawStep> = (0..len)
                .map(|_| {
                    if rng.chance(0.2) {
                        strip += 1;
                    }
                    let p = match case % 3 {
                        0 => 0.9,
                        1 => 0.2,
                        _ => 0.02,
                    };
                    let mut open: Vec<u16> = (0..nd as u16).filter(|_| rng.chance(p)).collect();
                    if open.is_empty() {
                        open.push((rng.next_u64() % nd as u64) as u16);
                    }
                    RawStep { edge: 0, from: 0, to: 1, strip, open }
                })
                .collect();
            let pose = if case % 2 == 0 { 0.3 } else { 0.0 };
            let tilt_weight = if case % 5 == 0 { 0.0 } else { TILT_WEIGHT };
            let angle = |a: usize, b: usize| angles.get(a, b);
            let same = |s: usize| steps[s].strip == steps[s - 1].strip;
            let generic = cheapest_path(
                &steps,
                |k| angle(0, k) + tilt_weight * angle(0, k),
                |s, l, c, at| {
                    let mut v = at + angle(c, l);
                    if same(s) && l != c {
                        v += pose;
                    }
                    v
                },
                |_, c| tilt_weight * angle(0, c),
                |s| if same(s) { pose } else { 0.0 },
            );
            let rotation = cheapest_rotation_path(&steps, &angles, |k| angle(0, k) + tilt_weight * angle(0, k), |s| if same(s) { pose } else { 0.0 }, |_, c| tilt_weight * angle(0, c));
            assert_eq!(rotation, generic, "case {case}");
            changed += rotation.windows(2).filter(|w| w[0] != w[1]).count();
        }
        assert!(changed > 100, "the paths change orientation ({changed} changes)");
    }

    /// The AVX2 arcs and the plain ones find the same least arc and the same first index
    /// attaining it, ties included.
    #[test]
    fn least_arc_lanes_agree() {
        let dirs = Printer::default().orientations();
        let angles = Angles::new(dirs.dirs());
        let nd = dirs.len();
        let mut rng = Lcg::new(5);
        for case in 0..2000 {
            let n = 1 + (rng.next_u64() % 300) as usize;
            let last: Vec<u16> = {
                let mut v: Vec<u16> = (0..n).map(|_| (rng.next_u64() % nd as u64) as u16).collect();
                v.sort_unstable();
                v.dedup();
                v
            };
            // Coarse costs, so that many arcs tie.
            let cost: Vec<f64> = last.iter().map(|_| (rng.next_u64() % 4) as f64 * 0.25).collect();
            let mut arcs = Arcs { at: Vec::new(), ids: Vec::new(), nd };
            arcs.set(&cost, &last);
            let c = if case % 2 == 0 { last[0] } else { (rng.next_u64() % nd as u64) as u16 };
            let floor = if case % 3 == 0 { 0.0 } else { 0.5 };
            let row = angles.row(c as usize);
            let plain = arcs.least_lanes(row, i32::from(c), floor);
            assert_eq!(arcs.least(row, c, floor), plain, "case {case}");
            assert!((plain.1 as usize) < last.len(), "a real lane, not padding");
        }
    }

    /// The searches read the table by rows where the paths' prices name (l, c): that is
    /// the same number only if the table is symmetric bit for bit.
    #[test]
    fn angles_are_the_same_either_way_round() {
        for count in [305, 120, 1000] {
            let dirs = Printer { orientation_count: count, ..Printer::default() }.orientations();
            let angles = Angles::new(dirs.dirs());
            for a in 0..dirs.len() {
                for b in 0..dirs.len() {
                    assert_eq!(angles.get(a, b).to_bits(), angles.get(b, a).to_bits(), "{count}: {a}, {b}");
                }
            }
        }
    }

    /// The kept sets, brought up to date step by step or built again, are the union over
    /// the printed edges at every query, on a random print order with queries between the
    /// prints (some soon after the last, some after many steps).
    #[test]
    fn kept_blocked_sets_are_the_union_over_the_printed_edges() {
        let mesh = crate::collide::tests::grid_mesh(9, 7, 6.0, 1.5);
        let printer = Printer::default();
        let g = collide(&mesh, &printer, &printer.orientations(), &CollideOptions::default()).unwrap();
        let n = mesh.edges().len();
        let mut rng = Lcg::new(47);
        let mut order: Vec<EdgeId> = (0..n).collect();
        for i in (1..n).rev() {
            order.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
        }
        let mut kept = BlockedSets::new(n, g.words());
        let (mut printed, mut steps) = (vec![false; n], Vec::new());
        let (mut queries, mut nonempty) = (0, 0);
        for &e in &order {
            let [a, b] = mesh.edges()[e];
            steps.push(RawStep { edge: e, from: a, to: b, strip: 0, open: Vec::new() });
            printed[e] = true;
            for _ in 0..(rng.next_u64() % 4) {
                let q = (rng.next_u64() % n as u64) as usize;
                let mut expect = vec![0; g.words()];
                block_by_printed(&g, q, &printed, &mut expect);
                assert_eq!(kept.update(&g, q, &steps, &printed), &expect[..], "edge {q} after {} steps", steps.len());
                queries += 1;
                nonempty += expect.iter().any(|w| *w != 0) as usize;
            }
        }
        assert!(queries > 100 && nonempty > queries / 2, "{nonempty} of {queries}");
    }
}
