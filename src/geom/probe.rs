//! The culling's cheap per-orientation tests for the pairs the fast paths do not decide,
//! eight orientations at a time: which nozzle parts can reach P at all (the angle from P's
//! direction cone), and whether P's centre or a corner lies inside the nozzle (a hit, one
//! axial coordinate each). Decides hits only; misses go on to the exact tests.
//!
//! The lanes compute in `f32` and keep an answer only when every comparison it rests on
//! clears its threshold by more than the `f32` rounding can move it
//! ([`SINGLE_LANE_MARGIN`], [`SINGLE_LENGTH_MARGIN`], [`SINGLE_COS_MARGIN`]); a lane with a comparison nearer than
//! that is classified again in `f64`. So the flags are those of the `f64` arithmetic
//! ([`ProbeLanes::flags`]), bit for bit.

use glam::DVec3;

use super::simd::SingleP;
use super::{NozzleShape, WideRun};
use crate::tolerance::{CULL_WIDEN, KERNEL_SLACK_MM, SINGLE_COS_MARGIN, SINGLE_LANE_MARGIN, SINGLE_LENGTH_MARGIN};

/// Lanes per batch (the wide index's).
const LANES: usize = super::cull::WIDE_LANES;

/// [`ProbeLanes::classify`]: the cone part may reach P.
pub const CONE_ON: u8 = 1;
/// [`ProbeLanes::classify`]: the head part may reach P (within its angle of P's
/// directions, and some corner of P as high as the head's bottom).
pub const HEAD_ON: u8 = 2;
/// [`ProbeLanes::classify`]: a probe point of P is inside the nozzle.
pub const PROBE_HIT: u8 = 4;

/// A pair's parallelogram P = {y0 + s·u + t·v} prepared for the lane tests.
#[derive(Debug, Clone, Copy)]
pub struct ProbeLanes {
    y0: DVec3,
    u: DVec3,
    v: DVec3,
    /// |y|² of the probes: centre, then corners (s, t) = (0, 0), (1, 0), (1, 1), (0, 1).
    yy: [f64; 5],
    axis: DVec3,
    cos_cone: f64,
    cos_head: f64,
    shape: NozzleShape,
    /// The same in `f32`, with the thresholds moved by the margins.
    single: Single,
}

/// [`ProbeLanes`]' constants in `f32` for the wide lanes. A comparison `x ≥ t` is sure
/// when `x ≥ t + m` (true) or `x < t − m` (false), `m` the margin of its kind.
#[derive(Debug, Clone, Copy)]
struct Single {
    p: SingleP,
    yy: [f32; 5],
    /// Per probe: whether it is outside the clearance ball (|y|² ≥ c², exact in `f64`).
    beyond: [bool; 5],
    /// Axial margin (mm).
    ma: f32,
    /// Squared-radius margin (mm²).
    mr: f32,
    /// Cosine margin.
    mc: f32,
    hs: f32,
    he: f32,
    cone_len: f32,
    r2h: f32,
    t2: f32,
    head_low: f32,
    cos_cone: f32,
    cos_head: f32,
}

/// A comparison in `f32`: surely true, surely false, or too near its threshold to say.
#[derive(Clone, Copy)]
struct Sure {
    yes: bool,
    maybe: bool,
}

impl Sure {
    /// `x ≥ t`, within margin `m`.
    #[inline(always)]
    fn ge(x: f32, t: f32, m: f32) -> Sure {
        Sure { yes: x >= t + m, maybe: x >= t - m }
    }

    /// `x ≤ t`, within margin `m`.
    #[inline(always)]
    fn le(x: f32, t: f32, m: f32) -> Sure {
        Sure { yes: x <= t - m, maybe: x <= t + m }
    }

    #[inline(always)]
    fn and(self, o: Sure) -> Sure {
        Sure { yes: self.yes & o.yes, maybe: self.maybe & o.maybe }
    }

    #[inline(always)]
    fn or(self, o: Sure) -> Sure {
        Sure { yes: self.yes | o.yes, maybe: self.maybe | o.maybe }
    }

