//! The collision tests of one replayed move, in the model frame, on `check`'s exact
//! geometry (`check::geometry`): the extruding move by `check`'s own rule, a move at a
//! fixed platform pose by the exact swept-nozzle-versus-segment kernel, a move that turns
//! the platform by sound adaptive sampling (the module docs of `simulate` give the
//! argument), and the platform plane. Knows no G-code and no plan.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use glam::{DMat3, DVec3};

use crate::check::geometry::ForgivenNozzle;
use crate::printer::Nozzle;
use crate::tolerance::SIM_STEP_MM;

/// A joint state: machine tip `m` (mm) and the platform angles b, c (radians, after the
/// profile's signs: the model's own angles).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Joint {
    pub(crate) m: DVec3,
    pub(crate) b: f64,
    pub(crate) c: f64,
}

impl Joint {
    /// The joint state a fraction `tau` of the way to `to` (linear in joint space).
    fn lerp(self, to: Joint, tau: f64) -> Joint {
        Joint { m: self.m + (to.m - self.m) * tau, b: self.b + (to.b - self.b) * tau, c: self.c + (to.c - self.c) * tau }
    }

    /// The tip and the nozzle axis (tip → up) in the model frame: the model point p sits at
    /// machine `pivot + R_B(b)·R_C(c)·p`, so the tip is `Rᵀ(m − pivot)` and the axis `Rᵀ·Z`.
    pub(crate) fn model(self, pivot: DVec3) -> (DVec3, DVec3) {
        let rt = (DMat3::from_rotation_y(self.b) * DMat3::from_rotation_z(self.c)).transpose();
        (rt * (self.m - pivot), rt * DVec3::Z)
    }
}

/// A printed strand in the model frame.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Strand {
    /// The plan step it prints, and that step's edge.
    pub(crate) step: usize,
    pub(crate) edge: usize,
    pub(crate) a: DVec3,
    pub(crate) b: DVec3,
}

/// The part of a strand outside the fixed clearance balls of a gap between extrusions.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Piece {
    /// Index of its strand.
    pub(crate) strand: usize,
    a: DVec3,
    b: DVec3,
    lo: DVec3,
    hi: DVec3,
    /// Largest distance of its points from the model origin (which sits at the pivot).
    rho: f64,
}

/// What a move touches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Contact {
    /// A printed strand (index).
    Strand(usize),
    /// The strand the extruding move is drawing.
    Drawn,
    /// Below the platform plane z = 0.
    Platform,
}

/// A contact found: what, when (0 at the move's start, 1 at its end) and where (model
/// frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Found {
    pub(crate) contact: Contact,
    pub(crate) instant: f64,
    pub(crate) point: DVec3,
}

/// The nozzle N (not forgiven) as the distance bound sees it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Dims {
    sin: f64,
    cos: f64,
    cone: f64,
    head_top: f64,
    radius: f64,
    /// Largest distance of a nozzle point from the tip.
    pub(crate) reach: f64,
}

impl Dims {
    pub(crate) fn new(n: &Nozzle) -> Dims {
        let (sin, cos) = n.cone_half_angle_deg.to_radians().sin_cos();
        let cone = n.cone_length_mm.max(0.0);
        let head_top = cone + n.head_height_mm.max(0.0);
        let radius = n.head_radius_mm.max(0.0);
        let rim = cone * sin / cos.max(1e-12);
        let reach = head_top.hypot(radius).max(cone.hypot(rim));
        Dims { sin, cos, cone, head_top, radius, reach }
    }

