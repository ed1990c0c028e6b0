//! Culling bounds that decide whole ranges of orientations at once: how far (in angle)
//! from ω the nozzle can reach at a given distance, the cone of directions of a
//! parallelogram, and an index of D that lists the orientations inside a cap. Every
//! bound here is an outer bound: it may keep an orientation that turns out free, never
//! drop one that collides.

use std::sync::OnceLock;

use glam::DVec3;

use super::NozzleShape;

/// Largest angle between ω and any nozzle point outside the clearance ball at distance at
/// least `rho` from the tip; `None` when no nozzle point is that far.
///
/// Cone points lie within the half-angle α and no farther than L / cos α; head points
/// `(r, z)` with r ≤ R, z ≥ L are at angle atan(r / z), largest for r = R and the
/// smallest z allowed by |y| ≥ ρ.
pub fn angular_reach(shape: &NozzleShape, rho: f64) -> Option<f64> {
    match (angular_reach_cone(shape, rho), angular_reach_head(shape, rho, f64::INFINITY)) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    }
}

/// The cone's part of [`angular_reach`]: α when a cone point can be `rho` away.
pub fn angular_reach_cone(shape: &NozzleShape, rho: f64) -> Option<f64> {
    (rho.max(shape.clearance) <= shape.cone_len / shape.cos_a).then_some(shape.half_angle)
}

/// The head's part of [`angular_reach`] for points between `rho` and `rho_max` from the
/// tip: `None` when no head point lies in that range of distances.
pub fn angular_reach_head(shape: &NozzleShape, rho: f64, rho_max: f64) -> Option<f64> {
    let rho = rho.max(shape.clearance);
    let l = shape.head_start;
    let top = shape.head_end;
    let r = shape.head_radius;
    if rho * rho > top * top + r * r || rho_max < l {
        return None;
    }
    let z = l.max((rho * rho - r * r).max(0.0).sqrt()).min(top).max(1e-12);
    Some((r / z).atan())
}

/// Largest θ such that the point `y` at distance `rho` from the tip lies in the nozzle
/// for *every* orientation within θ of its direction: the inner bound of the culling
/// (`None` when no such cap exists, for instance inside the clearance ball).
pub fn inner_cap(shape: &NozzleShape, rho: f64) -> Option<f64> {
    if rho < shape.clearance {
        return None;
    }
    let l = shape.cone_len;
    // Head: axial ρ cos θ ∈ [head_start, head_end], radial ρ sin θ ≤ R.
    let head = if rho >= shape.head_start && rho <= shape.head_end {
        Some((shape.head_start / rho).clamp(-1.0, 1.0).acos().min((shape.head_radius / rho).min(1.0).asin()))
    } else {
        None
    };
    // Cone: θ ≤ α, and ρ cos θ ≤ L (automatic when ρ ≤ L, else a band θ ≥ acos(L/ρ)).
    if rho <= l {
        return Some(head.map_or(shape.half_angle, |h| h.max(shape.half_angle)));
    }
    let band_low = if rho <= l / shape.cos_a { Some((l / rho).acos()) } else { None };
    match (head, band_low) {
        (Some(h), Some(b)) if b <= h => Some(h.max(shape.half_angle)),
        (Some(h), _) => Some(h),
        _ => None,
    }
}

/// A circular cone of directions from the origin containing a set of points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DirectionCone {
    /// Unit axis.
    pub axis: DVec3,
    /// cos of the half-angle (−1: every direction).
    pub cos_half: f64,
}

impl DirectionCone {
    /// The cone of every direction.
    pub const ALL: DirectionCone = DirectionCone { axis: DVec3::Z, cos_half: -1.0 };

    /// A cone containing the convex hull of `corners` (seen from the origin), valid when
    /// the hull stays away from the origin; otherwise the whole sphere.
    pub fn of_points(corners: &[DVec3]) -> DirectionCone {
        let mut sum = DVec3::ZERO;
        // A corner at the origin (edges sharing a vertex) adds no direction: P's other
        // points are positive combinations of the other corners. Any other way of
        // containing the origin puts corners on opposite sides and fails below.
        let mut kept = 0;
        let mut inv = [0.0; 8];
        for (c, i) in corners.iter().zip(inv.iter_mut()) {
            let l = c.length();
            if l < 1e-9 {
                continue;
            }
            kept += 1;
            *i = 1.0 / l;
            sum += *c * *i;
        }
        if kept == 0 || corners.len() > inv.len() {
            return DirectionCone::ALL;
        }
        let sl = sum.length();
        if sl < 1e-9 {
            return DirectionCone::ALL;
        }
        let axis = sum / sl;
        let mut min_cos: f64 = 1.0;
        for (c, i) in corners.iter().zip(&inv) {
            if *i > 0.0 {
                min_cos = min_cos.min(axis.dot(*c) * i);
            }
        }
        // A circular cone of half-angle below 90° is convex, so it holds the hull of the
        // corners when it holds the corners.
        if min_cos <= 1e-6 {
            return DirectionCone::ALL;
        }
        // Rounding may put min_cos a hair above the truth: widen by a hair.
        DirectionCone { axis, cos_half: (min_cos - 1e-12).clamp(-1.0, 1.0) }
    }