    #[inline(always)]
    fn known(self) -> bool {
        self.yes | !self.maybe
    }
}

/// The head's bottom as the part flags see it: P wholly below it is out of the head's reach.
fn head_low(sh: &NozzleShape) -> f64 {
    sh.head_start - KERNEL_SLACK_MM - CULL_WIDEN
}

impl ProbeLanes {
    /// P with world corners `corners` (cyclic: b0 − a0, b1 − a0, b1 − a1, b0 − a1); the
    /// cone part may reach it only where ω · `axis` ≥ `cos_cone`, the head only where it
    /// is ≥ `cos_head` (above 1: never).
    pub fn new(shape: &NozzleShape, corners: &[DVec3; 4], axis: DVec3, cos_cone: f64, cos_head: f64) -> ProbeLanes {
        let centre = (corners[0] + corners[2]) * 0.5;
        let yy = [centre, corners[0], corners[1], corners[2], corners[3]].map(|y| y.length_squared());
        let (y0, u, v) = (corners[0], corners[1] - corners[0], corners[3] - corners[0]);
        // Every axial coordinate is at most S and every |y|² at most S²; the margins are
        // those of tolerance, over S and the thresholds they meet.
        let p = SingleP::new(y0, u, v, axis);
        let (sh, scale) = (shape, p.scale);
        let single = Single {
            p,
            yy: yy.map(|x| x as f32),
            beyond: yy.map(|x| x >= sh.clearance * sh.clearance),
            ma: (SINGLE_LENGTH_MARGIN * (scale + sh.head_end)) as f32,
            mr: (SINGLE_LANE_MARGIN * (1.0 + sh.tan_a * sh.tan_a) * (scale * scale + sh.head_radius * sh.head_radius)) as f32,
            mc: SINGLE_COS_MARGIN as f32,
            hs: sh.head_start as f32,
            he: sh.head_end as f32,
            cone_len: sh.cone_len as f32,
            r2h: (sh.head_radius * sh.head_radius) as f32,
            t2: (sh.tan_a * sh.tan_a) as f32,
            head_low: head_low(sh) as f32,
            cos_cone: cos_cone.clamp(-4.0, 4.0) as f32,
            cos_head: cos_head.clamp(-4.0, 4.0) as f32,
        };
        ProbeLanes { y0, u, v, yy, axis, cos_cone, cos_head, shape: *shape, single }
    }

    /// Flags ([`CONE_ON`], [`HEAD_ON`], [`PROBE_HIT`]) of every orientation of the cap
    /// `run`, into `out` (whole lanes, the cell's list at most; a lane not in the cap
    /// flags nothing), and the cap's length, counted on the way (its blocks are read
    /// once). AVX2 where the CPU has it.
    pub fn classify(&self, run: &WideRun<'_>, out: &mut Vec<u8>) -> usize {
        out.clear();
        out.resize(run.blocks.len() * LANES, 0);
        self.classify_into(run, out)
    }

