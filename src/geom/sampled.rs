//! The paper's sampled test (`--method sampled`) made fast without changing its answer:
//! the tip fixed at samples along edge A, the nozzle against segment B, per orientation
//! the same bit as [`super::collides_nozzle_segment`] at some sample. Knows no meshes or
//! graphs; the exact (swept) test is elsewhere.
//!
//! # Method
//! Per tip t, with y(u) = p + u·d (p = b0 − t, d = b1 − b0, u ∈ [0, 1]) and, for an
//! orientation ω, z(u) = y(u)·ω and r(u)² = |y(u)|² − z(u)²:
//!
//! * **Distance.** A tip farther from B than the nozzle reaches, or with B wholly closer
//!   than the head's bottom and farther than the cone's rim, tests nothing.
//! * **Angle.** Every point of the nozzle at least ρ from the tip lies within an angle
//!   θ(ρ) of ω (the cone within its half-angle, the head within atan(R / z) for the
//!   smallest axial z the distance allows), so only the orientations within θ(d_min) +
//!   the half-angle of B's cone of directions from the tip can collide: a prefix of a
//!   [`DirIndex`] cell, four orientations at a time.
//! * **Closed forms in lanes.** The head is a slab of z and a radius: the least r² over
//!   the u-interval inside the slab, a 1-D quadratic. The cone is `z ≥ cos α·|y|` below
//!   its length and outside the clearance ball: g(u) = z(u) − cos α·|y(u)| is concave,
//!   so its maximum over each of the (at most two) u-intervals outside the ball is at the
//!   clamped stationary point or an end. Each part is decided twice, on the nozzle grown
//!   by [`SAMPLED_BAND_MM`] (a miss there is a miss of the polygon kernel, whose closed
//!   sets and slack lie inside it) and shrunk by it (a hit there is a hit of the kernel).
//!   Only orientations between the two, grazing B within the band, run the polygon
//!   kernel itself, so the graph is bit for bit the one the kernel gives at every
//!   sample (the tests compare them).
//!
//! The lanes use no fused multiply-add and are compiled with and without AVX2
//! ([`super::simd::avx2_dispatch`]); either way the undecided band goes to the kernel,
//! so the result does not depend on the CPU.

use glam::DVec3;

use super::{collides_nozzle_segment, CapSlice, DirFrame, DirIndex, DirectionCone, NozzleShape};
use crate::tolerance::SAMPLED_BAND_MM;

/// Lanes per block of the index.
const LANES: usize = super::cull::INDEX_LANES;

/// The nozzle's bounds for the sampled test, computed once per graph.
#[derive(Debug, Clone, Copy)]
pub struct SampledNozzle {
    shape: NozzleShape,
    /// cos α.
    k: f64,
    /// Cone length grown and shrunk by the band.
    cone_out: f64,
    cone_in: f64,
    /// Head slab grown (`_out`) and shrunk (`_in`) by the band, and (R ± band)².
    head_out: (f64, f64, f64),
    head_in: (f64, f64, f64),
    /// Clearance² less and plus the band.
    ball_out: f64,
    ball_in: f64,
    /// Farthest distance of a point of the grown cone, and of the grown head, from the tip.
    cone_reach: f64,
    head_reach: f64,
    /// R + band.
    radius_out: f64,
}

/// What [`SampledNozzle::mark_hits`] did: orientations tested in lanes, polygon kernel
/// calls for the undecided ones, and whether any orientation collides.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SampledCount {
    /// Orientation tests in lanes (per tip, the orientations of its cap).
    pub tests: u64,
    /// Polygon kernel calls (orientations within the band of the nozzle's surface).
    pub kernels: u64,
    /// Whether some orientation collides.
    pub any: bool,
}

impl SampledNozzle {
    /// The bounds of `shape` (the nozzle the graph plans with).
    pub fn new(shape: &NozzleShape) -> SampledNozzle {
        let b = SAMPLED_BAND_MM;
        let k = shape.cos_a;
        let head_out = (shape.head_start - b, shape.head_end + b, (shape.head_radius + b).powi(2));
        let r_in = (shape.head_radius - b).max(0.0);
        let head_in = (shape.head_start + b, shape.head_end - b, r_in * r_in);
        let cone_reach = (shape.cone_len + 2.0 * b) / k + b;
        let head_reach = ((shape.head_end + b).powi(2) + (shape.head_radius + b).powi(2)).sqrt() + b;
        SampledNozzle {
            shape: *shape,
            k,
            cone_out: shape.cone_len + b,
            cone_in: shape.cone_len - b,
            head_out,
            head_in,
            ball_out: shape.clearance * shape.clearance - b,
            ball_in: shape.clearance * shape.clearance + b,
            cone_reach,
            head_reach,
            radius_out: shape.head_radius + b,
        }
    }

