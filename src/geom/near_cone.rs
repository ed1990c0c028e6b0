//! The swept cone against a segment for *near* pairs, decided on the sphere of
//! directions: when every point of the parallelogram P lies between the clearance and
//! the head's start from the tip, only the cone can reach it, with no length limit, so
//! ω collides iff ω is within the half-angle α of P's central projection, a spherical
//! quadrilateral. Exact, and a few dot products per orientation. Knows nothing else.

use glam::DVec3;

use super::cull::INDEX_LANES;
use super::{CapSlice, NozzleShape};

/// P's central projection, prepared for per-orientation tests.
#[derive(Debug, Clone, Copy)]
pub struct NearCone {
    /// Unit corner directions.
    u: [DVec3; 4],
    /// Inward edge normals of the spherical quadrilateral (unit).
    inward: [DVec3; 4],
    /// Unit normals of each edge's great circle.
    n: [DVec3; 4],
    /// Foot-in-arc tests: ω·g ≥ 0 and ω·h ≥ 0.
    g: [DVec3; 4],
    h: [DVec3; 4],
    cos_a: f64,
    sin_a: f64,
}

impl NearCone {
    /// Prepares the test when it applies to the parallelogram with world corners
    /// `corners` (cyclic, differences x − t): `d_min` is the distance from the tip to P,
    /// `d_max` its farthest corner. `None` when the test does not apply.
    pub fn new(shape: &NozzleShape, corners: &[DVec3; 4], d_min: f64, d_max: f64) -> Option<NearCone> {
        // Outside the clearance ball, inside the cone's length and short of the head.
        if d_min <= shape.clearance || d_max >= shape.head_start.min(shape.cone_len) {
            return None;
        }
        NearCone::build(shape, corners, 0.0)
    }

    /// The same test for the cone without length, clearance or head: a superset of the
    /// orientations in which the cone part of the nozzle reaches P, for any pair whose
    /// P stays off the tip. `None` when P's plane passes (nearly) through the tip.
    pub fn unbounded(shape: &NozzleShape, corners: &[DVec3; 4]) -> Option<NearCone> {
        // Widened by a hair beyond the kernels' slack: a rejection must be sure.
        NearCone::build(shape, corners, crate::tolerance::CULL_WIDEN)
    }

    fn build(shape: &NozzleShape, corners: &[DVec3; 4], widen: f64) -> Option<NearCone> {
        if corners.iter().any(|c| c.length_squared() < 1e-18) {
            return None;
        }
        let u = corners.map(|c| c.normalize());
        // P's plane must stay away from the tip, so the projection is a proper convex
        // spherical polygon.
        let normal = (corners[1] - corners[0]).cross(corners[3] - corners[0]);
        let nl = normal.length();
        if nl < 1e-9 || (normal.dot(corners[0]) / nl).abs() < 1e-6 {
            return None;
        }
        let centre = (u[0] + u[1] + u[2] + u[3]).normalize();
        let mut inward = [DVec3::ZERO; 4];
        let mut n = [DVec3::ZERO; 4];
        let mut g = [DVec3::ZERO; 4];
        let mut h = [DVec3::ZERO; 4];
        let mut sign = 0.0;
        for i in 0..4 {
            let (a, b) = (u[i], u[(i + 1) % 4]);
            let c = a.cross(b);
            let cl = c.length();
            if cl < 1e-12 {
                return None;
            }
            let c = c / cl;
            let s = c.dot(centre).signum();
            if s == 0.0 || (sign != 0.0 && s != sign) {
                return None;
            }
            sign = s;
            inward[i] = c * s;
            n[i] = c;
            g[i] = c.cross(a);
            h[i] = b.cross(c);
        }
        let a = shape.half_angle + widen;
        Some(NearCone { u, inward, n, g, h, cos_a: a.cos(), sin_a: a.sin() })
    }