    /// A lower bound of the distance from segment [p0, p1] to the nozzle N with its tip at
    /// `tip` and axis `w` (unit): 0 or less when the segment may meet N. N is the union of
    /// the cone K (0 ≤ a ≤ L, r ≤ a·tan α) and the head C (L ≤ a ≤ L + H, r ≤ R), a solid
    /// of revolution, so the distance of a point is its distance in the (a, r) half-plane
    /// to N's profile, at least its signed distance to any half-plane holding the profile
    /// of K (−a ≥ 0, a − L ≥ 0, r·cos α − a·sin α ≥ 0) or of C (L − a, a − L − H, r − R);
    /// over the segment each of these is minimised exactly (linear: at an end; r: the
    /// segment's distance to the axis; the cone's: a convex function, at an end or its
    /// critical point).
    pub(crate) fn distance_bound(&self, tip: DVec3, w: DVec3, p0: DVec3, p1: DVec3) -> f64 {
        let (y0, y1) = (p0 - tip, p1 - tip);
        let (a0, a1) = (y0.dot(w), y1.dot(w));
        let (amin, amax) = (a0.min(a1), a0.max(a1));
        let u0 = y0 - w * a0;
        let u1 = (y1 - w * a1) - u0;
        let da = a1 - a0;
        let aa = u1.length_squared();
        let bb = 2.0 * u0.dot(u1);
        let r_at = |t: f64| (u0 + u1 * t).length();
        let t_axis = if aa > 1e-18 { (-bb / (2.0 * aa)).clamp(0.0, 1.0) } else { 0.0 };
        let rmin = r_at(t_axis).min(r_at(0.0)).min(r_at(1.0));
        let f = |t: f64| r_at(t) * self.cos - (a0 + da * t) * self.sin;
        let mut fmin = f(0.0).min(f(1.0));
        let k = aa * self.cos * self.cos - da * da * self.sin * self.sin;
        if aa > 1e-18 && k > 0.0 {
            let centre = -bb / (2.0 * aa);
            let dperp = (u0.length_squared() - bb * bb / (4.0 * aa)).max(0.0).sqrt();
            let half = da.abs() * self.sin * dperp / (aa.sqrt() * k.sqrt());
            for t in [centre - half, centre + half, centre] {
                if t.is_finite() {
                    fmin = fmin.min(f(t.clamp(0.0, 1.0)));
                }
            }
        }
        let cone = (-amax).max(amin - self.cone).max(fmin);
        let head = (self.cone - amax).max(amin - self.head_top).max(rmin - self.radius);
        // Rounding: a bound a hair low only costs an exact test.
        cone.min(head) - 1e-9 * (1.0 + self.reach + y0.length() + y1.length())
    }
}

/// The strands minus the balls of radius `r` around `balls` (model frame), as pieces.
pub(crate) fn clip(strands: &[Strand], balls: &[DVec3], r: f64) -> Vec<Piece> {
    let mut out = Vec::new();
    for (i, s) in strands.iter().enumerate() {
        let d = s.b - s.a;
        let dd = d.length_squared();
        let mut cut: Vec<(f64, f64)> = Vec::new();
        for &c in balls {
            let o = s.a - c;
            // |o + t d|² ≤ r²
            let (qa, qb, qc) = (dd, 2.0 * o.dot(d), o.length_squared() - r * r);
            if qa <= 0.0 {
                if qc <= 0.0 {
                    cut.push((0.0, 1.0));
                }
                continue;
            }
            let disc = qb * qb - 4.0 * qa * qc;
            if disc < 0.0 {
                continue;
            }
            let sq = disc.sqrt();
            let (t0, t1) = ((-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa));
            if t1 > 0.0 && t0 < 1.0 {
                cut.push((t0.max(0.0), t1.min(1.0)));
            }
        }
        cut.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut t = 0.0;
        let mut spans = Vec::new();
        for (c0, c1) in cut {
            if c0 > t {
                spans.push((t, c0));
            }
            t = t.max(c1);
        }
        if t < 1.0 {
            spans.push((t, 1.0));
        }
        for (t0, t1) in spans {
            let (a, b) = (s.a + d * t0, s.a + d * t1);
            out.push(Piece { strand: i, a, b, lo: a.min(b), hi: a.max(b), rho: a.length().max(b.length()) });
        }
    }
    out
}