    /// [`ProbeLanes::classify`] into `out`, of whole lanes for every block of `run`.
    fn classify_into(&self, run: &WideRun<'_>, out: &mut [u8]) -> usize {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("popcnt") {
                // SAFETY: the CPU has AVX2 and POPCNT, checked just above.
                return unsafe { self.classify_avx2(run, out) };
            }
        }
        self.classify_lanes(run, out)
    }

    /// The flags of unit `w` in `f64`: what every lane's flags are.
    pub fn flags(&self, w: DVec3) -> u8 {
        let sh = &self.shape;
        let (hs, he, r2h) = (sh.head_start, sh.head_end, sh.head_radius * sh.head_radius);
        let (l, c2, t2) = (sh.cone_len, sh.clearance * sh.clearance, sh.tan_a * sh.tan_a);
        let dot = |p: DVec3| p.x * w.x + p.y * w.y + p.z * w.z;
        let c = dot(self.axis);
        let (a0, au, av) = (dot(self.y0), dot(self.u), dot(self.v));
        let axial = [a0 + 0.5 * (au + av), a0, a0 + au, a0 + au + av, a0 + av];
        let mut inside = false;
        for (a, yy) in axial.into_iter().zip(self.yy) {
            // As NozzleShape::contains_along.
            let r2 = (yy - a * a).max(0.0);
            let head = (a >= hs) & (a <= he) & (r2 <= r2h);
            let cone = (a >= 0.0) & (a <= l) & (yy >= c2) & (r2 <= t2 * a * a);
            inside |= head | cone;
        }
        let top = axial[1].max(axial[2]).max(axial[3]).max(axial[4]);
        let (cone_on, head_on) = (c >= self.cos_cone, (c >= self.cos_head) & (top >= head_low(sh)));
        ((cone_on as u8) * CONE_ON) | ((head_on as u8) * HEAD_ON) | (((inside & (cone_on | head_on)) as u8) * PROBE_HIT)
    }

    /// One lane in `f32`: its flags, and whether every comparison was sure.
    #[inline(always)]
    fn lane(&self, w: [f32; 3]) -> (u8, bool) {
        let s = &self.single;
        let [c, a0, au, av] = s.p.dots(w);
        let axial = [a0 + 0.5 * (au + av), a0, a0 + au, a0 + au + av, a0 + av];
        let mut inside = Sure { yes: false, maybe: false };
        for ((a, yy), beyond) in axial.into_iter().zip(s.yy).zip(s.beyond) {
            let r2 = (yy - a * a).max(0.0);
            let head = Sure::ge(a, s.hs, s.ma).and(Sure::le(a, s.he, s.ma)).and(Sure::le(r2, s.r2h, s.mr));
            let cone = Sure::ge(a, 0.0, s.ma).and(Sure::le(a, s.cone_len, s.ma)).and(Sure::le(r2 - s.t2 * a * a, 0.0, s.mr));
            let cone = Sure { yes: cone.yes & beyond, maybe: cone.maybe & beyond };
            inside = inside.or(head).or(cone);
        }
        let top = axial[1].max(axial[2]).max(axial[3]).max(axial[4]);
        let cone_on = Sure::ge(c, s.cos_cone, s.mc);
        let head_on = Sure::ge(c, s.cos_head, s.mc).and(Sure::ge(top, s.head_low, s.ma));
        let known = inside.known() & cone_on.known() & head_on.known();
        let flags = ((cone_on.yes as u8) * CONE_ON) | ((head_on.yes as u8) * HEAD_ON) | (((inside.yes & (cone_on.yes | head_on.yes)) as u8) * PROBE_HIT);
        (flags, known)
    }

    /// [`ProbeLanes::classify_into`] in plain lanes (any CPU).
    fn classify_lanes(&self, run: &WideRun<'_>, out: &mut [u8]) -> usize {
        let mut len = 0;
        for (flags, block) in out.chunks_exact_mut(LANES).zip(run.blocks) {
            let valid = run.lanes(block);
            if valid == 0 {
                break;
            }
            len += valid.count_ones() as usize;
            for (l, flag) in flags.iter_mut().enumerate() {
                *flag = if valid >> l & 1 == 0 {
                    0
                } else {
                    let (fl, known) = self.lane([block.x[l], block.y[l], block.z[l]]);
                    if known { fl } else { self.flags(run.exact(block, l)) }
                };
            }
            // The first block not wholly in the cap is its last.
            if valid != (1 << LANES) - 1 {
                break;
            }
        }
        len
    }

    /// [`ProbeLanes::classify_lanes`] in AVX2 intrinsics, eight `f32` lanes to a register.
    ///
    /// # Safety
    ///
    /// The CPU must have AVX2 and POPCNT (every CPU with AVX2 has it).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    unsafe fn classify_avx2(&self, run: &WideRun<'_>, out: &mut [u8]) -> usize {
        use std::arch::x86_64::*;
        let s = &self.single;
        let set = |x: f32| _mm256_set1_ps(x);
        let splat = |p: [f32; 3]| (set(p[0]), set(p[1]), set(p[2]));
        let (axis, y0, u, v) = (splat(s.p.axis), splat(s.p.y0), splat(s.p.u), splat(s.p.v));
        let (add, sub, mul) = (|a, b| _mm256_add_ps(a, b), |a, b| _mm256_sub_ps(a, b), |a, b| _mm256_mul_ps(a, b));
        let (and, or) = (|a, b| _mm256_and_ps(a, b), |a, b| _mm256_or_ps(a, b));
        let ge = |a, b| _mm256_cmp_ps::<_CMP_GE_OQ>(a, b);
        let le = |a, b| _mm256_cmp_ps::<_CMP_LE_OQ>(a, b);
        let mask = |x| _mm256_movemask_ps(x) as u32;
        let (zero, half, limit) = (_mm256_setzero_ps(), set(0.5), set(run.limit));
        let (hs_yes, hs_maybe) = (set(s.hs + s.ma), set(s.hs - s.ma));
        let (he_yes, he_maybe) = (set(s.he - s.ma), set(s.he + s.ma));
        let (r2h_yes, r2h_maybe) = (set(s.r2h - s.mr), set(s.r2h + s.mr));
        let (l_yes, l_maybe) = (set(s.cone_len - s.ma), set(s.cone_len + s.ma));
        let (zero_yes, zero_maybe) = (set(s.ma), set(-s.ma));
        let (mr_neg, mr_pos, t2) = (set(-s.mr), set(s.mr), set(s.t2));
        let (cc_yes, cc_maybe) = (set(s.cos_cone + s.mc), set(s.cos_cone - s.mc));
        let (ch_yes, ch_maybe) = (set(s.cos_head + s.mc), set(s.cos_head - s.mc));
        let (hl_yes, hl_maybe) = (set(s.head_low + s.ma), set(s.head_low - s.ma));
        let yy = s.yy.map(set);
        let mut len = 0;
        for (b, block) in run.blocks.iter().enumerate() {
            // SAFETY: each array of the block holds LANES = 8 f32s.
            let (cos, wx, wy, wz) = unsafe {
                (_mm256_loadu_ps(block.cos.as_ptr()), _mm256_loadu_ps(block.x.as_ptr()), _mm256_loadu_ps(block.y.as_ptr()), _mm256_loadu_ps(block.z.as_ptr()))
            };
            let valid = mask(ge(cos, limit));
            if valid == 0 {
                break;
            }
            len += valid.count_ones() as usize;
            let dot = |(px, py, pz): (__m256, __m256, __m256)| add(add(mul(px, wx), mul(py, wy)), mul(pz, wz));
            let c = dot(axis);
            // No lane within either part's reach, even by the margin: every flag is 0.
            if mask(or(ge(c, cc_maybe), ge(c, ch_maybe))) & valid == 0 {
                out[b * LANES..(b + 1) * LANES].fill(0);
                if valid != (1 << LANES) - 1 {
                    break;
                }
                continue;
            }
            let (a0, au, av) = (dot(y0), dot(u), dot(v));
            let a2 = add(a0, au);
            let axial = [add(a0, mul(half, add(au, av))), a0, a2, add(a2, av), add(a0, av)];
            let (mut in_yes, mut in_maybe) = (zero, zero);
            for j in 0..5 {
                let a = axial[j];
                let aa = mul(a, a);
                let r2 = _mm256_max_ps(sub(yy[j], aa), zero);
                let head_yes = and(and(ge(a, hs_yes), le(a, he_yes)), le(r2, r2h_yes));
                let head_maybe = and(and(ge(a, hs_maybe), le(a, he_maybe)), le(r2, r2h_maybe));
                in_yes = or(in_yes, head_yes);
                in_maybe = or(in_maybe, head_maybe);
                if s.beyond[j] {
                    let excess = sub(r2, mul(t2, aa));
                    let cone_yes = and(and(ge(a, zero_yes), le(a, l_yes)), le(excess, mr_neg));
                    let cone_maybe = and(and(ge(a, zero_maybe), le(a, l_maybe)), le(excess, mr_pos));
                    in_yes = or(in_yes, cone_yes);
                    in_maybe = or(in_maybe, cone_maybe);
                }
            }
            let top = _mm256_max_ps(_mm256_max_ps(axial[1], axial[2]), _mm256_max_ps(axial[3], axial[4]));
            let (cone_yes, cone_maybe) = (ge(c, cc_yes), ge(c, cc_maybe));
            let (head_yes, head_maybe) = (and(ge(c, ch_yes), ge(top, hl_yes)), and(ge(c, ch_maybe), ge(top, hl_maybe)));
            let (cone, head, inside) = (mask(cone_yes), mask(head_yes), mask(in_yes));
            let unknown = (mask(cone_maybe) & !cone) | (mask(head_maybe) & !head) | (mask(in_maybe) & !inside);
            let hit = inside & (cone | head);
            // Lanes not in the cap (of the last block) flag nothing.
            let bytes = ((SPREAD[cone as usize] * u64::from(CONE_ON)) | (SPREAD[head as usize] * u64::from(HEAD_ON)) | (SPREAD[hit as usize] * u64::from(PROBE_HIT))) & (SPREAD[valid as usize] * 0xFF);
            let flags = &mut out[b * LANES..(b + 1) * LANES];
            flags.copy_from_slice(&bytes.to_le_bytes());
            let mut open = unknown & valid;
            while open != 0 {
                let l = open.trailing_zeros() as usize;
                flags[l] = self.flags(run.exact(block, l));
                open &= open - 1;
            }
            if valid != (1 << LANES) - 1 {
                break;
            }
        }
        len
    }
}