    /// The half-angle, radians (π: every direction).
    pub fn half_angle(&self) -> f64 {
        self.cos_half.clamp(-1.0, 1.0).acos()
    }

    /// Whether this is the cone of every direction.
    pub fn is_all(&self) -> bool {
        self.cos_half <= -1.0
    }

    /// cos and sin of (half-angle + `extra`), for `extra` in [0, π/2] given by its sine
    /// and cosine: no trigonometric call. `None` when the sum reaches π.
    pub fn widened(&self, sin_extra: f64, cos_extra: f64) -> Option<(f64, f64)> {
        if self.is_all() {
            return None;
        }
        let (c, s) = (self.cos_half, (1.0 - self.cos_half * self.cos_half).max(0.0).sqrt());
        let cos = c * cos_extra - s * sin_extra;
        let sin = s * cos_extra + c * sin_extra;
        // Both angles are at most π/2, so the sum reaches π only at π/2 + π/2.
        (sin > 0.0 || cos > 0.0).then_some((cos, sin.max(0.0)))
    }
}

/// Orientation ids sorted by angle from the centres of a cube map's cells, so the
/// orientations inside any cap are a prefix of one list. Each cell's list is kept in
/// blocks of four orientations with their coordinates (structure of arrays inside a
/// block, blocks back to back), so a cap is read front to back, once, and tested in lanes
/// straight from the index ([`DirIndex::cap`]); and once more in blocks of eight with
/// single-precision coordinates, for lanes that decide in `f32` what they can decide
/// surely and leave the rest to the exact `f64` test ([`DirIndex::wide_run`]).
///
/// A cell's list in either form is made the first time a cap asks for it, so `new` is
/// cheap and a graph pays only for the cells its caps fall in (caps below every
/// orientation ask for none). A list is the same whichever thread makes it, and when.
#[derive(Debug, Clone)]
pub struct DirIndex {
    grid: usize,
    /// Lowest z of an indexed orientation: a cap wholly below it holds none.
    z_min: f64,
    /// Per cell, its list in blocks of [`INDEX_LANES`] and in blocks of [`WIDE_LANES`],
    /// each made the first time a cap asks for it (a graph's caps use some of the cells
    /// and only some of those in both forms; the whole index would be 24 MB to write).
    lists: Vec<CellLists>,
    /// The orientations, for the exact test of a wide lane.
    dirs: Vec<DVec3>,
    /// Per cell: cos and sin of the angular radius of the cell (centre to farthest corner).
    radius: Vec<(f64, f64)>,
    /// Per cell: its centre, the direction its list is sorted from.
    centre: Vec<DVec3>,
}

/// One cell's list, sorted once, and laid out in both forms of blocks, each made on
/// first use.
#[derive(Debug, Clone, Default)]
struct CellLists {
    order: OnceLock<Box<[(f32, u16)]>>,
    narrow: OnceLock<Box<[DirBlock]>>,
    wide: OnceLock<WideList>,
}

/// A cell's list in wide blocks, and the words of each block.
#[derive(Debug, Clone)]
struct WideList {
    blocks: Box<[WideBlock]>,
    words: Box<[BlockWords]>,
}

/// Lanes per block.
pub const INDEX_LANES: usize = 4;

/// Four consecutive orientations of a cell's list: cos of the angle from the cell centre
/// (descending; padding −∞), ids and unit vectors.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub struct DirBlock {
    /// x coordinates.
    pub x: [f64; INDEX_LANES],
    /// y coordinates.
    pub y: [f64; INDEX_LANES],
    /// z coordinates.
    pub z: [f64; INDEX_LANES],
    /// cos of the angle from the cell centre.
    pub cos: [f32; INDEX_LANES],
    /// Orientation ids.
    pub ids: [u16; INDEX_LANES],
}