/// `check`'s rule for an extruding move from `p` to `q` at axis `w`: the moving clearance
/// ball, the platform at the strand's lower end, the drawn part, and the strands printed
/// before; the earliest strand contact and the platform contact.
pub(crate) fn extrude_hits(noz: &ForgivenNozzle, w: DVec3, p: DVec3, q: DVec3, strands: &[Strand]) -> Vec<Found> {
    let mut out = Vec::new();
    let mut best: Option<Found> = None;
    let mut keep = |f: Found| {
        if best.is_none_or(|b| f.instant < b.instant) {
            best = Some(f);
        }
    };
    let (nlo, nhi) = noz.bounds(w);
    let (lo, hi) = (p.min(q) + nlo, p.max(q) + nhi);
    for (i, s) in strands.iter().enumerate() {
        let (slo, shi) = (s.a.min(s.b), s.a.max(s.b));
        if shi.cmplt(lo).any() || slo.cmpgt(hi).any() {
            continue;
        }
        if let Some(r) = noz.reach_segment(w, p, q, s.a, s.b) {
            keep(Found { contact: Contact::Strand(i), instant: r.s, point: s.a + (s.b - s.a) * r.u });
        }
    }
    if let Some(r) = noz.reach_self(w, p, q) {
        keep(Found { contact: Contact::Drawn, instant: 1.0, point: q + r.y });
    }
    out.extend(best);
    if let Some((dz, y, _)) = noz.lowest_point(w) {
        let (tip, s) = if p.z <= q.z { (p, 0.0) } else { (q, 1.0) };
        if tip.z + dz < 0.0 {
            out.push(Found { contact: Contact::Platform, instant: s, point: tip + y });
        }
    }
    out
}

/// A non-extruding move at a fixed pose: the tip from `p` to `q` along axis `w`, against
/// the pieces, exactly (`noz` has zero clearance). The earliest contact.
pub(crate) fn fixed_hit(noz: &ForgivenNozzle, w: DVec3, p: DVec3, q: DVec3, pieces: &[Piece]) -> Option<Found> {
    let (nlo, nhi) = noz.bounds(w);
    let (lo, hi) = (p.min(q) + nlo, p.max(q) + nhi);
    let mut best: Option<Found> = None;
    for pc in pieces {
        if pc.hi.cmplt(lo).any() || pc.lo.cmpgt(hi).any() {
            continue;
        }
        if let Some(r) = noz.reach_segment(w, p, q, pc.a, pc.b) {
            if best.is_none_or(|b| r.s < b.instant) {
                best = Some(Found { contact: Contact::Strand(pc.strand), instant: r.s, point: pc.a + (pc.b - pc.a) * r.u });
            }
        }
    }
    best
}

/// Counters of the sampling work, for the report.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Work {
    /// Distance bounds evaluated.
    pub(crate) bounds: usize,
    /// Exact nozzle-versus-piece tests at a sampled instant.
    pub(crate) exact: usize,
}

