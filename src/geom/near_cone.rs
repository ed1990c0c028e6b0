//! The swept cone against a segment for *near* pairs, decided on the sphere of
//! directions: when every point of the parallelogram P lies between the clearance and
//! the head's start from the tip, only the cone can reach it, with no length limit, so
//! ω collides iff ω is within the half-angle α of P's central projection, a spherical
//! quadrilateral. Exact, and a few dot products per orientation. For a pair that shares
//! a vertex P has a corner at the tip and its projection is an arc ([`TipSector`]), which
//! rejects for the polygon kernel. Knows nothing else.

use glam::DVec3;

use super::cull::INDEX_LANES;
use super::{CapSlice, NozzleShape};
use crate::tolerance::{SECTOR_MIN_CLEARANCE_MM, SECTOR_WIDEN_RAD};

/// P of a pair that shares a vertex: a corner of P is the tip itself, so P is spanned
/// from the tip by its two sides at that corner, and its directions are the planar
/// sector between them. The cone along ω can reach P only where ω is within the cone's
/// half-angle of that sector: where it is not (with a margin, [`SECTOR_WIDEN_RAD`]) the
/// cone misses, as the polygon kernel would find at length. [`NearCone::unbounded`]
/// refuses such a P (its plane passes through the tip); this is its test there.
#[derive(Debug, Clone, Copy)]
pub struct TipSector {
    /// The sector's sides, unit.
    g1: DVec3,
    g2: DVec3,
    /// Unit normal of the sector's plane, g1 × g2 normalised.
    n: DVec3,
    /// ω's projection lies between the sides where ω · (n × g1) ≥ 0 and ω · (g2 × n) ≥ 0.
    h1: DVec3,
    h2: DVec3,
    cos_a: f64,
    sin_a: f64,
}

impl TipSector {
    /// The sector of P with world corners `corners` (cyclic: b0 − a0, b1 − a0, b1 − a1,
    /// b0 − a1) when one of them is exactly the tip. `None` otherwise, when the two sides
    /// there are (nearly) collinear, or when the tip clearance is below
    /// [`SECTOR_MIN_CLEARANCE_MM`].
    pub fn new(shape: &NozzleShape, corners: &[DVec3; 4]) -> Option<TipSector> {
        if shape.clearance < SECTOR_MIN_CLEARANCE_MM {
            return None;
        }
        let k = corners.iter().position(|c| *c == DVec3::ZERO)?;
        // The sides at corner k run to its neighbours, which are the sides themselves.
        let (g1, g2) = (corners[(k + 1) % 4].try_normalize()?, corners[(k + 3) % 4].try_normalize()?);
        let n = g1.cross(g2);
        let nl = n.length();
        if nl < 1e-6 {
            return None;
        }
        let n = n / nl;
        let a = shape.half_angle + SECTOR_WIDEN_RAD;
        if a >= std::f64::consts::FRAC_PI_2 {
            return None;
        }
        Some(TipSector { g1, g2, n, h1: n.cross(g1), h2: g2.cross(n), cos_a: a.cos(), sin_a: a.sin() })
    }