/// Bit l of the index set as byte l's lowest bit: eight lanes' masks spread to bytes.
const SPREAD: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut m = 0;
    while m < 256 {
        let mut l = 0;
        while l < 8 {
            if m >> l & 1 == 1 {
                t[m] |= 1 << (8 * l);
            }
            l += 1;
        }
        m += 1;
    }
    t
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::Lcg;
    use crate::geom::{DirIndex, DirectionCone};
    use crate::printer::Printer;

    /// The lanes, with AVX2 and without, give the `f64` flags of every orientation
    /// ([`ProbeLanes::flags`]), which agree with one dot product per probe
    /// (NozzleShape::contains_along); few lanes need the `f64` flags.
    #[test]
    fn lanes_agree_with_the_scalar_probes() {
        let shape = NozzleShape::planning(&Printer::default().nozzle);
        let dirs = Printer::default().orientations();
        let index = DirIndex::new(dirs.dirs(), 16);
        let mut rng = Lcg::new(31);
        let mut rnd = |lo: f64, hi: f64| rng.range(lo, hi);
        let (mut hits, mut seen, mut unsure) = (0, 0, 0);
        let mut flags = Vec::new();
        for pair in 0..500 {
            let a0 = DVec3::new(rnd(-3.0, 3.0), rnd(-3.0, 3.0), rnd(-3.0, 3.0));
            let a1 = a0 + DVec3::new(rnd(-8.0, 8.0), rnd(-8.0, 8.0), rnd(-8.0, 8.0));
            let b0 = DVec3::new(rnd(-20.0, 20.0), rnd(-20.0, 20.0), rnd(-5.0, 30.0));
            let b1 = b0 + DVec3::new(rnd(-9.0, 9.0), rnd(-9.0, 9.0), rnd(-9.0, 9.0));
            let corners = [b0 - a0, b1 - a0, b1 - a1, b0 - a1];
            let cone = DirectionCone::of_points(&corners);
            let (cos_cone, cos_head) = (rnd(-1.0, 1.0), rnd(-1.0, 1.5));
            let lanes = ProbeLanes::new(&shape, &corners, cone.axis, cos_cone, cos_head);
            // The whole of D, or a cap about P's directions.
            let run = if pair % 2 == 0 { index.wide_run(cone.axis, -2.0, 0.0) } else { index.wide_run_within(cone.axis, rnd(0.2, 2.0)) };
            let len = lanes.classify(&run, &mut flags);
            assert_eq!(len, run.len());
            if pair % 2 == 0 {
                assert_eq!(len, dirs.len());
            }
            let mut plain = vec![0; flags.len()];
            assert_eq!(lanes.classify_lanes(&run, &mut plain), len);
            let whole = len.div_ceil(LANES) * LANES;
            assert_eq!(flags[..whole], plain[..whole], "with and without AVX2");
            // The lanes of the cap's blocks that are not in it (the last block's) flag
            // nothing.
            let in_cap: Vec<(usize, usize)> = run.lanes_in().collect();
            assert_eq!(in_cap.len(), len);
            let outside = (0..whole).filter(|i| !in_cap.iter().any(|(j, _)| j == i));
            assert!(outside.into_iter().all(|i| flags[i] == 0), "a lane outside the cap flagged");
            let probes = [(corners[0] + corners[2]) * 0.5, corners[0], corners[1], corners[2], corners[3]];
            for &(i, id) in &in_cap {
                let (fl, w) = (flags[i], dirs.dirs()[id]);
                assert_eq!(fl, lanes.flags(w), "the f64 flags at w {w}");
                unsure += usize::from(!lanes.lane([w.x as f32, w.y as f32, w.z as f32]).1);
                let top = corners.iter().map(|c| c.dot(w)).fold(f64::NEG_INFINITY, f64::max);
                let (cone_on, head_on) = (w.dot(cone.axis) >= cos_cone, w.dot(cone.axis) >= cos_head && top >= shape.head_start - crate::tolerance::KERNEL_SLACK_MM - crate::tolerance::CULL_WIDEN);
                let inside = probes.iter().any(|y| shape.contains_along(w, *y, y.length_squared()));
                assert_eq!(fl & CONE_ON != 0, cone_on);
                assert_eq!(fl & HEAD_ON != 0, head_on);
                assert_eq!(fl & PROBE_HIT != 0, inside && (cone_on || head_on), "probe at w {w}");
                hits += (fl & PROBE_HIT != 0) as usize;
                seen += 1;
            }
        }
        assert!(hits > 5_000 && seen - hits > 50_000, "{hits} of {seen}");
        assert!(unsure * 200 < seen, "{unsure} of {seen} lanes classified in f64");
    }

    /// A margin too small to cover the f32 rounding shows: with the margins at zero, some
    /// lanes' flags differ from the f64 ones.
    #[test]
    fn zero_margins_would_change_flags() {
        let shape = NozzleShape::planning(&Printer::default().nozzle);
        let dirs = Printer::default().orientations();
        let mut rng = Lcg::new(47);
        let mut rnd = |lo: f64, hi: f64| rng.range(lo, hi);
        let mut differ = 0;
        for _ in 0..3000 {
            // Probes on the head's rim and bottom, where a hair decides.
            let w = dirs.dirs()[(rnd(0.0, dirs.len() as f64) as usize).min(dirs.len() - 1)];
            let (e1, e2) = (w.any_orthonormal_vector(), w.cross(w.any_orthonormal_vector()));
            let ang = rnd(0.0, std::f64::consts::TAU);
            let y = w * rnd(shape.head_start - 1e-5, shape.head_start + 1e-5) + (e1 * ang.cos() + e2 * ang.sin()) * rnd(shape.head_radius - 1e-5, shape.head_radius + 1e-5);
            let corners = [y, y + e1 * 1e-3, y + e1 * 1e-3, y];
            let mut lanes = ProbeLanes::new(&shape, &corners, w, -2.0, -2.0);
            lanes.single.ma = 0.0;
            lanes.single.mr = 0.0;
            let (fl, known) = lanes.lane([w.x as f32, w.y as f32, w.z as f32]);
            assert!(known, "no margin, nothing left open");
            differ += usize::from(fl != lanes.flags(w));
        }
        assert!(differ > 30, "{differ} of 3000 lanes differ without the margins");
    }
}