/// Lanes per wide block.
pub const WIDE_LANES: usize = 8;

/// Eight consecutive orientations of a cell's list, as [`DirBlock`] holds four, with the
/// coordinates rounded to `f32` (the exact ones are the index's, by id). Within the block
/// the lanes are by ascending id (padding last), so that the lanes falling in one word of
/// an orientation set are consecutive ([`BlockWords`]).
#[derive(Debug, Clone, Copy)]
#[repr(C, align(16))]
pub struct WideBlock {
    /// x coordinates.
    pub x: [f32; WIDE_LANES],
    /// y coordinates.
    pub y: [f32; WIDE_LANES],
    /// z coordinates.
    pub z: [f32; WIDE_LANES],
    /// cos of the angle from the cell centre, the same values as the [`DirBlock`]s'.
    pub cos: [f32; WIDE_LANES],
    /// Orientation ids.
    pub ids: [u16; WIDE_LANES],
}

/// Where a [`WideBlock`]'s orientations lie in an orientation set: the words they fall in,
/// ascending, and per word the bits of its lanes. The block's lanes being by ascending
/// id, a word's lanes are the next ones after the word before's, so a mask of lanes sets
/// a word's bits in one deposit (BMI2 `pdep`) instead of a shift and OR per lane.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(16))]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub struct BlockWords {
    /// Per word, the bits of the block's orientations in it (the first `n`).
    bits: [u64; WIDE_LANES],
    /// The words, ascending (the first `n`).
    word: [u16; WIDE_LANES],
    /// Number of words.
    n: u8,
}

impl BlockWords {
    /// The words of the ids `ids`, ascending.
    fn of(ids: &[u16]) -> BlockWords {
        let mut w = BlockWords { bits: [0; WIDE_LANES], word: [0; WIDE_LANES], n: 0 };
        for &k in ids {
            let word = k / 64;
            if w.n == 0 || w.word[w.n as usize - 1] != word {
                w.word[w.n as usize] = word;
                w.n += 1;
            }
            w.bits[w.n as usize - 1] |= 1 << (k % 64);
        }
        w
    }
}

const EMPTY_WIDE: WideBlock = WideBlock { x: [0.0; WIDE_LANES], y: [0.0; WIDE_LANES], z: [0.0; WIDE_LANES], cos: [f32::NEG_INFINITY; WIDE_LANES], ids: [0; WIDE_LANES] };

/// A cap as [`DirIndex::wide_run`] gives it: a cell's whole list in wide blocks, sorted by
/// cosine from the cell centre down from block to block, and the cosine `limit` the cap
/// ends at. The cap's orientations are the lanes with cosine at least `limit`, a prefix of
/// the list: every lane of the blocks before the first block not wholly in the cap, and
/// that block's lanes with cosine at least `limit` (any of its lanes, the lanes being by
/// id); the orientations of [`DirIndex::cap`]. With the exact orientations beside it, and
/// where each block's orientations lie in an orientation set.
#[derive(Debug, Clone, Copy)]
pub struct WideRun<'a> {
    /// The cell's wide blocks (none: the cap is empty).
    pub blocks: &'a [WideBlock],
    /// Per block, the words its orientations fall in (read by the BMI2 deposit).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    words: &'a [BlockWords],
    /// Lanes with `cos >= limit` are in the cap.
    pub limit: f32,
    /// Every orientation by id, exact.
    pub dirs: &'a [DVec3],
}

