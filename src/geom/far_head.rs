//! The swept nozzle against a segment for *far* pairs, decided with a few dot products per
//! orientation: when every point of the parallelogram P is farther from the tip than the
//! head's bottom rim and no farther than its top, only the head can reach P and only its
//! radius matters, so ω collides iff the axis line through the tip comes within R of P on
//! the side ω points to. Exact, like the polygon kernel, up to rounding. Knows nothing else.
//!
//! # Method
//! Write P = {y0 + s·u + t·v : s, t ∈ [0, 1]} (u = b1 − b0, v = a0 − a1). For an
//! orientation ω the squared distance of y from the axis is |y|² − (y·ω)², a convex
//! quadratic in (s, t) whose coefficients are the pair's Gram products less products of
//! the three projections y0·ω, u·ω, v·ω. Its minimum over the unit square is 0 when the
//! unconstrained minimiser lies inside it, else the least of the four edges' 1-D minima.
//!
//! A point of P within R of the axis is at least √(ρ² − R²) ≥ the head's start away
//! along it, in one direction or the other: which one is the sign of y·ω at the
//! minimiser (every point of P near the axis is on the same side, since P is convex and
//! the axis line passes the tip farther than R from P's points in the plane through the
//! tip perpendicular to ω). Under the design's bounds every such point with y·ω > 0 lies
//! in the head slab, so the head test is exactly "minimum ≤ R² and y·ω > 0".
//!
//! In lanes ([`FarHead::mark_hits`]) most orientations are decided before the edges and
//! the interior are looked at: a corner within R is a hit (the exact test's first clause),
//! and f lies above its tangent plane at each corner, so a tangent plane whose least value
//! over the square clears R² is a miss. The lanes do this eight at a time in `f32`, and a
//! lane's `f32` value decides only when it clears its threshold by more than the `f32`
//! rounding can move it (`tolerance::SINGLE_LANE_MARGIN`); a lane left between the two
//! gets the whole test in `f64`. So the bits are the `f64` test's, bit for bit.
//!
//! For the other pairs [`AxisGram`] gives the collision graph bounds that spare most
//! calls of the polygon kernel: P farther than R from the axis misses the head, farther
//! than the cone's rim radius misses the cone, and P's nearest point to the axis inside
//! the head's slab is a hit.

use glam::DVec3;

use super::simd::SingleP;
use super::{DirectionCone, NozzleShape, WideBlock, WideRun};
use crate::tolerance::{KERNEL_SLACK_MM, LANE_BOUND_RELATIVE, SINGLE_COS_MARGIN, SINGLE_LANE_MARGIN, SINGULAR_RELATIVE};

/// The parallelogram P = {y0 + s·u + t·v} prepared for distances from nozzle axes.
#[derive(Debug, Clone, Copy)]
pub struct AxisGram {
    y0: DVec3,
    u: DVec3,
    v: DVec3,
    /// Gram products y0·y0, y0·u, y0·v, u·u, u·v, v·v.
    g: [f64; 6],
}

impl AxisGram {
    /// The Gram products y0·y0, y0·u, y0·v, u·u, u·v, v·v of P = {y0 + s·u + t·v}.
    fn products(y0: DVec3, u: DVec3, v: DVec3) -> [f64; 6] {
        [y0.dot(y0), y0.dot(u), y0.dot(v), u.dot(u), u.dot(v), v.dot(v)]
    }

    /// P with world corners `corners` (cyclic: b0 − a0, b1 − a0, b1 − a1, b0 − a1).
    pub fn new(corners: &[DVec3; 4]) -> AxisGram {
        let y0 = corners[0];
        let u = corners[1] - corners[0];
        let v = corners[3] - corners[0];
        AxisGram { y0, u, v, g: AxisGram::products(y0, u, v) }
    }

    /// The squared distance from the axis along unit `w` as a function on the square,
    /// with the axial coordinates of y0, u and v.
    #[inline]
    pub fn along(&self, w: DVec3) -> AxisDistance {
        let (a0, au, av) = (self.y0.dot(w), self.u.dot(w), self.v.dot(w));
        AxisDistance { q: Quadratic::along(&self.g, a0, au, av), axial: [a0, au, av] }
    }
}

/// The squared distance of P's points from one axis, over the parameter square.
pub struct AxisDistance {
    q: Quadratic,
    axial: [f64; 3],
}

impl AxisDistance {
    /// Whether some point of P lies within `sqrt(r2)` of the axis (either side).
    #[inline]
    pub fn within(&self, r2: f64) -> bool {
        self.q.reaches(r2)
    }