/// A move that turns the platform, against the pieces: each piece is visited at instants
/// chosen by its own distance bound (it cannot move relative to the nozzle by more than
/// |Δm| + ρ·(|Δb| + |Δc|) over the move), tested exactly where the bound allows contact,
/// and then revisited after [`SIM_STEP_MM`] of relative motion. The earliest contact.
pub(crate) fn turn_hit(noz: &ForgivenNozzle, dims: &Dims, pivot: DVec3, j0: Joint, j1: Joint, pieces: &[Piece], work: &mut Work) -> Option<Found> {
    let dm = (j1.m - j0.m).length();
    let dth = (j1.b - j0.b).abs() + (j1.c - j0.c).abs();
    let mut heap: BinaryHeap<Reverse<(u64, usize)>> = BinaryHeap::new();
    let mut cached: Option<(f64, DVec3, DVec3)> = None;
    let mut pose = |tau: f64| -> (DVec3, DVec3) {
        match cached {
            Some((t, tip, w)) if t == tau => (tip, w),
            _ => {
                let (tip, w) = j0.lerp(j1, tau).model(pivot);
                cached = Some((tau, tip, w));
                (tip, w)
            }
        }
    };
    for i in 0..pieces.len() {
        heap.push(Reverse((0f64.to_bits(), i)));
    }
    while let Some(Reverse((bits, i))) = heap.pop() {
        let tau = f64::from_bits(bits);
        let pc = &pieces[i];
        let v = dm + pc.rho * dth;
        let (tip, w) = pose(tau);
        work.bounds += 1;
        let d = dims.distance_bound(tip, w, pc.a, pc.b);
        let far = d >= SIM_STEP_MM;
        let advance = if far {
            d
        } else {
            work.exact += 1;
            if let Some(r) = noz.reach_segment(w, tip, tip, pc.a, pc.b) {
                return Some(Found { contact: Contact::Strand(pc.strand), instant: tau, point: pc.a + (pc.b - pc.a) * r.u });
            }
            SIM_STEP_MM
        };
        if tau >= 1.0 || v <= 0.0 {
            continue;
        }
        let next = tau + advance / v;
        if far && next >= 1.0 {
            continue;
        }
        heap.push(Reverse((next.min(1.0).to_bits(), i)));
    }
    None
}