impl WideRun<'_> {
    /// The lanes of `block` in the cap, bit l for lane l.
    #[inline(always)]
    pub fn lanes(&self, block: &WideBlock) -> u32 {
        block.cos.iter().enumerate().fold(0, |m, (l, c)| m | u32::from(*c >= self.limit) << l)
    }

    /// Number of orientations in the cap.
    pub fn len(&self) -> usize {
        let mut len = 0;
        for b in self.blocks {
            let n = b.cos.iter().filter(|c| **c >= self.limit).count();
            len += n;
            if n < WIDE_LANES {
                break;
            }
        }
        len
    }

    /// Whether the cap holds no orientation.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The cap's orientations as (lane index in the run, id): lane index 8j + l for lane l
    /// of block j.
    pub fn lanes_in(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        let len = self.len();
        let blocks = len.div_ceil(WIDE_LANES);
        self.blocks[..blocks].iter().enumerate().flat_map(move |(j, b)| {
            let lanes = self.lanes(b);
            (0..WIDE_LANES).filter(move |l| lanes >> l & 1 == 1).map(move |l| (WIDE_LANES * j + l, b.ids[l] as usize))
        })
    }

    /// Sets in `bits` the orientations of block `j`'s lanes in `lanes` (bit l for lane l):
    /// a deposit per word with BMI2, a shift and OR per lane without.
    #[inline]
    pub fn set_lanes(&self, j: usize, lanes: u32, bits: &mut [u64]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("bmi2") && std::arch::is_x86_feature_detected!("popcnt") {
                // SAFETY: the CPU has BMI2 and POPCNT, checked just above.
                return unsafe { self.set_lanes_with_bmi2(j, lanes, bits) };
            }
        }
        self.set_lanes_plain(j, lanes, bits);
    }

    /// [`WideRun::set_lanes`] a lane at a time (any CPU).
    #[inline]
    pub fn set_lanes_plain(&self, j: usize, lanes: u32, bits: &mut [u64]) {
        for (l, &k) in self.blocks[j].ids.iter().enumerate() {
            let k = k as usize;
            bits[k / 64] |= u64::from(lanes >> l & 1) << (k % 64);
        }
    }

    /// [`WideRun::set_lanes`] a word at a time: the word's lanes are the next ones of
    /// `lanes`, deposited into its bits. Always inlined, so that a caller compiled for
    /// BMI2 (`target_feature`) inlines the deposit too, which a `target_feature` function
    /// of its own could not promise.
    ///
    /// # Safety
    ///
    /// The CPU must have BMI2 and POPCNT.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub unsafe fn set_lanes_bmi2(&self, j: usize, lanes: u32, bits: &mut [u64]) {
        use std::arch::x86_64::_pdep_u64;
        let w = &self.words[j];
        let mut rest = u64::from(lanes);
        for i in 0..w.n as usize {
            let m = w.bits[i];
            // SAFETY: the caller's CPU has BMI2.
            bits[w.word[i] as usize] |= unsafe { _pdep_u64(rest, m) };
            rest >>= m.count_ones();
        }
    }

    /// [`WideRun::set_lanes_bmi2`] compiled for BMI2, for callers that are not.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "bmi2,popcnt")]
    fn set_lanes_with_bmi2(&self, j: usize, lanes: u32, bits: &mut [u64]) {
        // SAFETY: this function is compiled for BMI2 and POPCNT, so only runs with them.
        unsafe { self.set_lanes_bmi2(j, lanes, bits) }
    }

    /// The exact unit vector of lane `l` of `block`, one of this run's blocks.
    #[inline]
    pub fn exact(&self, block: &WideBlock, l: usize) -> DVec3 {
        self.dirs[block.ids[l] as usize]
    }
}

/// `c`'s bits mapped so that unsigned order is [`f32::total_cmp`]'s order.
fn ordered_bits(c: f32) -> u32 {
    let b = c.to_bits();
    if b >> 31 == 1 { !b } else { b | 1 << 31 }
}

/// The inverse of [`ordered_bits`].
fn from_ordered_bits(o: u32) -> f32 {
    f32::from_bits(if o >> 31 == 1 { o & !(1 << 31) } else { !o })
}

const EMPTY_BLOCK: DirBlock = DirBlock { x: [0.0; INDEX_LANES], y: [0.0; INDEX_LANES], z: [0.0; INDEX_LANES], cos: [f32::NEG_INFINITY; INDEX_LANES], ids: [0; INDEX_LANES] };

/// Slack on the stored cosines (f32) so that a prefix is always a superset.
const COS_SLACK: f64 = crate::tolerance::CULL_WIDEN;

/// The orientations of a cap as [`DirIndex::cap`] gives them: the first `len` lanes of
/// `blocks` (the lanes after them are other orientations or padding, never to be marked).
#[derive(Debug, Clone, Copy)]
pub struct CapSlice<'a> {
    /// Number of orientations in the cap.
    pub len: usize,
    /// The blocks that hold them.
    pub blocks: &'a [DirBlock],
}

impl CapSlice<'_> {
    /// Id of the cap's `i`-th orientation.
    #[inline]
    pub fn id(&self, i: usize) -> usize {
        self.blocks[i / INDEX_LANES].ids[i % INDEX_LANES] as usize
    }

    /// Unit vector of the cap's `i`-th orientation.
    #[inline]
    pub fn dir(&self, i: usize) -> DVec3 {
        let b = &self.blocks[i / INDEX_LANES];
        let l = i % INDEX_LANES;
        DVec3::new(b.x[l], b.y[l], b.z[l])
    }
}