    /// Whether some point of P with axial coordinate at least `z_lo` lies within
    /// `sqrt(r2)` of the axis: P clipped to that half-space is a convex polygon in the
    /// parameter square, and the convex f meets ≤ r2 on it at the interior minimiser or
    /// on an edge (a 1-D quadratic, decided without division as in the square's case).
    pub fn within_above(&self, r2: f64, z_lo: f64) -> bool {
        let [a0, au, av] = self.axial;
        let corners = [(0.0, 0.0, a0), (1.0, 0.0, a0 + au), (1.0, 1.0, a0 + au + av), (0.0, 1.0, a0 + av)];
        if corners.iter().all(|c| c.2 >= z_lo) {
            return self.q.reaches(r2);
        }
        if corners.iter().all(|c| c.2 < z_lo) {
            return false;
        }
        // The square's tangent-plane bound clears R² (with the lanes' margin): so does the
        // part of it above z_lo.
        if self.q.lower_bound() > r2 * (1.0 + LANE_BOUND_RELATIVE) {
            return false;
        }
        let (inside, ns, nt, det) = self.q.interior();
        if inside && a0 * det + ns * au + nt * av >= z_lo * det {
            return true;
        }
        // Clip the square to z ≥ z_lo (Sutherland–Hodgman): at most 5 vertices.
        let mut poly = [(0.0, 0.0); 5];
        let mut n = 0;
        for i in 0..4 {
            let (p, q) = (corners[i], corners[(i + 1) & 3]);
            let (pin, qin) = (p.2 >= z_lo, q.2 >= z_lo);
            if pin {
                poly[n] = (p.0, p.1);
                n += 1;
            }
            if pin != qin && n < 5 {
                let x = (z_lo - p.2) / (q.2 - p.2);
                poly[n] = (p.0 + x * (q.0 - p.0), p.1 + x * (q.1 - p.1));
                n += 1;
            }
        }
        let q = &self.q;
        let f = |(s, t): (f64, f64)| q.c + 2.0 * (q.bu * s + q.bv * t) + q.quu * s * s + 2.0 * q.quv * s * t + q.qvv * t * t;
        let grad = |(s, t): (f64, f64)| (q.bu + q.quu * s + q.quv * t, q.bv + q.quv * s + q.qvv * t);
        for i in 0..n {
            let p = poly[i];
            let e = poly[if i + 1 == n { 0 } else { i + 1 }];
            let fp = f(p);
            if fp <= r2 {
                return true;
            }
            let d = (e.0 - p.0, e.1 - p.1);
            let g = grad(p);
            let b = g.0 * d.0 + g.1 * d.1;
            let a = q.quu * d.0 * d.0 + 2.0 * q.quv * d.0 * d.1 + q.qvv * d.1 * d.1;
            if -b > 0.0 && -b < a && (fp - r2) * a <= b * b {
                return true;
            }
        }
        false
    }

    /// The least squared distance of P from the axis and the axial coordinate of a point
    /// of P attaining it.
    #[inline]
    pub fn nearest(&self) -> (f64, f64) {
        let (best, s, t) = self.q.minimum();
        let [a0, au, av] = self.axial;
        (best, a0 + s * au + t * av)
    }
}

/// P prepared for per-orientation head tests.
#[derive(Debug, Clone, Copy)]
pub struct FarHead {
    gram: AxisGram,
    /// (R + slack)².
    r2: f64,
    /// P's cone of directions: axis and cos(half-angle + the head's angular reach).
    axis: DVec3,
    cos_limit: f64,
    sin_limit: f64,
}

impl FarHead {
    /// Prepares the test when it applies to the parallelogram with world corners
    /// `corners` (cyclic: b0 − a0, b1 − a0, b1 − a1, b0 − a1), `cone` its cone of
    /// directions ([`DirectionCone::of_points`]): `d_min` is the distance from the tip to
    /// P, `d_max` its farthest corner. `None` when the test does not apply
    /// (P comes nearer than the head's bottom rim, within the cone's reach, or reaches
    /// past the head's top).
    #[inline]
    pub fn new(shape: &NozzleShape, corners: &[DVec3; 4], cone: &DirectionCone, d_min: f64, d_max: f64) -> Option<FarHead> {
        if !(d_min > shape.far_from && d_max < shape.head_end) {
            return None;
        }
        let r = shape.head_radius + KERNEL_SLACK_MM;
        // A point of P within R of the axis on the −ω side has −ω within `limit` of the
        // cone's axis; elsewhere the side need not be checked.
        let sin_reach = (r / d_min).min(1.0);
        let (cos_limit, sin_limit) = cone.widened(sin_reach, (1.0 - sin_reach * sin_reach).sqrt()).unwrap_or((-2.0, 0.0));
        Some(FarHead { gram: AxisGram::new(corners), r2: r * r, axis: cone.axis, cos_limit, sin_limit })
    }

    /// The cap outside which no orientation collides: P's cone axis and the cosine and
    /// sine of the cap's angle (cosine −2: every orientation may collide).
    pub fn cap(&self) -> (DVec3, f64, f64) {
        (self.axis, self.cos_limit, self.sin_limit)
    }

    /// Whether the head along unit `w` reaches P.
    #[inline]
    pub fn hits(&self, w: DVec3) -> bool {
        self.hits_given(w, w.dot(self.axis))
    }

    /// [`FarHead::hits`] given `cos_axis` = ω · the cone axis (the caller's culling has it).
    #[inline]
    pub fn hits_given(&self, w: DVec3, cos_axis: f64) -> bool {
        if cos_axis < self.cos_limit {
            return false;
        }
        let d = self.gram.along(w);
        // Only when −ω, too, could be near P's directions must the side be found.
        if cos_axis > -self.cos_limit {
            return d.within(self.r2);
        }
        let (best, axial) = d.nearest();
        best <= self.r2 && axial > 0.0
    }
}

/// Lanes per block of [`FarHead::mark_hits`].
const LANES: usize = super::cull::WIDE_LANES;