/// Whether the nozzle (zero clearance) reaches below the platform plane during a
/// non-extruding move, except within the fixed balls of radius `ball_r` around `balls`:
/// at an instant the points of the nozzle within `ball_r − δ` of the tip are excused, δ
/// the tip's distance from the nearest ball centre (that smaller ball lies inside the
/// fixed one, so the test is never laxer than the rule). Sampled by speed bounds: a
/// nozzle point x (machine) has model height (x − pivot)·n with n = R_B(b)·Z the platform
/// normal, so C never moves it and it changes by at most |Δm| + (|m − pivot| + reach)·|Δb|
/// over the move; the excused ball shrinks (lowering the lowest point by as much) only
/// while the tip is within `ball_r` of a centre, at most as fast as the tip moves,
/// |Δm| + |m − pivot|·(|Δb| + |Δc|).
pub(crate) fn platform_hit(noz: &ForgivenNozzle, dims: &Dims, pivot: DVec3, j0: Joint, j1: Joint, ball_r: f64, balls: &[DVec3]) -> Option<Found> {
    let mut nz = noz.clone();
    nz.clearance = 0.0;
    let dm = (j1.m - j0.m).length();
    let dth = (j1.b - j0.b).abs() + (j1.c - j0.c).abs();
    if dth == 0.0 {
        let ((t0, w), (t1, _)) = (j0.model(pivot), j1.model(pivot));
        match nz.lowest_point(w) {
            Some((dz, ..)) if t0.z.min(t1.z) + dz >= 0.0 => return None,
            None => return None,
            _ => {}
        }
    }
    let rmax = (j0.m - pivot).length().max((j1.m - pivot).length());
    let v_height = dm + (j1.b - j0.b).abs() * (rmax + dims.reach);
    let v_tip = dm + dth * rmax;
    let mut tau: f64 = 0.0;
    loop {
        let (tip, w) = j0.lerp(j1, tau).model(pivot);
        let delta = balls.iter().map(|c| c.distance(tip)).fold(f64::INFINITY, f64::min);
        nz.clearance = (ball_r - delta).max(0.0);
        let mut advance = SIM_STEP_MM;
        if let Some((dz, y, _)) = nz.lowest_point(w) {
            let g = tip.z + dz;
            if g < 0.0 {
                return Some(Found { contact: Contact::Platform, instant: tau, point: tip + y });
            }
            advance = advance.max(g);
        }
        let v = if delta < ball_r { v_height + v_tip } else { v_height };
        if tau >= 1.0 || v <= 0.0 {
            return None;
        }
        tau = (tau + advance / v).min(1.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::printer::Printer;

    /// Distance of (a, r) to N's profile polygon, by brute force on a fine grid of its
    /// boundary.
    fn profile_distance(d: &Dims, a: f64, r: f64) -> f64 {
        let inside = (a >= 0.0 && a <= d.cone && r <= a * d.sin / d.cos) || (a >= d.cone && a <= d.head_top && r <= d.radius);
        if inside {
            return 0.0;
        }
        let rim = d.cone * d.sin / d.cos;
        let poly = [(0.0, 0.0), (d.cone, rim), (d.cone, d.radius), (d.head_top, d.radius), (d.head_top, 0.0)];
        let mut best = f64::INFINITY;
        for k in 0..poly.len() {
            let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
            let (dx, dy) = (q.0 - p.0, q.1 - p.1);
            let l2 = dx * dx + dy * dy;
            let t = if l2 > 0.0 { (((a - p.0) * dx + (r - p.1) * dy) / l2).clamp(0.0, 1.0) } else { 0.0 };
            best = best.min((a - p.0 - t * dx).hypot(r - p.1 - t * dy));
        }
        best
    }

    #[test]
    fn the_distance_bound_never_exceeds_the_distance() {
        let d = Dims::new(&Printer::default().nozzle);
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut tight = 0;
        for _ in 0..4000 {
            let w = DVec3::new(rnd(), rnd(), rnd()).normalize_or(DVec3::Z);
            let tip = DVec3::new(rnd(), rnd(), rnd()) * 5.0;
            let scale = if rnd() > 0.0 { 30.0 } else { 200.0 };
            let (p0, p1) = (tip + DVec3::new(rnd(), rnd(), rnd()) * scale, tip + DVec3::new(rnd(), rnd(), rnd()) * scale);
            let bound = d.distance_bound(tip, w, p0, p1);
            let mut dist = f64::INFINITY;
            for k in 0..=2000 {
                let x = p0 + (p1 - p0) * (k as f64 / 2000.0) - tip;
                let a = x.dot(w);
                dist = dist.min(profile_distance(&d, a, (x - w * a).length()));
            }
            assert!(bound <= dist + 1e-9, "bound {bound} > distance {dist}: tip {tip} w {w} {p0} {p1}");
            if bound > 0.5 * dist {
                tight += 1;
            }
        }
        assert!(tight > 2000, "the bound is too loose to be useful: {tight} of 4000 within a factor 2");
    }

    /// A small xorshift generator of numbers in [-1, 1).
    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut x = seed;
        move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    /// Turning moves against a few strands: whenever dense sampling (4000 instants) finds
    /// a strand 0.05 mm deep inside the nozzle (a nozzle forgiven by 0.05 mm instead of
    /// 0.01), the adaptive sampling finds a contact too; and it finds none on moves where
    /// dense sampling with the test's own nozzle finds none and the bound keeps every
    /// piece away.
    #[test]
    fn turn_sampling_finds_what_dense_sampling_finds() {
        let p = Printer::default();
        let noz = {
            let mut n = ForgivenNozzle::new(&p.nozzle);
            n.clearance = 0.0;
            n
        };
        let deep = {
            let mut n = ForgivenNozzle::with_graze(&p.nozzle, 0.05, 0.05);
            n.clearance = 0.0;
            n
        };
        let dims = Dims::new(&p.nozzle);
        let mut r = rng(0x51ab_2c3d);
        let (mut hits, mut agreed) = (0, 0);
        for case in 0..300 {
            let strands: Vec<Strand> = (0..4)
                .map(|i| {
                    let a = DVec3::new(r() * 30.0, r() * 30.0, (r() + 1.0) * 20.0);
                    Strand { step: i, edge: i, a, b: a + DVec3::new(r(), r(), r()) * 12.0 }
                })
                .collect();
            let pieces = clip(&strands, &[], 1.0);
            let pivot = DVec3::new(r() * 5.0, r() * 5.0, r() * 5.0);
            let m = DVec3::new(r() * 25.0, r() * 25.0, (r() + 1.2) * 25.0);
            let j0 = Joint { m, b: r() * 0.8, c: r() * 3.0 };
            let j1 = Joint { m: m + DVec3::new(r(), r(), r()) * if case % 2 == 0 { 0.0 } else { 10.0 }, b: r() * 0.8, c: r() * 3.0 };
            let mut work = Work::default();
            let found = turn_hit(&noz, &dims, pivot, j0, j1, &pieces, &mut work);
            let dense = (0..=4000).any(|k| {
                let (tip, w) = j0.lerp(j1, k as f64 / 4000.0).model(pivot);
                pieces.iter().any(|pc| deep.reach_segment(w, tip, tip, pc.a, pc.b).is_some())
            });
            if dense {
                hits += 1;
                assert!(found.is_some(), "case {case}: dense sampling finds a deep contact, the adaptive sampling none");
            }
            if let Some(f) = found {
                // The contact reported is real at its instant.
                let (tip, w) = j0.lerp(j1, f.instant).model(pivot);
                let Contact::Strand(i) = f.contact else { panic!() };
                assert!(noz.reach_segment(w, tip, tip, strands[i].a, strands[i].b).is_some(), "case {case}");
                agreed += 1;
            }
        }
        assert!(hits > 30 && agreed >= hits && agreed < 300, "a useful mix: {hits} deep, {agreed} found");
    }

    /// The platform sampler against dense sampling, on turns near the plane with balls.
    #[test]
    fn platform_sampling_finds_what_dense_sampling_finds() {
        let p = Printer::default();
        let noz = ForgivenNozzle::new(&p.nozzle);
        let mut deep = ForgivenNozzle::with_graze(&p.nozzle, 0.05, 0.05);
        let dims = Dims::new(&p.nozzle);
        let mut r = rng(0x7777_1234);
        let mut hits = 0;
        for case in 0..400 {
            let pivot = DVec3::new(r() * 5.0, r() * 5.0, r() * 5.0);
            let m = DVec3::new(r() * 30.0, r() * 30.0, r() * 8.0 + 6.0);
            let j0 = Joint { m, b: r() * 1.2, c: r() * 3.0 };
            let j1 = Joint { m: m + DVec3::new(r(), r(), r()) * 8.0, b: r() * 1.2, c: r() * 3.0 };
            let balls = [j0.model(pivot).0 + DVec3::new(r(), r(), r()) * 0.5];
            let found = platform_hit(&noz, &dims, pivot, j0, j1, 1.01, &balls);
            let dense = (0..=4000).any(|k| {
                let (tip, w) = j0.lerp(j1, k as f64 / 4000.0).model(pivot);
                let delta = balls[0].distance(tip);
                deep.clearance = (1.01 - delta - 0.05).max(0.0);
                deep.lowest_point(w).is_some_and(|(dz, ..)| tip.z + dz < -0.05)
            });
            if dense {
                hits += 1;
                assert!(found.is_some(), "case {case}: dense sampling goes below the platform, the adaptive sampling not");
            }
            if let Some(f) = found {
                assert!(f.point.z < 0.0, "case {case}: {:?}", f.point);
            }
        }
        assert!(hits > 40 && hits < 360, "a useful mix: {hits} of 400 below");
    }

    #[test]
    fn clipping_removes_the_balls() {
        let s = [Strand { step: 0, edge: 0, a: DVec3::ZERO, b: DVec3::new(10.0, 0.0, 0.0) }];
        let p = clip(&s, &[DVec3::ZERO, DVec3::new(5.0, 0.0, 0.0)], 1.0);
        assert_eq!(p.len(), 2);
        assert!((p[0].a.x - 1.0).abs() < 1e-12 && (p[0].b.x - 4.0).abs() < 1e-12);
        assert!((p[1].a.x - 6.0).abs() < 1e-12 && (p[1].b.x - 10.0).abs() < 1e-12);
        assert!(clip(&s, &[DVec3::new(5.0, 0.0, 0.0)], 6.0).is_empty());
        assert_eq!(clip(&s, &[DVec3::new(5.0, 3.0, 0.0)], 1.0).len(), 1);
    }
}