impl DirIndex {
    /// Indexes `dirs` on a cube map of `grid × grid` cells per face.
    pub fn new(dirs: &[DVec3], grid: usize) -> DirIndex {
        let grid = grid.max(1);
        let cells = 6 * grid * grid;
        let z_min = dirs.iter().map(|d| d.z).fold(f64::INFINITY, f64::min);
        let (radius, centre) = (0..cells)
            .map(|cell| {
                let (face, i, j, centre) = cell_place(grid, cell);
                let mut r: f64 = 0.0;
                for (di, dj) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
                    let corner = cell_point(face, (i as f64 + di) / grid as f64, (j as f64 + dj) / grid as f64);
                    r = r.max(centre.dot(corner).clamp(-1.0, 1.0).acos());
                }
                let r = r + 1e-6;
                ((r.cos(), r.sin()), centre)
            })
            .unzip();
        DirIndex { grid, z_min, lists: vec![CellLists::default(); cells], dirs: dirs.to_vec(), radius, centre }
    }

    /// `cell`'s list, made on first use: the orientations' cosines from the cell centre
    /// (as `f32`) and ids, by descending cosine and ties by ascending id (sorted as keys
    /// with the cosine's order in the high bits and the id in the low ones: no two are
    /// equal, so an unstable sort gives the stable order). Both forms of blocks are laid
    /// out from it.
    fn sorted(&self, cell: usize) -> &[(f32, u16)] {
        self.lists[cell].order.get_or_init(|| {
            let centre = self.centre[cell];
            let mut keys: Vec<u64> = self.dirs.iter().enumerate().map(|(k, d)| u64::from(!ordered_bits(centre.dot(*d).clamp(-1.0, 1.0) as f32)) << 16 | k as u64).collect();
            keys.sort_unstable();
            keys.into_iter().map(|key| (from_ordered_bits(!((key >> 16) as u32)), key as u16)).collect()
        })
    }

    /// `cell`'s list in blocks of [`INDEX_LANES`] (in the list's order), made on first use.
    fn narrow(&self, cell: usize) -> &[DirBlock] {
        self.lists[cell].narrow.get_or_init(|| {
            let mut blocks = vec![EMPTY_BLOCK; self.dirs.len().div_ceil(INDEX_LANES).max(1)];
            for (slot, &(c, k)) in self.sorted(cell).iter().enumerate() {
                let (b, l, d) = (&mut blocks[slot / INDEX_LANES], slot % INDEX_LANES, self.dirs[k as usize]);
                (b.cos[l], b.ids[l], b.x[l], b.y[l], b.z[l]) = (c, k, d.x, d.y, d.z);
            }
            blocks.into_boxed_slice()
        })
    }

    /// `cell`'s list in blocks of [`WIDE_LANES`], each block's lanes by ascending id, and
    /// the words of each block; made on first use.
    fn wide(&self, cell: usize) -> &WideList {
        self.lists[cell].wide.get_or_init(|| {
            let sorted = self.sorted(cell);
            let mut blocks = vec![EMPTY_WIDE; self.dirs.len().div_ceil(WIDE_LANES).max(1)];
            let mut words = vec![BlockWords::of(&[]); blocks.len()];
            for ((b, w), chunk) in blocks.iter_mut().zip(words.iter_mut()).zip(sorted.chunks(WIDE_LANES)) {
                let mut lanes = [(0.0f32, 0u16); WIDE_LANES];
                let lanes = &mut lanes[..chunk.len()];
                lanes.copy_from_slice(chunk);
                lanes.sort_unstable_by_key(|&(_, k)| k);
                for (l, &(c, k)) in lanes.iter().enumerate() {
                    let d = self.dirs[k as usize];
                    (b.cos[l], b.ids[l], b.x[l], b.y[l], b.z[l]) = (c, k, d.x as f32, d.y as f32, d.z as f32);
                }
                *w = BlockWords::of(&b.ids[..lanes.len()]);
            }
            WideList { blocks: blocks.into_boxed_slice(), words: words.into_boxed_slice() }
        })
    }

    /// The orientations within the angle of cosine `cos`, sine `sin` (≥ 0) of `axis`
    /// with their coordinates, for tests in lanes (cos below −1: every orientation): the
    /// prefix of the axis's cell list down to cos(angle + the axis's angle from the cell's
    /// centre).
    pub fn cap(&self, axis: DVec3, cos: f64, sin: f64) -> CapSlice<'_> {
        match self.cut(axis, cos, sin) {
            None => CapSlice { len: 0, blocks: &[] },
            Some((cell, limit)) => self.cell_slice(cell, limit),
        }
    }

    /// The same orientations as [`DirIndex::cap`], over the wide blocks, not yet counted:
    /// the lanes find the cap's end as they read its blocks ([`WideRun`]).
    pub fn wide_run(&self, axis: DVec3, cos: f64, sin: f64) -> WideRun<'_> {
        match self.cut(axis, cos, sin) {
            None => WideRun { blocks: &[], words: &[], limit: f32::INFINITY, dirs: &self.dirs },
            Some((cell, limit)) => {
                let list = self.wide(cell);
                WideRun { blocks: &list.blocks, words: &list.words, limit: limit as f32, dirs: &self.dirs }
            }
        }
    }

    /// The cell whose list holds the cap and the cosine the list is cut at; `None` when
    /// the cap is wholly below every orientation.
    fn cut(&self, axis: DVec3, cos: f64, sin: f64) -> Option<(usize, f64)> {
        // The highest point of the cap, cos(angle(axis, z) − angle), below every indexed
        // orientation (pairs whose P points well down, half of a model's pairs): empty.
        if cos >= -1.0 && axis.z < cos {
            let top = axis.z * cos + (1.0 - axis.z * axis.z).max(0.0).sqrt() * sin;
            if top < self.z_min - COS_SLACK {
                return None;
            }
        }
        // An orientation within the cap's angle of the axis lies within that angle plus δ
        // of the cell's centre, δ being the axis's own angle from the centre (at most the
        // cell's radius, and on average about half of it): the list's prefix down to
        // cos(angle + δ).
        let cell = self.cell_of(axis);
        let cd = axis.dot(self.centre[cell]).clamp(-1.0, 1.0);
        let sd = (1.0 - cd * cd).max(0.0).sqrt();
        let limit = if cos < -1.0 || cos <= -cd { -2.0 } else { cos * cd - sin * sd - COS_SLACK };
        Some((cell, limit))
    }

    /// `cell`'s list cut at cosine `limit`, counted: blocks front to back, a block whose
    /// last lane is in holds four, the first that is not ends it.
    fn cell_slice(&self, cell: usize, limit: f64) -> CapSlice<'_> {
        let blocks = self.narrow(cell);
        let limit = limit as f32;
        let mut len = 0;
        for b in blocks {
            if b.cos[INDEX_LANES - 1] >= limit {
                len += INDEX_LANES;
                continue;
            }
            len += b.cos.iter().filter(|c| **c >= limit).count();
            break;
        }
        CapSlice { len, blocks: &blocks[..len.div_ceil(INDEX_LANES)] }
    }

    /// Orientation ids within `angle` radians of `axis` (a superset: ids up to the cell's
    /// radius farther may be included), in no particular order.
    pub fn within(&self, axis: DVec3, angle: f64) -> impl Iterator<Item = usize> + '_ {
        let cap = self.cap_within(axis, angle);
        (0..cap.len).map(move |i| cap.id(i))
    }

    /// [`DirIndex::cap`] for an angle in radians (π or more: every orientation).
    pub fn cap_within(&self, axis: DVec3, angle: f64) -> CapSlice<'_> {
        let (cos, sin) = cos_sin_of_cap(angle);
        self.cap(axis, cos, sin)
    }

    /// [`DirIndex::wide_run`] for an angle in radians (π or more: every orientation).
    pub fn wide_run_within(&self, axis: DVec3, angle: f64) -> WideRun<'_> {
        let (cos, sin) = cos_sin_of_cap(angle);
        self.wide_run(axis, cos, sin)
    }

    /// Orientation ids surely within `angle` radians of `axis` (a subset: those within
    /// `angle` of the axis's cell centre less the cell's radius).
    pub fn surely_within(&self, axis: DVec3, angle: f64) -> impl Iterator<Item = usize> + '_ {
        let cell = self.cell_of(axis);
        let (cr, sr) = self.radius[cell];
        let (c, s) = (angle.cos(), angle.sin());
        // cos(angle − radius); nothing when the angle is below the radius.
        let limit = if angle < cr.acos() { 2.0 } else { c * cr + s * sr + COS_SLACK };
        let cap = self.cell_slice(cell, limit);
        (0..cap.len).map(move |i| cap.id(i))
    }

    fn cell_of(&self, d: DVec3) -> usize {
        let a = d.abs();
        let (face, u, v) = if a.x >= a.y && a.x >= a.z {
            if d.x > 0.0 { (0, -d.z / a.x, d.y / a.x) } else { (1, d.z / a.x, d.y / a.x) }
        } else if a.y >= a.z {
            if d.y > 0.0 { (2, d.x / a.y, -d.z / a.y) } else { (3, d.x / a.y, d.z / a.y) }
        } else if d.z > 0.0 {
            (4, d.x / a.z, d.y / a.z)
        } else {
            (5, -d.x / a.z, d.y / a.z)
        };
        let g = self.grid as f64;
        let i = (((u + 1.0) * 0.5 * g) as usize).min(self.grid - 1);
        let j = (((v + 1.0) * 0.5 * g) as usize).min(self.grid - 1);
        (face * self.grid + i) * self.grid + j
    }
}