/// A block's mask with every lane in the cap.
const FULL: u32 = (1 << LANES) - 1;

/// P's constants rounded to `f32` for the wide lanes, with the thresholds beyond which an
/// `f32` value decides what the `f64` test would ([`SINGLE_LANE_MARGIN`]).
#[derive(Debug, Clone, Copy)]
struct Single {
    p: SingleP,
    g: [f32; 6],
    /// A corner value at most this: the `f64` corner is within R, a hit.
    hit_below: f32,
    /// A tangent-plane bound above this: the `f64` bound clears R², a miss.
    miss_above: f32,
    /// An axis cosine above this: in `f64` too −ω is not near P's directions.
    side_at: f32,
}

/// One lane's `f32` values: the least corner value, the tangent-plane bound, and the
/// cosine between ω and P's cone axis.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SingleLane {
    corner_min: f32,
    lower_bound: f32,
    cos_axis: f32,
}

impl Single {
    /// [`Quadratic::along`], `corner_min` and `lower_bound` in `f32` for unit `w`, in
    /// the AVX2 lanes' order of operations.
    #[inline(always)]
    fn lane(&self, w: [f32; 3]) -> SingleLane {
        let [cos_axis, a0, au, av] = self.p.dots(w);
        let g = &self.g;
        let c = g[0] - a0 * a0;
        let bu = g[1] - a0 * au;
        let bv = g[2] - a0 * av;
        let quu = (g[3] - au * au).max(0.0);
        let quv = g[4] - au * av;
        let qvv = (g[5] - av * av).max(0.0);
        let f10 = c + 2.0 * bu + quu;
        let f01 = c + 2.0 * bv + qvv;
        let f11 = f10 + 2.0 * (bv + quv) + qvv;
        let down = |x: f32| 2.0 * x.min(0.0);
        let up = |x: f32| 2.0 * x.max(0.0);
        let at00 = c + down(bu) + down(bv);
        let at10 = f10 - up(bu + quu) + down(bv + quv);
        let at01 = f01 + down(bu + quv) - up(bv + qvv);
        let at11 = f11 - up(bu + quu + quv) - up(bv + quv + qvv);
        SingleLane { corner_min: c.min(f10).min(f01).min(f11), lower_bound: at00.max(at10).max(at01).max(at11), cos_axis }
    }
}

impl FarHead {
    /// P's constants in `f32` and the thresholds of the wide lanes.
    fn single(&self) -> Single {
        let AxisGram { y0, u, v, g } = self.gram;
        let p = SingleP::new(y0, u, v, self.axis);
        let margin = SINGLE_LANE_MARGIN * p.scale * p.scale;
        Single {
            p,
            g: g.map(|x| x as f32),
            hit_below: (self.r2 - margin) as f32,
            miss_above: (self.r2 * (1.0 + LANE_BOUND_RELATIVE) + margin) as f32,
            side_at: (-self.cos_limit + SINGLE_COS_MARGIN) as f32,
        }
    }

    /// The `f64` test of one orientation of a cap, as the lanes would decide it with
    /// nothing decided before: where −ω may be near P's directions the whole test
    /// ([`FarHead::hits_given`]), elsewhere whether the distance reaches R² (the corners,
    /// the edges and the interior).
    #[inline(never)]
    fn exact_lane(&self, w: DVec3) -> bool {
        let dot = |p: DVec3| p.x * w.x + p.y * w.y + p.z * w.z;
        if dot(self.axis) <= -self.cos_limit {
            return self.hits_given(w, w.dot(self.axis));
        }
        let AxisGram { y0, u, v, g } = &self.gram;
        Quadratic::along(g, dot(*y0), dot(*u), dot(*v)).reaches(self.r2)
    }