    /// Sets in `bits` every orientation of D (`frames`, indexed by `index`) in which the
    /// nozzle with its tip at one of `samples` (at least 2) evenly spaced points of
    /// A = `a` collides with segment B = `b`, as [`collides_nozzle_segment`] decides it.
    pub fn mark_hits(&self, index: &DirIndex, frames: &[DirFrame], a: (DVec3, DVec3), samples: usize, b: (DVec3, DVec3), bits: &mut [u64]) -> SampledCount {
        let m = samples.max(2);
        let (a0, a1) = a;
        let mut count = SampledCount::default();
        for i in 0..m {
            // The same tip positions as the straightforward loop over samples.
            let tip = a0 + (a1 - a0) * (i as f64 / (m - 1) as f64);
            let Some(lanes) = TipLanes::new(self, tip, b) else { continue };
            let cap = match lanes.cap {
                Some((axis, cos, sin)) => index.cap(axis, cos, sin),
                None => index.cap(DVec3::Z, -2.0, 0.0),
            };
            count.tests += cap.len as u64;
            count.kernels += lanes.mark(&cap, frames, bits);
        }
        count.any = bits.iter().any(|w| *w != 0);
        count
    }
}

/// One tip against B: the scalars every orientation's test shares.
struct TipLanes<'a> {
    noz: &'a SampledNozzle,
    tip: DVec3,
    b: (DVec3, DVec3),
    p: DVec3,
    d: DVec3,
    pp: f64,
    pd: f64,
    dd: f64,
    nd: f64,
    /// u of the point of B's line nearest the tip, and that line's distance from the tip.
    foot: f64,
    h: f64,
    /// The u-intervals outside the grown / shrunk clearance ball: [0, c0] ∪ [c1, 1]
    /// when the line meets the ball, else all of [0, 1] (c0 = 2, c1 = −1).
    ball_out: (f64, f64),
    ball_in: (f64, f64),
    head: bool,
    cone: bool,
    /// The cap outside which nothing collides (axis, cos, sin); `None`: every orientation.
    cap: Option<(DVec3, f64, f64)>,
}