    /// Whether the cone along unit `w` reaches P.
    #[inline]
    pub fn hits(&self, w: DVec3) -> bool {
        if self.inward.iter().all(|n| n.dot(w) >= 0.0) {
            return true;
        }
        for i in 0..4 {
            if w.dot(self.u[i]) >= self.cos_a {
                return true;
            }
            if w.dot(self.n[i]).abs() <= self.sin_a && w.dot(self.g[i]) >= 0.0 && w.dot(self.h[i]) >= 0.0 {
                return true;
            }
        }
        false
    }
}

impl NearCone {
    super::simd::avx2_dispatch! {
        /// Sets in `bits` the orientations of `cap` in which the cone reaches P and returns
        /// how many were tested and whether any was hit: [`NearCone::hits`] four
        /// orientations at a time, without branches (AVX2 where the CPU has it, no fused
        /// multiply-add).
        pub fn mark_hits(&self, cap: &CapSlice<'_>, bits: &mut [u64]) -> (u64, bool);
        avx2: mark_hits_avx2, lanes: mark_hits_lanes
    }

    #[inline(always)]
    fn mark_hits_lanes(&self, cap: &CapSlice<'_>, bits: &mut [u64]) -> (u64, bool) {
        let mut any = false;
        for (chunk, block) in cap.blocks.iter().enumerate() {
            let mut mask = 0u32;
            for l in 0..INDEX_LANES {
                let dot = |p: DVec3| p.x * block.x[l] + p.y * block.y[l] + p.z * block.z[l];
                let mut inside = true;
                let mut near = false;
                for i in 0..4 {
                    inside &= dot(self.inward[i]) >= 0.0;
                    near |= dot(self.u[i]) >= self.cos_a;
                    near |= (dot(self.n[i]).abs() <= self.sin_a) & (dot(self.g[i]) >= 0.0) & (dot(self.h[i]) >= 0.0);
                }
                mask |= ((inside | near) as u32) << l;
            }
            let mut mask = mask & ((1u32 << INDEX_LANES.min(cap.len - chunk * INDEX_LANES)) - 1);
            any |= mask != 0;
            while mask != 0 {
                let k = block.ids[mask.trailing_zeros() as usize] as usize;
                bits[k / 64] |= 1 << (k % 64);
                mask &= mask - 1;
            }
        }
        (cap.len as u64, any)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::Lcg;
    use crate::geom::{collides_swept_nozzle_segment, DirFrame};
    use crate::printer::Printer;

    #[test]
    fn agrees_with_the_exact_kernel_where_it_applies() {
        let shape = NozzleShape::planning(&Printer::default().nozzle);
        let dirs = Printer::default().orientations();
        let mut rng = Lcg::new(11);
        let mut rnd = |lo: f64, hi: f64| rng.range(lo, hi);
        let mut applied = 0;
        for _ in 0..3000 {
            let a0 = DVec3::new(rnd(-3.0, 3.0), rnd(-3.0, 3.0), rnd(-3.0, 3.0));
            let a1 = a0 + DVec3::new(rnd(-4.0, 4.0), rnd(-4.0, 4.0), rnd(-4.0, 4.0));
            let b0 = DVec3::new(rnd(-6.0, 6.0), rnd(-6.0, 6.0), rnd(-4.0, 8.0));
            let b1 = b0 + DVec3::new(rnd(-4.0, 4.0), rnd(-4.0, 4.0), rnd(-4.0, 4.0));
            let corners = [b0 - a0, b1 - a0, b1 - a1, b0 - a1];
            let d_min = crate::geom::distance_segment_segment(a0, a1, b0, b1);
            let d_max = corners.iter().map(|c| c.length()).fold(0.0, f64::max);
            let Some(nc) = NearCone::new(&shape, &corners, d_min, d_max) else { continue };
            applied += 1;
            for w in dirs.dirs() {
                let exact = collides_swept_nozzle_segment(&shape, &DirFrame::new(*w), a0, a1, b0, b1);
                assert_eq!(nc.hits(*w), exact, "a {a0}..{a1} b {b0}..{b1} w {w}");
            }
        }
        assert!(applied > 500, "applied {applied}");
    }

    /// The lanes mark what [`NearCone::hits`] says, with and without AVX2.
    #[test]
    fn lanes_mark_what_hits_says() {
        let shape = NozzleShape::planning(&Printer::default().nozzle);
        let dirs = Printer::default().orientations();
        let index = crate::geom::DirIndex::new(dirs.dirs(), 16);
        let words = dirs.len().div_ceil(64);
        let mut rng = Lcg::new(43);
        let mut rnd = |lo: f64, hi: f64| rng.range(lo, hi);
        let mut marked = 0;
        for _ in 0..300 {
            let b0 = DVec3::new(rnd(-8.0, 8.0), rnd(-8.0, 8.0), rnd(-2.0, 10.0));
            let b1 = b0 + DVec3::new(rnd(-4.0, 4.0), rnd(-4.0, 4.0), rnd(-4.0, 4.0));
            let (a0, a1) = (DVec3::ZERO, DVec3::new(rnd(-3.0, 3.0), rnd(-3.0, 3.0), rnd(-3.0, 3.0)));
            let corners = [b0 - a0, b1 - a0, b1 - a1, b0 - a1];
            let Some(nc) = NearCone::unbounded(&shape, &corners) else { continue };
            let cap = index.cap(DVec3::Z, -2.0, 0.0);
            let (mut fast, mut plain) = (vec![0u64; words], vec![0u64; words]);
            nc.mark_hits(&cap, &mut fast);
            nc.mark_hits_lanes(&cap, &mut plain);
            assert_eq!(fast, plain);
            for (k, w) in dirs.dirs().iter().enumerate() {
                assert_eq!(fast[k / 64] >> (k % 64) & 1 == 1, nc.hits(*w), "orientation {k}");
            }
            marked += fast.iter().map(|w| w.count_ones()).sum::<u32>();
        }
        assert!(marked > 5_000, "{marked}");
    }
    #[test]
    fn unbounded_holds_every_orientation_where_the_cone_reaches() {
        use crate::geom::collides_swept_nozzle_segment_parts;
        let shape = NozzleShape::planning(&Printer::default().nozzle);
        let dirs = Printer::default().orientations();
        let mut rng = Lcg::new(17);
        let mut rnd = |lo: f64, hi: f64| rng.range(lo, hi);
        let (mut checked, mut rejected) = (0, 0);
        for _ in 0..2000 {
            let a0 = DVec3::new(rnd(-3.0, 3.0), rnd(-3.0, 3.0), rnd(-3.0, 3.0));
            let a1 = a0 + DVec3::new(rnd(-8.0, 8.0), rnd(-8.0, 8.0), rnd(-8.0, 8.0));
            let b0 = DVec3::new(rnd(-12.0, 12.0), rnd(-12.0, 12.0), rnd(-4.0, 20.0));
            let b1 = b0 + DVec3::new(rnd(-9.0, 9.0), rnd(-9.0, 9.0), rnd(-9.0, 9.0));
            let corners = [b0 - a0, b1 - a0, b1 - a1, b0 - a1];
            let Some(cone) = NearCone::unbounded(&shape, &corners) else { continue };
            for w in dirs.dirs() {
                let f = DirFrame::new(*w);
                // The kernel's cone part alone, where its head part misses.
                if collides_swept_nozzle_segment_parts(&shape, &f, (a0, a1), (b0, b1), false, true) {
                    continue;
                }
                checked += 1;
                if collides_swept_nozzle_segment_parts(&shape, &f, (a0, a1), (b0, b1), true, false) {
                    assert!(cone.hits(*w), "a {a0}..{a1} b {b0}..{b1} w {w}");
                } else {
                    rejected += !cone.hits(*w) as usize;
                }
            }
        }
        assert!(checked > 100_000 && rejected > 50_000, "{checked} {rejected}");
    }
}