    /// Sets in `bits` the orientations of `cap` in which the head reaches P, and returns
    /// how many were tested and how many hit: the bits of [`FarHead::hits`].
    ///
    /// Eight orientations at a time in `f32`, where a corner within R is a hit and a
    /// tangent plane that clears R² is a miss (f lies above its tangent plane at each
    /// corner, being convex); an `f32` value decides only when it clears its threshold
    /// by [`SINGLE_LANE_MARGIN`], more than its rounding, and every other lane (the
    /// cap's rim, and the rare lanes where the side must be found) goes to the `f64`
    /// test. So the bits are those of the `f64` test whatever the `f32` arithmetic:
    /// hand-written AVX2 (and BMI2 for the bits) where the CPU has it, the plain lanes
    /// elsewhere.
    ///
    /// The cap's length is found on the way (a block's lanes below the cut are not in
    /// it, and the first block not wholly in it is the last): its blocks are read once.
    pub fn mark_hits(&self, cap: &WideRun<'_>, bits: &mut [u64]) -> (u64, u64) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            if has!("avx2") && has!("bmi2") && has!("popcnt") {
                // SAFETY: the CPU has AVX2, BMI2 and POPCNT, checked just above.
                return unsafe { self.mark_hits_avx2(cap, bits) };
            }
        }
        self.mark_hits_lanes(cap, bits)
    }

    /// [`FarHead::mark_hits`] in plain lanes (any CPU).
    fn mark_hits_lanes(&self, cap: &WideRun<'_>, bits: &mut [u64]) -> (u64, u64) {
        let s = self.single();
        let (mut tests, mut hits) = (0u64, 0u64);
        for (j, block) in cap.blocks.iter().enumerate() {
            let valid = cap.lanes(block);
            if valid == 0 {
                break;
            }
            let (mut hit, mut miss, mut side) = (0u32, 0u32, 0u32);
            for l in 0..LANES {
                let lane = s.lane([block.x[l], block.y[l], block.z[l]]);
                hit |= u32::from(lane.corner_min <= s.hit_below) << l;
                miss |= u32::from(lane.lower_bound > s.miss_above) << l;
                side |= u32::from(lane.cos_axis <= s.side_at) << l;
            }
            tests += valid.count_ones() as u64;
            let found = self.settle(block, cap, valid, hit, miss, side);
            if found != 0 {
                cap.set_lanes_plain(j, found, bits);
            }
            hits += u64::from(found.count_ones());
            if valid != FULL {
                break;
            }
        }
        (tests, hits)
    }

    /// [`FarHead::mark_hits_lanes`] written in AVX2 intrinsics, eight `f32` lanes to a
    /// register.
    ///
    /// # Safety
    ///
    /// The CPU must have AVX2, BMI2 and POPCNT (every CPU with AVX2 has POPCNT).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi2,popcnt")]
    unsafe fn mark_hits_avx2(&self, cap: &WideRun<'_>, bits: &mut [u64]) -> (u64, u64) {
        use std::arch::x86_64::*;
        let s = self.single();
        let set = |x: f32| _mm256_set1_ps(x);
        let splat = |p: [f32; 3]| (set(p[0]), set(p[1]), set(p[2]));
        let (axis, y0, u, v) = (splat(s.p.axis), splat(s.p.y0), splat(s.p.u), splat(s.p.v));
        let g = s.g.map(set);
        let (hit_below, miss_above, side_at, limit) = (set(s.hit_below), set(s.miss_above), set(s.side_at), set(cap.limit));
        let (zero, two) = (_mm256_setzero_ps(), set(2.0));
        let (add, sub, mul) = (|a, b| _mm256_add_ps(a, b), |a, b| _mm256_sub_ps(a, b), |a, b| _mm256_mul_ps(a, b));
        let (min, max) = (|a, b| _mm256_min_ps(a, b), |a, b| _mm256_max_ps(a, b));
        let (down, up) = (|x| mul(two, min(x, zero)), |x| mul(two, max(x, zero)));
        let mask = |x| _mm256_movemask_ps(x) as u32;
        let (mut tests, mut hits) = (0u64, 0u64);
        for (j, block) in cap.blocks.iter().enumerate() {
            // SAFETY: each array of the block holds LANES = 8 f32s.
            let (cos, wx, wy, wz) = unsafe {
                (_mm256_loadu_ps(block.cos.as_ptr()), _mm256_loadu_ps(block.x.as_ptr()), _mm256_loadu_ps(block.y.as_ptr()), _mm256_loadu_ps(block.z.as_ptr()))
            };
            let valid = mask(_mm256_cmp_ps::<_CMP_GE_OQ>(cos, limit));
            if valid == 0 {
                break;
            }
            let dot = |(px, py, pz): (__m256, __m256, __m256)| add(add(mul(px, wx), mul(py, wy)), mul(pz, wz));
            let (a0, au, av) = (dot(y0), dot(u), dot(v));
            let c = sub(g[0], mul(a0, a0));
            let bu = sub(g[1], mul(a0, au));
            let bv = sub(g[2], mul(a0, av));
            let quu = max(sub(g[3], mul(au, au)), zero);
            let quv = sub(g[4], mul(au, av));
            let qvv = max(sub(g[5], mul(av, av)), zero);
            let f10 = add(add(c, mul(two, bu)), quu);
            let f01 = add(add(c, mul(two, bv)), qvv);
            let f11 = add(add(f10, mul(two, add(bv, quv))), qvv);
            let corner_min = min(min(min(c, f10), f01), f11);
            let hit = mask(_mm256_cmp_ps::<_CMP_LE_OQ>(corner_min, hit_below));
            let side = mask(_mm256_cmp_ps::<_CMP_LE_OQ>(dot(axis), side_at));
            // The tangent planes, for a block the corners leave open (the cap's rim).
            let mut miss = 0;
            if (hit | side) & valid != valid {
                let at00 = add(add(c, down(bu)), down(bv));
                let at10 = add(sub(f10, up(add(bu, quu))), down(add(bv, quv)));
                let at01 = sub(add(f01, down(add(bu, quv))), up(add(bv, qvv)));
                let at11 = sub(sub(f11, up(add(add(bu, quu), quv))), up(add(add(bv, quv), qvv)));
                miss = mask(_mm256_cmp_ps::<_CMP_GT_OQ>(max(max(max(at00, at10), at01), at11), miss_above));
            }
            tests += valid.count_ones() as u64;
            // Most lanes of a block that hits at all hit, in no pattern a loop over the
            // hits could be predicted by: a deposit per word; a block with no hit (a third
            // of them, at the cap's rim) sets none.
            let found = self.settle(block, cap, valid, hit, miss, side);
            if found != 0 {
                // SAFETY: this function runs only where the CPU has BMI2 and POPCNT.
                unsafe { cap.set_lanes_bmi2(j, found, bits) };
            }
            hits += u64::from(found.count_ones());
            if valid != FULL {
                break;
            }
        }
        (tests, hits)
    }

    /// Decides the lanes of `block` the `f32` masks leave open with the `f64` test; the
    /// hits, bit l for lane l. `hit` and `miss` decide a lane only where `side` does not
    /// hold.
    #[inline(always)]
    fn settle(&self, block: &WideBlock, cap: &WideRun<'_>, valid: u32, hit: u32, miss: u32, side: u32) -> u32 {
        let sure = (hit | miss) & !side & valid;
        let mut hit_mask = hit & sure;
        let mut open = valid & !sure;
        while open != 0 {
            let l = open.trailing_zeros() as usize;
            hit_mask |= u32::from(self.exact_lane(cap.exact(block, l))) << l;
            open &= open - 1;
        }
        hit_mask
    }
}