    /// Whether the cone along unit `w` may reach P: false only when `w` is farther than
    /// the widened half-angle from every direction of P (from both sides, and from the
    /// plane where `w`'s projection falls between them).
    #[inline]
    pub fn may_hit(&self, w: DVec3) -> bool {
        w.dot(self.g1) >= self.cos_a || w.dot(self.g2) >= self.cos_a || (w.dot(self.n).abs() <= self.sin_a && w.dot(self.h1) >= 0.0 && w.dot(self.h2) >= 0.0)
    }
}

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

    /// For pairs that share a vertex (at either end of either edge, short and long edges,
    /// nearly collinear and nearly opposite ones) the sector rejects only orientations in
    /// which the polygon kernel's cone misses, and rejects most of those.
    #[test]
    fn tip_sector_rejects_only_what_the_kernel_misses() {
        use crate::geom::collides_swept_nozzle_segment_parts;
        let shape = NozzleShape::planning(&Printer::default().nozzle);
        let dirs = Printer::default().orientations();
        let frames: Vec<DirFrame> = dirs.dirs().iter().map(|w| DirFrame::new(*w)).collect();
        let mut rng = Lcg::new(61);
        let (mut pairs, mut rejected, mut misses, mut hits) = (0, 0, 0, 0);
        for case in 0..1500 {
            let v = DVec3::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0), rng.range(0.0, 10.0));
            let len = if case % 3 == 0 { rng.range(0.2, 1.5) } else { rng.range(1.0, 12.0) };
            let da = DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)).normalize() * len;
            let db = match case % 5 {
                0 => da * rng.range(0.3, 2.0) + DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)) * 1e-3, // nearly along a
                1 => -da * rng.range(0.3, 2.0) + DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)) * 1e-3, // nearly opposite
                _ => DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)).normalize() * rng.range(0.2, 12.0),
            };
            // The shared vertex at either end of either edge.
            let (a0, a1) = if case % 2 == 0 { (v, v + da) } else { (v + da, v) };
            let (b0, b1) = if case % 4 < 2 { (v, v + db) } else { (v + db, v) };
            let corners = [b0 - a0, b1 - a0, b1 - a1, b0 - a1];
            let Some(sector) = TipSector::new(&shape, &corners) else { continue };
            pairs += 1;
            for (w, f) in dirs.dirs().iter().zip(&frames) {
                // As the collision graph asks: the cone alone, where the head misses (the
                // kernel's quick accept of a corner inside takes the head too).
                if collides_swept_nozzle_segment_parts(&shape, f, (a0, a1), (b0, b1), false, true) {
                    continue;
                }
                let cone = collides_swept_nozzle_segment_parts(&shape, f, (a0, a1), (b0, b1), true, false);
                if !sector.may_hit(*w) {
                    assert!(!cone, "rejected a hit: a {a0}..{a1} b {b0}..{b1} w {w}");
                    rejected += 1;
                }
                misses += !cone as usize;
                hits += cone as usize;
            }
        }
        assert!(pairs > 1000 && hits > 5_000, "{pairs} pairs, {hits} hits");
        assert!(rejected * 10 > misses * 9, "rejected {rejected} of {misses} misses");
    }

    /// No sector without a corner at the tip, for collinear sides, or for a nozzle whose
    /// clearance is too small for the margin.
    #[test]
    fn tip_sector_applies_only_to_a_proper_corner_at_the_tip() {
        let shape = NozzleShape::planning(&Printer::default().nozzle);
        let x = DVec3::X;
        // a = 0..a1, b = 0..b1: corners b0 − a0 = 0, b1 − a0 = b1, b1 − a1, b0 − a1 = −a1.
        let corners = |a1: DVec3, b1: DVec3| [DVec3::ZERO, b1, b1 - a1, -a1];
        assert!(TipSector::new(&shape, &corners(x, DVec3::Y)).is_some());
        assert!(TipSector::new(&shape, &corners(x, 2.0 * x)).is_none(), "collinear");
        assert!(TipSector::new(&shape, &corners(x, -x)).is_none(), "opposite");
        let off = [DVec3::Z, DVec3::Z + DVec3::Y, DVec3::Y, DVec3::X * 1e-9];
        assert!(TipSector::new(&shape, &off).is_none(), "no corner exactly at the tip");
        let mut tight = Printer::default().nozzle;
        tight.tip_clearance_mm = 0.0;
        assert!(TipSector::new(&NozzleShape::new(&tight), &corners(x, DVec3::Y)).is_none(), "no clearance");
        // Along the sector's bisector the cone hits; straight out of its plane it cannot.
        let s = TipSector::new(&shape, &corners(x, DVec3::Y)).unwrap();
        // The sector is between b1 = +y and −a1 = −x.
        assert!(s.may_hit((DVec3::Y - DVec3::X).normalize()));
        assert!(!s.may_hit(DVec3::Z));
        assert!(!s.may_hit((DVec3::X + DVec3::NEG_Y).normalize()), "the opposite quadrant");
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