/// The cosine and sine of a cap's angle in radians, as [`DirIndex::cap`] takes them: π or
/// more is every orientation (cosine −2).
fn cos_sin_of_cap(angle: f64) -> (f64, f64) {
    if angle >= std::f64::consts::PI {
        (-2.0, 0.0)
    } else {
        (angle.cos(), angle.sin().max(0.0))
    }
}

/// Cell `cell` of a cube map of `grid × grid` cells per face: its face, its place (i, j)
/// on the face, and its centre.
fn cell_place(grid: usize, cell: usize) -> (usize, usize, usize, DVec3) {
    let (face, i, j) = (cell / (grid * grid), (cell / grid) % grid, cell % grid);
    (face, i, j, cell_point(face, (i as f64 + 0.5) / grid as f64, (j as f64 + 0.5) / grid as f64))
}

/// Unit direction of the cube-map point at face coordinates `(s, t)` in [0, 1]².
fn cell_point(face: usize, s: f64, t: f64) -> DVec3 {
    let u = 2.0 * s - 1.0;
    let v = 2.0 * t - 1.0;
    let p = match face {
        0 => DVec3::new(1.0, v, -u),
        1 => DVec3::new(-1.0, v, u),
        2 => DVec3::new(u, 1.0, -v),
        3 => DVec3::new(u, -1.0, v),
        4 => DVec3::new(u, v, 1.0),
        _ => DVec3::new(-u, v, -1.0),
    };
    p.normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::Lcg;
    use crate::printer::Printer;

    /// A wide block's lanes are by ascending id (padding last), and a mask of its lanes
    /// sets exactly those lanes' ids: word by word (BMI2) as lane by lane. Over the whole
    /// list of cells all over the sphere, with every orientation in some block; two
    /// orientation counts, one of them over a few hundred words.
    #[test]
    fn wide_blocks_set_their_lanes_word_by_word() {
        let mut rng = Lcg::new(71);
        for n in [305usize, 40_000] {
            let dirs: Vec<DVec3> = if n == 305 { Printer::default().orientations().dirs().to_vec() } else { (0..n).map(|_| DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(0.0, 1.0)).normalize()).collect() };
            let index = DirIndex::new(&dirs, 3);
            let words = n.div_ceil(64);
            for _ in 0..40 {
                let axis = DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)).normalize();
                let run = index.wide_run(axis, -2.0, 0.0);
                let mut seen = vec![false; n];
                for (j, block) in run.blocks.iter().enumerate() {
                    let real = block.cos.iter().take_while(|c| **c > f32::NEG_INFINITY).count();
                    assert!(block.cos[real..].iter().all(|c| *c == f32::NEG_INFINITY), "padding last");
                    assert!(block.ids[..real].windows(2).all(|w| w[0] < w[1]), "lanes by ascending id");
                    block.ids[..real].iter().for_each(|&k| seen[k as usize] = true);
                    for _ in 0..8 {
                        let lanes = (rng.next_u64() as u32) & ((1 << real) - 1);
                        let mut want = vec![0u64; words];
                        for l in (0..real).filter(|l| lanes >> l & 1 == 1) {
                            let k = block.ids[l] as usize;
                            want[k / 64] |= 1 << (k % 64);
                        }
                        let (mut plain, mut any) = (vec![0u64; words], vec![0u64; words]);
                        run.set_lanes_plain(j, lanes, &mut plain);
                        run.set_lanes(j, lanes, &mut any);
                        assert_eq!((&plain, &any), (&want, &want), "block {j} lanes {lanes:b}");
                    }
                }
                assert!(seen.iter().all(|s| *s), "every orientation in a block");
            }
        }
    }

    #[test]
    fn index_returns_every_direction_inside_a_cap() {
        // On the grids the graph uses and a coarse one: every orientation of the cap is
        // in its list's prefix, and the prefix is cut by the axis's own angle from the
        // cell centre, not the cell's whole radius (on the whole, fewer lanes).
        let d = Printer::default().orientations();
        for grid in [16, 12, 8, 3] {
            let idx = DirIndex::new(d.dirs(), grid);
            // The caps were drawn with increment 1; the angle takes the z draw's top bits.
            let mut rng = Lcg::with_increment(5, 1);
            let (mut cut, mut by_radius) = (0, 0);
            for _ in 0..500 {
                let seed = rng.next_u64();
                let a = (seed >> 20) as f64 / (1u64 << 44) as f64 * std::f64::consts::TAU;
                let seed = rng.next_u64();
                let z = (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
                let r = (1.0 - z * z).sqrt();
                let axis = DVec3::new(r * a.cos(), r * a.sin(), z);
                let angle = (seed >> 40) as f64 / (1u64 << 24) as f64 * 3.3;
                let got: std::collections::BTreeSet<usize> = idx.within(axis, angle).collect();
                for (k, w) in d.dirs().iter().enumerate() {
                    if w.dot(axis).clamp(-1.0, 1.0).acos() <= angle {
                        assert!(got.contains(&k), "grid {grid}: missing {k}");
                    }
                }
                // The cut by the cell's radius, as before.
                let (c, s) = cos_sin_of_cap(angle);
                cut += got.len();
                by_radius += idx.cut(axis, c, s).map_or(0, |(cell, _)| {
                    let (cr, sr) = idx.radius[cell];
                    idx.cell_slice(cell, if c < -1.0 || c <= -cr { -2.0 } else { c * cr - s * sr - COS_SLACK }).len
                });
            }
            assert!(cut < by_radius, "grid {grid}: {cut} lanes against {by_radius}");
        }
    }

    #[test]
    fn inner_cap_is_inside_the_nozzle() {
        let sh = NozzleShape::new(&Printer::default().nozzle);
        let d = Printer::default().orientations();
        let idx = DirIndex::new(d.dirs(), 16);
        for i in 0..400 {
            let rho = 0.5 + i as f64 * 0.45;
            let y = DVec3::new(0.3, -0.5, 0.8).normalize() * rho;
            let Some(th) = inner_cap(&sh, rho) else { continue };
            for k in idx.surely_within(y.normalize(), th) {
                let w = d.dirs()[k];
                assert!(w.dot(y.normalize()).acos() <= th + 1e-9);
                assert!(sh.contains_along(w, y, y.length_squared()), "rho {rho} th {th} k {k}");
            }
        }
    }

    #[test]
    fn angular_reach_bounds_the_nozzle() {
        let sh = NozzleShape::new(&Printer::default().nozzle);
        assert_eq!(angular_reach(&sh, 0.0), Some(45f64.to_radians().max(sh.half_angle)));
        // Far away only the head's upper part reaches: atan(15 / sqrt(ρ² − 15²)).
        let a = angular_reach(&sh, 60.0).unwrap();
        assert!((a - (15.0f64 / (3375.0f64).sqrt()).atan()).abs() < 1e-12);
        assert_eq!(angular_reach(&sh, 1000.0), None);
        let c = DirectionCone::of_points(&[DVec3::new(10.0, 0.0, 0.0), DVec3::new(10.0, 1.0, 0.0)]);
        assert!(c.half_angle() < 0.1);
        let c = DirectionCone::of_points(&[DVec3::new(1.0, 0.0, 0.0), DVec3::new(-1.0, 0.0, 0.0)]);
        assert_eq!(c.half_angle(), std::f64::consts::PI);
        // Widening by an angle given by its sine and cosine adds the angles.
        let c = DirectionCone::of_points(&[DVec3::new(10.0, -3.0, 1.0), DVec3::new(10.0, 3.0, 1.0)]);
        let extra = 0.4f64;
        let (cw, sw) = c.widened(extra.sin(), extra.cos()).unwrap();
        assert!((cw - (c.half_angle() + extra).cos()).abs() < 1e-12 && (sw - (c.half_angle() + extra).sin()).abs() < 1e-12);
    }
}