/// f(s, t) = c + 2 bu s + 2 bv t + quu s² + 2 quv s t + qvv t², convex, on [0, 1]².
#[derive(Clone, Copy)]
struct Quadratic {
    c: f64,
    bu: f64,
    bv: f64,
    quu: f64,
    quv: f64,
    qvv: f64,
}

impl Quadratic {
    /// The squared distance from an axis of P = {y0 + s·u + t·v}, from P's Gram products
    /// `g` (y0·y0, y0·u, y0·v, u·u, u·v, v·v) and the axial coordinates of y0, u and v.
    #[inline(always)]
    fn along(g: &[f64; 6], a0: f64, au: f64, av: f64) -> Quadratic {
        Quadratic {
            c: g[0] - a0 * a0,
            bu: g[1] - a0 * au,
            bv: g[2] - a0 * av,
            quu: (g[3] - au * au).max(0.0),
            quv: g[4] - au * av,
            qvv: (g[5] - av * av).max(0.0),
        }
    }

    /// f at the corners (0, 0), (1, 0), (0, 1), (1, 1), with the arithmetic of
    /// [`Quadratic::reaches`].
    #[inline(always)]
    fn corners(&self) -> [f64; 4] {
        let Quadratic { c, bu, bv, quu, quv, qvv } = *self;
        let f10 = c + 2.0 * bu + quu;
        let f01 = c + 2.0 * bv + qvv;
        let f11 = f10 + 2.0 * (bv + quv) + qvv;
        [c, f10, f01, f11]
    }

    /// The least of f at the corners: at most `r2` makes [`Quadratic::reaches`] true.
    #[cfg(test)]
    fn corner_min(&self) -> f64 {
        let [f00, f10, f01, f11] = self.corners();
        f00.min(f10).min(f01).min(f11)
    }

    /// A lower bound of f over the square: f is convex, so it lies above its tangent
    /// plane at each corner, whose least value over the square is the corner's value
    /// plus the downhill parts of its gradient (∇f/2 = (bu + quu s + quv t,
    /// bv + quv s + qvv t)).
    #[inline(always)]
    fn lower_bound(&self) -> f64 {
        let Quadratic { bu, bv, quu, quv, qvv, .. } = *self;
        let [f00, f10, f01, f11] = self.corners();
        let down = |g: f64| 2.0 * g.min(0.0);
        let up = |g: f64| 2.0 * g.max(0.0);
        let at00 = f00 + down(bu) + down(bv);
        let at10 = f10 - up(bu + quu) + down(bv + quv);
        let at01 = f01 + down(bu + quv) - up(bv + qvv);
        let at11 = f11 - up(bu + quu + quv) - up(bv + quv + qvv);
        at00.max(at10).max(at01).max(at11)
    }

    /// Whether the unconstrained minimiser is a proper point inside the square; its
    /// numerators and the determinant.
    #[inline]
    fn interior(&self) -> (bool, f64, f64, f64) {
        let det = self.quu * self.qvv - self.quv * self.quv;
        let ns = self.quv * self.bv - self.qvv * self.bu;
        let nt = self.quv * self.bu - self.quu * self.bv;
        let inside = det > SINGULAR_RELATIVE * (self.quu * self.qvv).max(f64::MIN_POSITIVE) && ns >= 0.0 && ns <= det && nt >= 0.0 && nt <= det;
        (inside, ns, nt, det)
    }

    /// Whether min f ≤ `r2`, without divisions: the interior minimiser (where f is 0),
    /// a corner, or an edge's interior critical point x = −b/q, where the minimum is
    /// c − b²/q.
    #[inline]
    fn reaches(&self, r2: f64) -> bool {
        let Quadratic { c, bu, bv, quu, quv, qvv } = *self;
        let [_, f10, f01, f11] = self.corners();
        // An edge c + 2 b x + q x² over [0, 1] has an interior minimum ≤ r2 iff
        // 0 < −b < q and (c − r2) q ≤ b².
        let edge = |c: f64, b: f64, q: f64| (-b > 0.0) & (-b < q) & ((c - r2) * q <= b * b);
        (c.min(f10).min(f01).min(f11) <= r2)
            | edge(c, bu, quu)
            | edge(f01, bu + quv, quu)
            | edge(c, bv, qvv)
            | edge(f10, bv + quv, qvv)
            | self.interior().0
    }

