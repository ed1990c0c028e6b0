//! The culling's cheap per-orientation tests for the pairs the fast paths do not decide,
//! four orientations at a time: which nozzle parts can reach P at all (the angle from P's
//! direction cone), and whether P's centre or a corner lies inside the nozzle (a hit, one
//! axial coordinate each). Decides hits only; misses go on to the exact tests.

use glam::DVec3;

use super::{CapRun, CapSlice, NozzleShape};

/// Lanes per batch (the index's padding).
const LANES: usize = super::cull::INDEX_LANES;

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
}

impl ProbeLanes {
    /// P with world corners `corners` (cyclic: b0 − a0, b1 − a0, b1 − a1, b0 − a1); the
    /// cone part may reach it only where ω · `axis` ≥ `cos_cone`, the head only where it
    /// is ≥ `cos_head` (above 1: never).
    pub fn new(shape: &NozzleShape, corners: &[DVec3; 4], axis: DVec3, cos_cone: f64, cos_head: f64) -> ProbeLanes {
        let centre = (corners[0] + corners[2]) * 0.5;
        let yy = [centre, corners[0], corners[1], corners[2], corners[3]].map(|y| y.length_squared());
        ProbeLanes { y0: corners[0], u: corners[1] - corners[0], v: corners[3] - corners[0], yy, axis, cos_cone, cos_head, shape: *shape }
    }

    /// Flags ([`CONE_ON`], [`HEAD_ON`], [`PROBE_HIT`]) of every orientation of the cap
    /// `run`, into `out` (whole lanes, the cell's list at most), and the cap counted on the
    /// way (its blocks are read once). AVX2 where the CPU has it, no fused multiply-add.
    pub fn classify<'a>(&self, run: &CapRun<'a>, out: &mut Vec<u8>) -> CapSlice<'a> {
        out.clear();
        out.resize(run.blocks.len() * LANES, 0);
        let len = self.classify_into(run, out);
        CapSlice { len, blocks: &run.blocks[..len.div_ceil(LANES)] }
    }

    super::simd::avx2_dispatch! {
        /// [`ProbeLanes::classify`] into `out`, of whole lanes for every block of `run`;
        /// returns the cap's length.
        fn classify_into(&self, run: &CapRun<'_>, out: &mut [u8]) -> usize;
        avx2: classify_avx2, lanes: classify_lanes
    }

    #[inline(always)]
    fn classify_lanes(&self, run: &CapRun<'_>, out: &mut [u8]) -> usize {
        let sh = &self.shape;
        let (hs, he, r2h) = (sh.head_start, sh.head_end, sh.head_radius * sh.head_radius);
        let (l, c2, t2) = (sh.cone_len, sh.clearance * sh.clearance, sh.tan_a * sh.tan_a);
        let head_low = sh.head_start - crate::tolerance::KERNEL_SLACK_MM - crate::tolerance::CULL_WIDEN;
        let (y0, u, v, axis) = (self.y0, self.u, self.v, self.axis);
        let mut len = 0;
        for (flags, block) in out.chunks_exact_mut(LANES).zip(run.blocks) {
            let valid = run.lanes(block);
            if valid == 0 {
                break;
            }
            len += valid.count_ones() as usize;
            let (wx, wy, wz) = (block.x, block.y, block.z);
            for l_ in 0..LANES {
                let dot = |p: DVec3| p.x * wx[l_] + p.y * wy[l_] + p.z * wz[l_];
                let c = dot(axis);
                let (a0, au, av) = (dot(y0), dot(u), dot(v));
                let axial = [a0 + 0.5 * (au + av), a0, a0 + au, a0 + au + av, a0 + av];
                let mut inside = false;
                for (a, yy) in axial.into_iter().zip(self.yy) {
                    // As NozzleShape::contains_along.
                    let r2 = (yy - a * a).max(0.0);
                    let head = (a >= hs) & (a <= he) & (r2 <= r2h);
                    let cone = (a >= 0.0) & (a <= l) & (yy >= c2) & (r2 <= t2 * a * a);
                    inside |= head | cone;
                }
                // The head starts at z = head_start: P wholly below it is out of its reach.
                let top = axial[1].max(axial[2]).max(axial[3]).max(axial[4]);
                let (cone_on, head_on) = (c >= self.cos_cone, (c >= self.cos_head) & (top >= head_low));
                flags[l_] = ((cone_on as u8) * CONE_ON) | ((head_on as u8) * HEAD_ON) | (((inside & (cone_on | head_on)) as u8) * PROBE_HIT);
            }
            // The first block not wholly in the cap is its last.
            if valid != (1 << LANES) - 1 {
                break;
            }
        }
        len
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::Lcg;
    use crate::geom::{DirIndex, DirectionCone};
    use crate::printer::Printer;

    /// The lanes agree with one dot product per probe (NozzleShape::contains_along).
    #[test]
    fn lanes_agree_with_the_scalar_probes() {
        let shape = NozzleShape::planning(&Printer::default().nozzle);
        let dirs = Printer::default().orientations();
        let index = DirIndex::new(dirs.dirs(), 16);
        let mut rng = Lcg::new(31);
        let mut rnd = |lo: f64, hi: f64| rng.range(lo, hi);
        let (mut hits, mut seen) = (0, 0);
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
            let run = if pair % 2 == 0 { index.cap_run(cone.axis, -2.0, 0.0) } else { index.cap_run_within(cone.axis, rnd(0.2, 2.0)) };
            let cap = lanes.classify(&run, &mut flags);
            assert_eq!(cap.len, run.slice().len);
            if pair % 2 == 0 {
                assert_eq!(cap.len, dirs.len());
            }
            let mut plain = vec![0; flags.len()];
            assert_eq!(lanes.classify_lanes(&run, &mut plain), cap.len);
            assert_eq!(flags[..cap.len], plain[..cap.len], "with and without AVX2");
            let probes = [(corners[0] + corners[2]) * 0.5, corners[0], corners[1], corners[2], corners[3]];
            for (i, &fl) in flags[..cap.len].iter().enumerate() {
                let w = cap.dir(i);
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
    }
}