impl<'a> TipLanes<'a> {
    /// `None` when no orientation can collide (B out of the nozzle's reach from `tip`).
    fn new(noz: &'a SampledNozzle, tip: DVec3, b: (DVec3, DVec3)) -> Option<TipLanes<'a>> {
        let band = SAMPLED_BAND_MM;
        let p = b.0 - tip;
        let d = b.1 - b.0;
        let pp = p.dot(p);
        let pd = p.dot(d);
        let dd = d.dot(d).max(1e-18);
        let uc = (-pd / dd).clamp(0.0, 1.0);
        let dmin = (pp + 2.0 * uc * pd + uc * uc * dd).max(0.0).sqrt();
        let dmax2 = pp.max((p + d).length_squared());
        let dmax = dmax2.sqrt();
        let head = dmin <= noz.head_reach && dmax >= noz.head_out.0 - band;
        let cone = dmin <= noz.cone_reach && dmax2 >= noz.ball_out - band;
        if !head && !cone {
            return None;
        }
        let nd = dd.sqrt();
        let foot = -pd / dd;
        let h = (pp - pd * pd / dd).max(0.0).sqrt();
        let ball = |cc: f64| {
            let disc = pd * pd - dd * (pp - cc);
            if disc > 0.0 {
                let sq = disc.sqrt();
                ((-pd - sq) / dd, (-pd + sq) / dd)
            } else {
                (2.0, -1.0)
            }
        };
        // θ(d_min) as (cos, sin): the larger of the parts that can reach.
        let mut reach: Option<(f64, f64)> = Some((1.0, 0.0));
        let mut widen = |c: Option<(f64, f64)>| {
            reach = match (reach, c) {
                (Some(r), Some(c)) => Some(if c.0 < r.0 { c } else { r }),
                _ => None,
            }
        };
        if head {
            let r = noz.radius_out;
            let z = noz.head_out.0.max((dmin * dmin - r * r).max(0.0).sqrt()) - band;
            widen((z > 1e-9).then(|| {
                let l = (z * z + r * r).sqrt();
                (z / l, r / l)
            }));
        }
        if cone {
            let rho = dmin.max(noz.ball_out.max(0.0).sqrt());
            let cos = noz.k - band / rho.max(1e-300) - band;
            widen((rho >= 1e-3 && cos > 0.0).then(|| (cos, (1.0 - cos * cos).max(0.0).sqrt())));
        }
        let cap = reach.and_then(|(cos, sin)| {
            let dirs = DirectionCone::of_points(&[p, p + d]);
            dirs.widened(sin, cos).map(|(c, s)| (dirs.axis, c, s))
        });
        Some(TipLanes { noz, tip, b, p, d, pp, pd, dd, nd, foot, h, ball_out: ball(noz.ball_out), ball_in: ball(noz.ball_in), head, cone, cap })
    }

    /// Marks the orientations of `cap` that collide and returns the polygon kernel calls.
    fn mark(&self, cap: &CapSlice<'_>, frames: &[DirFrame], bits: &mut [u64]) -> u64 {
        if self.cone {
            self.mark_near(cap, frames, bits)
        } else {
            self.mark_far(cap, frames, bits)
        }
    }

    super::simd::avx2_dispatch! {
        /// [`TipLanes::mark`] when only the head can reach B.
        fn mark_far(&self, cap: &CapSlice<'_>, frames: &[DirFrame], bits: &mut [u64]) -> u64;
        avx2: mark_far_avx2, lanes: mark_far_lanes
    }

    super::simd::avx2_dispatch! {
        /// [`TipLanes::mark`] when the cone (and maybe the head) can reach B.
        fn mark_near(&self, cap: &CapSlice<'_>, frames: &[DirFrame], bits: &mut [u64]) -> u64;
        avx2: mark_near_avx2, lanes: mark_near_lanes
    }

    #[inline(always)]
    fn mark_far_lanes(&self, cap: &CapSlice<'_>, frames: &[DirFrame], bits: &mut [u64]) -> u64 {
        self.mark_lanes::<false>(cap, frames, bits)
    }

    #[inline(always)]
    fn mark_near_lanes(&self, cap: &CapSlice<'_>, frames: &[DirFrame], bits: &mut [u64]) -> u64 {
        self.mark_lanes::<true>(cap, frames, bits)
    }

    #[inline(always)]
    fn mark_lanes<const CONE: bool>(&self, cap: &CapSlice<'_>, frames: &[DirFrame], bits: &mut [u64]) -> u64 {
        let mut kernels = 0;
        let n = cap.len;
        for (chunk, block) in cap.blocks.iter().enumerate() {
            let (mut hit, mut maybe) = (0u32, 0u32);
            for l in 0..LANES {
                let w = DVec3::new(block.x[l], block.y[l], block.z[l]);
                let (h, m) = self.lane::<CONE>(w);
                hit |= (h as u32) << l;
                maybe |= (m as u32) << l;
            }
            let valid = (1u32 << LANES.min(n - chunk * LANES)) - 1;
            let mut hit = hit & valid;
            let mut unsure = maybe & !hit & valid;
            while hit != 0 {
                let k = block.ids[hit.trailing_zeros() as usize] as usize;
                bits[k / 64] |= 1 << (k % 64);
                hit &= hit - 1;
            }
            while unsure != 0 {
                let k = block.ids[unsure.trailing_zeros() as usize] as usize;
                unsure &= unsure - 1;
                if bits[k / 64] & (1 << (k % 64)) != 0 {
                    continue;
                }
                kernels += 1;
                if collides_nozzle_segment(&self.noz.shape, &frames[k], self.tip, self.b.0, self.b.1) {
                    bits[k / 64] |= 1 << (k % 64);
                }
            }
        }
        kernels
    }

    /// (surely collides, may collide) along unit `w`.
    #[inline(always)]
    fn lane<const CONE: bool>(&self, w: DVec3) -> (bool, bool) {
        let noz = self.noz;
        let pw = self.p.x * w.x + self.p.y * w.y + self.p.z * w.z;
        let dw = self.d.x * w.x + self.d.y * w.y + self.d.z * w.z;
        let flat = dw.abs() <= 1e-12;
        let inv = 1.0 / if flat { 1.0 } else { dw };
        let up = dw > 0.0;
        // The u-interval where z(u) lies in [z0, z1] (empty: lo > hi).
        let slab = |z0: f64, z1: f64| -> (f64, f64) {
            if flat {
                (0.0, if pw >= z0 && pw <= z1 { 1.0 } else { -1.0 })
            } else {
                let (t0, t1) = ((z0 - pw) * inv, (z1 - pw) * inv);
                let (lo, hi) = if up { (t0, t1) } else { (t1, t0) };
                (lo.max(0.0), hi.min(1.0))
            }
        };
        // Head: the least r² over the slab's interval.
        let (a2, b1, c2) = ((self.dd - dw * dw).max(1e-18), self.pd - pw * dw, self.pp - pw * pw);
        let u_head = -b1 / a2;
        let head = |(z0, z1, r2): (f64, f64, f64)| -> bool {
            let (lo, hi) = slab(z0, z1);
            let u = u_head.max(lo).min(hi);
            hi >= lo && c2 + u * (2.0 * b1 + u * a2) <= r2
        };
        let head_in = self.head && head(noz.head_in);
        let head_out = self.head && head(noz.head_out);
        if !CONE {
            return (head_in, head_out);
        }
        // Cone: g(u) = z(u) − cos α·|y(u)|, concave, maximised at u_star on B's line.
        let k = noz.k;
        let g = |u: f64| pw + u * dw - k * (self.pp + u * (2.0 * self.pd + u * self.dd)).max(0.0).sqrt();
        let mm = dw / self.nd;
        let s_star = if mm.abs() < k {
            mm * self.h / (k * k - mm * mm).max(1e-18).sqrt()
        } else if mm > 0.0 {
            1e200
        } else {
            -1e200
        };
        let u_star = s_star / self.nd + self.foot;
        // The u-interval below the cone's length z_c.
        let below = |zc: f64| -> (f64, f64) {
            if flat {
                (0.0, if pw <= zc { 1.0 } else { -1.0 })
            } else {
                let t = (zc - pw) * inv;
                if up { (0.0, t.min(1.0)) } else { (t.max(0.0), 1.0) }
            }
        };
        let band = SAMPLED_BAND_MM;
        // Shrunk: a point with g > band in either interval outside the larger ball.
        let (lo, hi) = below(noz.cone_in);
        let (c0, c1) = self.ball_in;
        let (a, bb) = (lo, hi.min(c0));
        let (e, f) = (lo.max(c1), hi);
        let cone_in = self.cone && ((bb >= a && g(u_star.max(a).min(bb)) > band) || (f >= e && g(u_star.max(e).min(f)) > band));
        // Grown: the maximum of g over the intervals outside the smaller ball.
        let (lo, hi) = below(noz.cone_out);
        let (c0, c1) = self.ball_out;
        let best = |a: f64, b: f64| if b >= a { g(a).max(g(b)).max(g(u_star.max(a).min(b))) } else { f64::NEG_INFINITY };
        let cone_out = self.cone && best(lo, hi.min(c0)).max(best(lo.max(c1), hi)) >= -band;
        (head_in || cone_in, head_out || cone_out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::printer::Printer;
    use crate::testutil::Lcg;

    /// Random tips and segments, many of them grazing the nozzle: every orientation's bit
    /// equals the polygon kernel's at some sample, and the lanes decide most of them.
    #[test]
    fn sampled_lanes_equal_the_polygon_kernel() {
        let p = Printer::default();
        let d = p.orientations();
        let frames: Vec<DirFrame> = d.dirs().iter().map(|w| DirFrame::new(*w)).collect();
        let index = DirIndex::new(d.dirs(), 16);
        let shape = NozzleShape::planning(&p.nozzle);
        let noz = SampledNozzle::new(&shape);
        let mut rng = Lcg::new(11);
        let (mut tests, mut kernels, mut hits, mut misses) = (0u64, 0u64, 0u64, 0u64);
        for case in 0..3000 {
            // Scales from the tip's neighbourhood to the head's top.
            let scale = [3.0, 12.0, 25.0, 60.0, 170.0][case % 5];
            let pt = |rng: &mut Lcg| DVec3::new(rng.range(-0.5, 0.5), rng.range(-0.5, 0.5), rng.range(-0.2, 0.8)) * scale;
            let a0 = pt(&mut rng);
            let a1 = if case % 7 == 0 { a0 } else { a0 + rng.direction() * rng.range(0.0, 12.0) };
            // Some segments share an end with A, as adjacent edges do.
            let b0 = if case % 4 == 0 { a1 } else { pt(&mut rng) };
            let b1 = pt(&mut rng);
            let samples = 2 + case % 3;
            let mut bits = vec![0u64; d.len().div_ceil(64)];
            let c = noz.mark_hits(&index, &frames, (a0, a1), samples, (b0, b1), &mut bits);
            tests += c.tests;
            kernels += c.kernels;
            for (k, f) in frames.iter().enumerate() {
                let want = (0..samples).any(|i| {
                    let tip = a0 + (a1 - a0) * (i as f64 / (samples - 1) as f64);
                    collides_nozzle_segment(&shape, f, tip, b0, b1)
                });
                let got = bits[k / 64] >> (k % 64) & 1 == 1;
                assert_eq!(got, want, "case {case}, orientation {k}: a {a0}..{a1}, b {b0}..{b1}");
                if want {
                    hits += 1;
                } else {
                    misses += 1;
                }
            }
            assert_eq!(c.any, bits.iter().any(|w| *w != 0));
        }
        // Segments tangent to the nozzle's surfaces along one orientation, pushed in or
        // out by up to ten times the band: the lanes must leave these to the kernel.
        let sh = shape;
        let mut grazing_kernels = 0;
        for case in 0..3000 {
            let k = (rng.next_u64() % d.len() as u64) as usize;
            let f = frames[k];
            let phi = rng.range(0.0, std::f64::consts::TAU);
            let radial = DVec3::new(phi.cos(), phi.sin(), 0.0);
            let around = DVec3::new(-phi.sin(), phi.cos(), 0.0);
            let (at, normal, along) = match case % 4 {
                // The cone's side, along a generator or across it.
                0 | 1 => {
                    let z = rng.range(sh.clearance, sh.cone_len);
                    let at = radial * (sh.tan_a * z) + DVec3::Z * z;
                    let normal = (radial - DVec3::Z * sh.tan_a).normalize();
                    (at, normal, if case % 4 == 0 { at.normalize() } else { around })
                }
                // The head's side, across or along the axis.
                2 => (radial * sh.head_radius + DVec3::Z * rng.range(sh.head_start, sh.head_end), radial, if rng.chance(0.5) { around } else { DVec3::Z }),
                // The head's bottom.
                _ => (radial * rng.range(sh.cone_len * sh.tan_a, sh.head_radius) + DVec3::Z * sh.head_start, -DVec3::Z, around),
            };
            let push = rng.range(-10.0, 10.0) * SAMPLED_BAND_MM;
            let world = |y: DVec3| f.e1 * y.x + f.e2 * y.y + f.w * y.z;
            let mid = world(at + normal * push);
            let half = world(along) * rng.range(0.5, 20.0);
            let (b0, b1) = (mid - half, mid + half);
            let tip = DVec3::ZERO;
            let mut bits = vec![0u64; d.len().div_ceil(64)];
            grazing_kernels += noz.mark_hits(&index, &frames, (tip, tip), 2, (b0, b1), &mut bits).kernels;
            for (k, f) in frames.iter().enumerate() {
                let want = collides_nozzle_segment(&shape, f, tip, b0, b1);
                assert_eq!(bits[k / 64] >> (k % 64) & 1 == 1, want, "grazing case {case}, orientation {k}: b {b0}..{b1}");
            }
        }
        assert!(grazing_kernels > 100, "the band was left to the kernel {grazing_kernels} times");
        assert!(hits > 10_000 && misses > 10_000, "hits {hits}, misses {misses}");
        assert!(kernels * 100 < tests, "kernel calls {kernels} of {tests} tests");
    }
}