    /// The minimum over the square and a point attaining it.
    fn minimum(&self) -> (f64, f64, f64) {
        let Quadratic { c, bu, bv, quu, quv, qvv } = *self;
        let (inside, ns, nt, det) = self.interior();
        if inside {
            return (0.0, ns / det, nt / det);
        }
        // The four edges: t = 0, t = 1 (over s) and s = 0, s = 1 (over t).
        let edge = |c: f64, b: f64, q: f64| -> (f64, f64) {
            let x = if q > 0.0 { (-b / q).clamp(0.0, 1.0) } else if b < 0.0 { 1.0 } else { 0.0 };
            (c + x * (2.0 * b + q * x), x)
        };
        let (f0, s0) = edge(c, bu, quu);
        let (f1, s1) = edge(c + 2.0 * bv + qvv, bu + quv, quu);
        let (f2, t2) = edge(c, bv, qvv);
        let (f3, t3) = edge(c + 2.0 * bu + quu, bv + quv, qvv);
        let mut best = (f0, s0, 0.0);
        for cand in [(f1, s1, 1.0), (f2, 0.0, t2), (f3, 1.0, t3)] {
            if cand.0 < best.0 {
                best = cand;
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::Lcg;
    use crate::geom::{collides_swept_nozzle_segment, distance_segment_segment, DirFrame, DirectionCone};
    use crate::printer::Printer;

    /// Agreement with the polygon kernel wherever the test applies, on random pairs at
    /// the distances of a model's far pairs, and on parallel and collinear pairs.
    #[test]
    fn agrees_with_the_exact_kernel_where_it_applies() {
        let shape = NozzleShape::planning(&Printer::default().nozzle);
        let dirs = Printer::default().orientations();
        let frames: Vec<DirFrame> = dirs.dirs().iter().map(|w| DirFrame::new(*w)).collect();
        let mut rng = Lcg::new(23);
        let mut rnd = |lo: f64, hi: f64| rng.range(lo, hi);
        let (mut applied, mut hits) = (0, 0);
        for case in 0..3000 {
            let a0 = DVec3::new(rnd(-5.0, 5.0), rnd(-5.0, 5.0), rnd(-5.0, 5.0));
            let a1 = a0 + DVec3::new(rnd(-8.0, 8.0), rnd(-8.0, 8.0), rnd(-8.0, 8.0));
            let b0 = DVec3::new(rnd(-60.0, 60.0), rnd(-60.0, 60.0), rnd(-10.0, 80.0));
            let b1 = match case % 5 {
                0 => b0 + (a1 - a0) * rnd(-1.5, 1.5),                        // parallel
                1 => b0 + DVec3::Z * rnd(1.0, 10.0),                         // vertical
                2 => b0 + DVec3::new(rnd(-9.0, 9.0), rnd(-9.0, 9.0), 0.0), // horizontal
                _ => b0 + DVec3::new(rnd(-9.0, 9.0), rnd(-9.0, 9.0), rnd(-9.0, 9.0)),
            };
            let corners = [b0 - a0, b1 - a0, b1 - a1, b0 - a1];
            let d_min = distance_segment_segment(a0, a1, b0, b1);
            let d_max = corners.iter().map(|c| c.length()).fold(0.0, f64::max);
            let cone = DirectionCone::of_points(&corners);
            let Some(far) = FarHead::new(&shape, &corners, &cone, d_min, d_max) else { continue };
            applied += 1;
            for f in &frames {
                let exact = collides_swept_nozzle_segment(&shape, f, a0, a1, b0, b1);
                hits += exact as usize;
                assert_eq!(far.hits(f.w), exact, "a {a0}..{a1} b {b0}..{b1} w {}", f.w);
            }
        }
        assert!(applied > 1500, "applied {applied}");
        assert!(hits > 10_000, "hits {hits}");
    }

    /// The head alone against near pairs (P partly below the head's bottom), against the
    /// polygon kernel's head part.
    #[test]
    fn within_above_is_the_head_part_of_the_exact_kernel() {
        use crate::geom::collides_swept_nozzle_segment_parts;
        let shape = NozzleShape::planning(&Printer::default().nozzle);
        let frames: Vec<DirFrame> = Printer::default().orientations().dirs().iter().map(|w| DirFrame::new(*w)).collect();
        let s = KERNEL_SLACK_MM;
        let r2 = (shape.head_radius + s).powi(2);
        let mut rng = Lcg::new(29);
        let mut rnd = |lo: f64, hi: f64| rng.range(lo, hi);
        let (mut hits, mut misses) = (0, 0);
        for case in 0..4000 {
            let a0 = DVec3::new(rnd(-3.0, 3.0), rnd(-3.0, 3.0), rnd(-3.0, 3.0));
            let a1 = a0 + DVec3::new(rnd(-8.0, 8.0), rnd(-8.0, 8.0), rnd(-8.0, 8.0));
            let b0 = DVec3::new(rnd(-12.0, 12.0), rnd(-12.0, 12.0), rnd(5.0, 30.0));
            let b1 = if case % 4 == 0 { b0 + (a1 - a0) * rnd(-1.5, 1.5) } else { b0 + DVec3::new(rnd(-9.0, 9.0), rnd(-9.0, 9.0), rnd(-9.0, 9.0)) };
            let corners = [b0 - a0, b1 - a0, b1 - a1, b0 - a1];
            let gram = AxisGram::new(&corners);
            for f in &frames {
                // The kernel's parts are separate only where the other part misses (its
                // quick accept takes a corner inside either part).
                if collides_swept_nozzle_segment_parts(&shape, f, (a0, a1), (b0, b1), true, false) {
                    continue;
                }
                let exact = collides_swept_nozzle_segment_parts(&shape, f, (a0, a1), (b0, b1), false, true);
                assert_eq!(gram.along(f.w).within_above(r2, shape.head_start - s), exact, "a {a0}..{a1} b {b0}..{b1} w {}", f.w);
                if exact {
                    hits += 1;
                } else {
                    misses += 1;
                }
            }
        }
        assert!(hits > 8_000 && misses > 100_000, "{hits} {misses}");
    }

    /// The lanes (AVX2 where the CPU has it) mark exactly what the scalar test says, and
    /// the build without AVX2 marks the same.
    #[test]
    fn lanes_mark_what_hits_says_with_and_without_avx2() {
        use crate::geom::DirIndex;
        let shape = NozzleShape::planning(&Printer::default().nozzle);
        let dirs = Printer::default().orientations();
        let index = DirIndex::new(dirs.dirs(), 16);
        let words = dirs.len().div_ceil(64);
        let mut rng = Lcg::new(37);
        let mut rnd = |lo: f64, hi: f64| rng.range(lo, hi);
        let (mut pairs, mut marked, mut wide) = (0, 0, 0);
        while pairs < 1200 {
            // Every third pair of long edges, whose caps pass 90° and so hold orientations
            // whose side must be found.
            let long = if pairs % 3 == 0 { 6.0 } else { 1.0 };
            let a0 = DVec3::new(rnd(-5.0, 5.0), rnd(-5.0, 5.0), rnd(-5.0, 5.0));
            let a1 = a0 + DVec3::new(rnd(-8.0, 8.0), rnd(-8.0, 8.0), rnd(-8.0, 8.0)) * long;
            let b0 = DVec3::new(rnd(-50.0, 50.0), rnd(-50.0, 50.0), rnd(-40.0, 60.0));
            let b1 = b0 + DVec3::new(rnd(-9.0, 9.0), rnd(-9.0, 9.0), rnd(-9.0, 9.0)) * long;
            let corners = [b0 - a0, b1 - a0, b1 - a1, b0 - a1];
            let cone = DirectionCone::of_points(&corners);
            let d_max = corners.iter().map(|c| c.length()).fold(0.0, f64::max);
            let Some(far) = FarHead::new(&shape, &corners, &cone, distance_segment_segment(a0, a1, b0, b1), d_max) else { continue };
            pairs += 1;
            let (axis, c, s) = far.cap();
            wide += (c < 0.0) as usize;
            let cap = index.wide_run(axis, c, s);
            let (mut fast, mut plain) = (vec![0u64; words], vec![0u64; words]);
            let (tests, _) = far.mark_hits(&cap, &mut fast);
            let (plain_tests, _) = far.mark_hits_lanes(&cap, &mut plain);
            assert_eq!(fast, plain);
            // Both stop where the cap ends, counted in the blocks of four as well.
            let len = index.cap(axis, c, s).len as u64;
            assert_eq!((tests, plain_tests, cap.len() as u64), (len, len, len));
            for (k, w) in dirs.dirs().iter().enumerate() {
                assert_eq!(fast[k / 64] >> (k % 64) & 1 == 1, far.hits(*w), "orientation {k}");
            }
            marked += fast.iter().map(|w| w.count_ones()).sum::<u32>();
        }
        assert!(marked > 2_000 && wide > 20, "{marked} marked, {wide} caps past 90°");
    }

    /// The wide lanes' `f32` corner values and tangent-plane bounds lie within a tenth
    /// of [`SINGLE_LANE_MARGIN`] of the `f64` ones, on pairs from the head's rim to its
    /// top and on long edges, so an `f32` value that clears its threshold by the margin
    /// decides as the `f64` one would; and the margin leaves few more lanes to the `f64`
    /// test than the `f64` bounds leave open.
    #[test]
    fn single_lanes_stay_within_their_margin() {
        let shape = NozzleShape::planning(&Printer::default().nozzle);
        let dirs = Printer::default().orientations();
        let mut rng = Lcg::new(53);
        let mut rnd = |lo: f64, hi: f64| rng.range(lo, hi);
        let (mut pairs, mut lanes, mut open, mut open_f64, mut worst) = (0, 0, 0, 0, 0.0f64);
        while pairs < 2000 {
            let long = if pairs % 4 == 0 { 5.0 } else { 1.0 };
            let a0 = DVec3::new(rnd(-5.0, 5.0), rnd(-5.0, 5.0), rnd(-5.0, 5.0));
            let a1 = a0 + DVec3::new(rnd(-4.0, 4.0), rnd(-4.0, 4.0), rnd(-4.0, 4.0)) * long;
            let b0 = DVec3::new(rnd(-120.0, 120.0), rnd(-120.0, 120.0), rnd(-20.0, 160.0));
            let b1 = b0 + DVec3::new(rnd(-4.0, 4.0), rnd(-4.0, 4.0), rnd(-4.0, 4.0)) * long;
            let corners = [b0 - a0, b1 - a0, b1 - a1, b0 - a1];
            let cone = DirectionCone::of_points(&corners);
            let d_max = corners.iter().map(|c| c.length()).fold(0.0, f64::max);
            let Some(far) = FarHead::new(&shape, &corners, &cone, distance_segment_segment(a0, a1, b0, b1), d_max) else { continue };
            pairs += 1;
            let single = far.single();
            let margin = SINGLE_LANE_MARGIN * single.p.scale * single.p.scale;
            for w in dirs.dirs() {
                let q = far.gram.along(*w).q;
                let lane = single.lane([w.x as f32, w.y as f32, w.z as f32]);
                let err = (lane.corner_min as f64 - q.corner_min()).abs().max((lane.lower_bound as f64 - q.lower_bound()).abs());
                worst = worst.max(err / margin);
                assert!((lane.cos_axis as f64 - w.dot(far.axis)).abs() < SINGLE_COS_MARGIN / 10.0);
                if w.dot(far.axis) >= far.cos_limit {
                    lanes += 1;
                    open += usize::from(lane.corner_min > single.hit_below && lane.lower_bound <= single.miss_above);
                    open_f64 += usize::from(q.corner_min() > far.r2 && q.lower_bound() <= far.r2 * (1.0 + LANE_BOUND_RELATIVE));
                }
            }
        }
        assert!(worst < 0.1, "f32 error {worst} of the margin");
        // Lanes the f64 corners and tangent planes leave open are left in f32 too; the
        // margin adds few to them.
        assert!(open <= open_f64 + lanes / 200, "{open} of {lanes} lanes in caps left open in f32, {open_f64} in f64");
    }

    /// The lanes' shortcuts: the corners' least value is at least the minimum over the
    /// square, the tangent-plane bound at most it, and between them they decide most
    /// orientations (so the exact test runs for few).
    #[test]
    fn corner_and_tangent_bounds_enclose_the_minimum() {
        let dirs = Printer::default().orientations();
        let mut rng = Lcg::new(43);
        let mut rnd = |lo: f64, hi: f64| rng.range(lo, hi);
        let r2 = 15.1f64 * 15.1;
        let (mut decided, mut all) = (0, 0);
        for _ in 0..300 {
            let a0 = DVec3::new(rnd(-5.0, 5.0), rnd(-5.0, 5.0), rnd(-5.0, 5.0));
            let a1 = a0 + DVec3::new(rnd(-8.0, 8.0), rnd(-8.0, 8.0), rnd(-8.0, 8.0));
            let b0 = DVec3::new(rnd(-50.0, 50.0), rnd(-50.0, 50.0), rnd(0.0, 70.0));
            let b1 = b0 + DVec3::new(rnd(-9.0, 9.0), rnd(-9.0, 9.0), rnd(-9.0, 9.0));
            let gram = AxisGram::new(&[b0 - a0, b1 - a0, b1 - a1, b0 - a1]);
            for w in dirs.dirs() {
                let q = gram.along(*w).q;
                let (min, _, _) = q.minimum();
                let slack = 1e-9 * min.abs().max(1.0);
                assert!(q.lower_bound() <= min + slack && q.corner_min() >= min - slack, "{} {} {}", q.lower_bound(), min, q.corner_min());
                assert!(q.corner_min() > r2 || q.reaches(r2));
                decided += (q.corner_min() <= r2 || q.lower_bound() > r2 * (1.0 + LANE_BOUND_RELATIVE)) as usize;
                all += 1;
            }
        }
        assert!(decided * 10 > all * 9, "{decided} of {all}");
    }

    #[test]
    fn refuses_pairs_the_cone_or_the_head_rim_could_reach() {
        let shape = NozzleShape::planning(&Printer::default().nozzle);
        let c = |y: DVec3| [y, y + DVec3::X, y + DVec3::X, y];
        let far = |y: DVec3, d_min: f64, d_max: f64| FarHead::new(&shape, &c(y), &DirectionCone::of_points(&c(y)), d_min, d_max);
        // 18 mm away: past the cone, but the head's bottom rim reaches 21.2 mm.
        assert!(far(DVec3::new(0.0, 0.0, 18.0), 18.0, 18.1).is_none());
        assert!(far(DVec3::new(0.0, 0.0, 30.0), 30.0, 30.1).is_some());
        // Beyond the head's top.
        assert!(far(DVec3::new(0.0, 0.0, 30.0), 30.0, 170.0).is_none());
    }

    #[test]
    fn a_segment_straight_above_hits_and_one_below_does_not() {
        let shape = NozzleShape::planning(&Printer::default().nozzle);
        let (a0, a1) = (DVec3::ZERO, DVec3::X);
        let (b0, b1) = (DVec3::new(-5.0, 0.0, 40.0), DVec3::new(5.0, 0.0, 40.0));
        let corners = |b0: DVec3, b1: DVec3| [b0 - a0, b1 - a0, b1 - a1, b0 - a1];
        let far = |b0: DVec3, b1: DVec3| FarHead::new(&shape, &corners(b0, b1), &DirectionCone::of_points(&corners(b0, b1)), 39.0, 41.0).unwrap();
        assert!(far(b0, b1).hits(DVec3::Z));
        assert!(!far(b0, b1).hits(DVec3::X));
        let below = far(-b0, -b1);
        assert!(!below.hits(DVec3::Z));
    }
}
