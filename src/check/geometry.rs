//! `check`'s own exact geometry: the forgiven nozzle volume, the nozzle swept along a
//! segment against another segment, and the nozzle's lowest point for the platform test.
//! Knows nothing of schedules, steps or edge indices, and shares no code with the
//! planner's kernels (`geom`, `collide`).
//!
//! # The forgiven nozzle
//!
//! The nozzle N(ω, t) of ARCHITECTURE.md ("Printing frame and nozzle") has a cone (apex at the tip t, half-angle α, axial length L)
//! and a head cylinder (radius R, axial range [L, L + H]); points within the tip clearance c
//! of the tip never count. `check` forgives grazing contact by testing a slightly smaller
//! closed volume N′, with g = [`CHECK_GRAZE_MM`] and γ = [`CHECK_GRAZE_DEG`]:
//!
//! - cone `K`: 0 ≤ a ≤ L − g and angle(y, ω) ≤ α − γ (the cone length and half-angle shrunk);
//! - neck `J`: L − g ≤ a ≤ L + g, angle(y, ω) ≤ α − γ and r ≤ R − g (keeps the join of
//!   cone and head solid, so that shrinking does not open a gap across the nozzle);
//! - head `C`: L + g ≤ a ≤ L + H − g and r ≤ R − g (head radius shrunk, and its two flat
//!   faces moved inwards by g);
//! - tip clearance grown to c + g.
//!
//! Here y = x − t, a = y·ω and r = |y − aω|. Every point of N′ farther than c + g from the
//! tip lies strictly inside N and outside its clearance ball, so a plan whose nozzle only
//! touches printed strands passes, while any penetration deeper than about g (or γ) is
//! found. (Moving the head's bottom face up rather than down, unlike a plain "shorter
//! cone", is what makes N′ ⊂ N: the bottom annulus of the head is a real face of N.) A head
//! thinner than 2g is dropped.
//!
//! # Exactness of the segment test
//!
//! For a fixed ω, the differences y = x − t with t on the moving segment A = [p, q] and x on
//! a printed segment B = [b0, b1] form the parallelogram P = {y0 + u·e + s·f : u, s ∈ [0,1]}
//! with y0 = b0 − p, e = b1 − b0, f = p − q (so s is the tip parameter along A and u the
//! point parameter along B). A collision with B exists iff some y ∈ P ∩ N′ has |y| > c + g.
//! N′ is a union of three closed convex pieces Q, so the test is, per piece: is
//! max { |y| : y ∈ P ∩ Q } > c + g? |y|² is convex and P ∩ Q compact and convex, so the
//! maximum is attained on the relative boundary of P ∩ Q, which is made of pieces of P's
//! four edges, of lines where P's plane Π meets Q's flat faces, and of conics where Π meets
//! Q's cone or cylinder surface. Along a line |y|² is convex, so a maximum on a line piece is
//! at its ends. On the cone surface |y| = a / cos(α − γ), and on the cylinder surface
//! |y|² = a² + (R − g)², so a maximum inside a conic arc is a maximum of the axial coordinate
//! a along the conic; by the conic's mirror symmetry in the plane spanned by ω and Π's normal
//! n, such a point lies on the line Λ = Π ∩ span(n, ω) (when Π ⊥ ω, a is constant on Π and
//! every point of the circle is a maximum: two points on it are taken, on lines through its
//! centre). Hence the maximiser is among finitely many candidates, each a root of at most a
//! quadratic along a line of the (u, s) square:
//!
//! 1. P's four corners;
//! 2. P's four edges crossed with each flat face, the cone and the cylinder of Q;
//! 3. the lines {a = a0} of Π, for each flat face a0 and the cone/cylinder crossing circle
//!    a0 = (R − g)·cot(α − γ), crossed with the cone and the cylinder (the circles where Q's
//!    surfaces meet, cut by Π);
//! 4. Λ, and the two lines through the circle centre of item 3's axial case, crossed with
//!    the cone and the cylinder.
//!
//! Every candidate is a (u, s) in the unit square (clamped within
//! [`CHECK_ROUNDING_PARAM`]), so it is a genuine point of P; it is kept when it lies in Q
//! within [`CHECK_ROUNDING_MM`]. Extra candidates can never cause a false alarm, and the
//! list contains the true maximiser, so the test is exact up to those rounding allowances.
//! Degenerate P needs no special case: for parallel segments, or a zero-length one, P is a
//! segment or a point, covered by its (coincident) edges and corners, and the lines of
//! items 3–4 that are undefined are skipped. Self-collision is the same test with
//! P = [0, p − q] (the drawn part seen from the last tip position, which is the worst one).
//!
//! # The platform test
//!
//! N′ is a solid of revolution about ω, so the lowest z of N′ ∖ ball(c + g) is the minimum of
//! the linear function a·ω_z − r·√(1 − ω_z²) over each piece's (a, r) profile polygon minus
//! the disc a² + r² < (c + g)²: attained at a polygon corner outside the disc, where a
//! polygon side crosses the circle, or at the circle's own minimum point. The lowest tip
//! position is an end of the segment.

use glam::DVec3;

use crate::printer::Nozzle;
use crate::tolerance::{CHECK_GRAZE_DEG, CHECK_GRAZE_MM, CHECK_ROUNDING_MM, CHECK_ROUNDING_PARAM};

/// Which convex piece of the forgiven nozzle a point is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PieceKind {
    /// The cone at the tip.
    Cone,
    /// The thin join where the cone meets the head.
    Neck,
    /// The head cylinder.
    Head,
}

impl PieceKind {
    /// A word for messages.
    pub(crate) fn name(self) -> &'static str {
        match self {
            PieceKind::Cone => "cone",
            PieceKind::Neck => "cone-to-head join",
            PieceKind::Head => "head",
        }
    }
}

/// One closed convex piece of the forgiven nozzle, in the nozzle frame:
/// `a_lo ≤ a ≤ a_hi`, `r ≤ radius` (when set), `r·cos β ≤ a·sin β` (when a cone, β its
/// half-angle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Piece {
    pub(crate) kind: PieceKind,
    pub(crate) a_lo: f64,
    pub(crate) a_hi: f64,
    pub(crate) radius: Option<f64>,
    /// (sin β, cos β) of the cone half-angle β.
    pub(crate) cone: Option<(f64, f64)>,
}

impl Piece {
    /// Whether `y` (relative to the tip) is in the piece, within [`CHECK_ROUNDING_MM`].
    pub(crate) fn contains(&self, y: DVec3, w: DVec3) -> bool {
        let tol = CHECK_ROUNDING_MM;
        let a = y.dot(w);
        if a < self.a_lo - tol || a > self.a_hi + tol {
            return false;
        }
        let r = (y - w * a).length();
        if let Some(rho) = self.radius {
            if r > rho + tol {
                return false;
            }
        }
        if let Some((sb, cb)) = self.cone {
            if r * cb - a * sb > tol {
                return false;
            }
        }
        true
    }

    /// Largest r of the piece at axial coordinate `a` (inside `a_lo..=a_hi`).
    fn r_max(&self, a: f64) -> f64 {
        let mut r = f64::INFINITY;
        if let Some(rho) = self.radius {
            r = r.min(rho);
        }
        if let Some((sb, cb)) = self.cone {
            r = r.min((a * sb / cb).max(0.0));
        }
        r
    }

    /// The profile polygon in the (a, r) half-plane, counter-clockwise.
    fn profile(&self) -> Vec<(f64, f64)> {
        let mut v = vec![(self.a_lo, 0.0), (self.a_hi, 0.0), (self.a_hi, self.r_max(self.a_hi))];
        if let (Some(rho), Some((sb, cb))) = (self.radius, self.cone) {
            if sb > 0.0 {
                let a_star = rho * cb / sb;
                if a_star > self.a_lo && a_star < self.a_hi {
                    v.push((a_star, rho));
                }
            }
        }
        v.push((self.a_lo, self.r_max(self.a_lo)));
        v
    }
}

/// The forgiven nozzle N′ of the module docs: up to three pieces and the grown clearance.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ForgivenNozzle {
    pub(crate) pieces: Vec<Piece>,
    /// Grown tip clearance c + g, mm.
    pub(crate) clearance: f64,
}

/// Where a nozzle piece reaches a segment: the farthest point from the tip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Reach {
    /// Parameter of the printed point along its segment (0..1).
    pub(crate) u: f64,
    /// Parameter of the tip along the moving segment (0..1).
    pub(crate) s: f64,
    /// The point relative to the tip.
    pub(crate) y: DVec3,
    /// The piece it is in.
    pub(crate) piece: PieceKind,
}

impl ForgivenNozzle {
    /// N′ for `nozzle` with the crate's grazing allowances.
    pub(crate) fn new(nozzle: &Nozzle) -> ForgivenNozzle {
        ForgivenNozzle::with_graze(nozzle, CHECK_GRAZE_MM, CHECK_GRAZE_DEG)
    }

    /// N′ for `nozzle` shrunk by `graze_mm` and `graze_deg` (zero gives N itself, closed).
    pub(crate) fn with_graze(nozzle: &Nozzle, graze_mm: f64, graze_deg: f64) -> ForgivenNozzle {
        let g = graze_mm.max(0.0);
        let half = (nozzle.cone_half_angle_deg - graze_deg.max(0.0)).clamp(0.0, 89.999_999).to_radians();
        let cone = Some(half.sin_cos());
        let l = nozzle.cone_length_mm.max(0.0);
        let h = nozzle.head_height_mm.max(0.0);
        let rho = nozzle.head_radius_mm - g;
        let a1 = (l - g).max(0.0);
        let mut pieces = Vec::with_capacity(3);
        if a1 > 0.0 {
            pieces.push(Piece { kind: PieceKind::Cone, a_lo: 0.0, a_hi: a1, radius: None, cone });
        }
        if h > 2.0 * g && rho > 0.0 {
            pieces.push(Piece { kind: PieceKind::Neck, a_lo: a1, a_hi: l + g, radius: Some(rho), cone });
            pieces.push(Piece { kind: PieceKind::Head, a_lo: l + g, a_hi: l + h - g, radius: Some(rho), cone: None });
        }
        ForgivenNozzle { pieces, clearance: nozzle.tip_clearance_mm.max(0.0) + g }
    }

    /// An axis-aligned box around N′ at orientation `w`, relative to the tip: every point
    /// y of N′ has `lo ≤ y ≤ hi` componentwise. Conservative (pieces bounded by cylinders).
    pub(crate) fn bounds(&self, w: DVec3) -> (DVec3, DVec3) {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for p in &self.pieces {
            let rho = p.r_max(p.a_hi);
            let side = (DVec3::ONE - w * w).max(DVec3::ZERO).to_array().map(f64::sqrt);
            let side = DVec3::from(side) * rho;
            let ends = [w * p.a_lo, w * p.a_hi];
            lo = lo.min(ends[0].min(ends[1]) - side);
            hi = hi.max(ends[0].max(ends[1]) + side);
        }
        if self.pieces.is_empty() {
            return (DVec3::ZERO, DVec3::ZERO);
        }
        let slack = DVec3::splat(1e-6);
        (lo - slack, hi + slack)
    }

    /// Does N′ at orientation `w` (unit) reach a point y = y0 + u·e + s·f (u, s in 0..1,
    /// the parallelogram of the module docs) with |y| > clearance? If so, the farthest such
    /// point over all pieces.
    pub(crate) fn reach_parallelogram(&self, w: DVec3, y0: DVec3, e: DVec3, f: DVec3) -> Option<Reach> {
        let c2 = self.clearance * self.clearance;
        let mut best: Option<(f64, Reach)> = None;
        for piece in &self.pieces {
            if let Some(r) = farthest_in_piece(piece, w, y0, e, f) {
                let n2 = r.y.length_squared();
                if n2 > c2 && best.is_none_or(|(b, _)| n2 > b) {
                    best = Some((n2, r));
                }
            }
        }
        best.map(|(_, r)| r)
    }

    /// Does the nozzle moving from `p` to `q` at orientation `w` reach segment [b0, b1]?
    /// The reach gives `s` along [p, q] and `u` along [b0, b1].
    pub(crate) fn reach_segment(&self, w: DVec3, p: DVec3, q: DVec3, b0: DVec3, b1: DVec3) -> Option<Reach> {
        self.reach_parallelogram(w, b0 - p, b1 - b0, p - q)
    }

    /// Does the nozzle at the end `q` of a strand drawn from `p` reach the strand itself?
    /// The reach gives `u` along [q, p] (0 at q) and `s = 1`.
    pub(crate) fn reach_self(&self, w: DVec3, p: DVec3, q: DVec3) -> Option<Reach> {
        self.reach_parallelogram(w, DVec3::ZERO, p - q, DVec3::ZERO).map(|r| Reach { s: 1.0, ..r })
    }

    /// The lowest z-offset (relative to the tip) of a point of N′ at orientation `w` (unit)
    /// beyond the clearance, and that point relative to the tip. None when N′ lies within
    /// the clearance ball.
    pub(crate) fn lowest_point(&self, w: DVec3) -> Option<(f64, DVec3, PieceKind)> {
        let wz = w.z.clamp(-1.0, 1.0);
        let sz = (1.0 - wz * wz).max(0.0).sqrt();
        let c = self.clearance;
        let value = |a: f64, r: f64| a * wz - r * sz;
        let mut best: Option<(f64, f64, f64, PieceKind)> = None;
        let mut take = |a: f64, r: f64, kind: PieceKind| {
            if !(a.is_finite() && r.is_finite()) || a * a + r * r < c * c * (1.0 - 1e-12) {
                return;
            }
            let v = value(a, r);
            if best.is_none_or(|(b, ..)| v < b) {
                best = Some((v, a, r, kind));
            }
        };
        for piece in &self.pieces {
            let poly = piece.profile();
            for (i, &(a0, r0)) in poly.iter().enumerate() {
                take(a0, r0, piece.kind);
                let (a1, r1) = poly[(i + 1) % poly.len()];
                let (da, dr) = (a1 - a0, r1 - r0);
                for t in quadratic_roots(da * da + dr * dr, 2.0 * (a0 * da + r0 * dr), a0 * a0 + r0 * r0 - c * c) {
                    if t.is_finite() && (-CHECK_ROUNDING_PARAM..=1.0 + CHECK_ROUNDING_PARAM).contains(&t) {
                        let t = t.clamp(0.0, 1.0);
                        take(a0 + t * da, r0 + t * dr, piece.kind);
                    }
                }
            }
            // The circle's own lowest point, when inside the profile.
            let (a, r) = (-c * wz, c * sz);
            if a >= piece.a_lo - CHECK_ROUNDING_MM && a <= piece.a_hi + CHECK_ROUNDING_MM && r <= piece.r_max(a.clamp(piece.a_lo, piece.a_hi)) + CHECK_ROUNDING_MM {
                take(a, r, piece.kind);
            }
        }
        let (v, a, r, kind) = best?;
        // The downhill direction perpendicular to w.
        let down = DVec3::Z - w * wz;
        let side = if down.length() > 1e-12 { -down.normalize() } else { w.any_orthonormal_vector() };
        Some((v, w * a + side * r, kind))
    }
}

/// The farthest point from the origin of P ∩ `piece` (module docs), or None when they do
/// not meet.
fn farthest_in_piece(piece: &Piece, w: DVec3, y0: DVec3, e: DVec3, f: DVec3) -> Option<Reach> {
    // Cheap exact rejection on the axial range of P.
    let (aw, ew, fw) = (y0.dot(w), e.dot(w), f.dot(w));
    let a_min = aw + ew.min(0.0) + fw.min(0.0);
    let a_max = aw + ew.max(0.0) + fw.max(0.0);
    if a_max < piece.a_lo - CHECK_ROUNDING_MM || a_min > piece.a_hi + CHECK_ROUNDING_MM {
        return None;
    }
    let mut s = Search { piece, w, y0, e, f, best: None };
    for (u, v) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
        s.consider(u, v);
    }
    // P's edges.
    s.on_line(0.0, 0.0, 1.0, 0.0);
    s.on_line(0.0, 1.0, 1.0, 0.0);
    s.on_line(0.0, 0.0, 0.0, 1.0);
    s.on_line(1.0, 0.0, 0.0, 1.0);
    // Level lines a = a0 of Π: flat faces and the cone/cylinder crossing circle.
    let crossing = match (piece.radius, piece.cone) {
        (Some(rho), Some((sb, cb))) if sb > 0.0 => rho * cb / sb,
        _ => f64::NAN,
    };
    for a0 in [piece.a_lo, piece.a_hi, crossing] {
        s.on_implicit_line(ew, fw, a0 - aw);
    }
    // Λ = Π ∩ span(n, w): the conics' axis of symmetry.
    let m = e.cross(f).cross(w);
    s.on_implicit_line(m.dot(e), m.dot(f), -m.dot(y0));
    // Lines through the centre of a circular section (Π ⊥ w).
    s.on_implicit_line(e.dot(e), e.dot(f), -e.dot(y0));
    s.on_implicit_line(f.dot(e), f.dot(f), -f.dot(y0));
    s.best.map(|(_, r)| r)
}

/// The candidate search of one piece against one parallelogram.
struct Search<'a> {
    piece: &'a Piece,
    w: DVec3,
    y0: DVec3,
    e: DVec3,
    f: DVec3,
    best: Option<(f64, Reach)>,
}

impl Search<'_> {
    /// Keep (u, s) when it is in the unit square and its point in the piece.
    fn consider(&mut self, u: f64, s: f64) {
        let ok = |v: f64| v.is_finite() && (-CHECK_ROUNDING_PARAM..=1.0 + CHECK_ROUNDING_PARAM).contains(&v);
        if !(ok(u) && ok(s)) {
            return;
        }
        let (u, s) = (u.clamp(0.0, 1.0), s.clamp(0.0, 1.0));
        let y = self.y0 + self.e * u + self.f * s;
        if !self.piece.contains(y, self.w) {
            return;
        }
        let n2 = y.length_squared();
        if self.best.is_none_or(|(b, _)| n2 > b) {
            self.best = Some((n2, Reach { u, s, y, piece: self.piece.kind }));
        }
    }

    /// The line α·u + β·s = γ of the (u, s) plane, crossed with the piece's surfaces.
    fn on_implicit_line(&mut self, alpha: f64, beta: f64, gamma: f64) {
        let n2 = alpha * alpha + beta * beta;
        if !(n2 > 0.0 && n2.is_finite() && gamma.is_finite()) {
            return;
        }
        self.on_line(gamma * alpha / n2, gamma * beta / n2, -beta, alpha);
    }

    /// The line (u0, s0) + τ·(du, ds), crossed with the piece's flat faces, cylinder and
    /// cone.
    fn on_line(&mut self, u0: f64, s0: f64, du: f64, ds: f64) {
        let w = self.w;
        let o = self.y0 + self.e * u0 + self.f * s0;
        let d = self.e * du + self.f * ds;
        let (oa, da) = (o.dot(w), d.dot(w));
        let mut taus = [f64::NAN; 6];
        if da != 0.0 {
            taus[0] = (self.piece.a_lo - oa) / da;
            taus[1] = (self.piece.a_hi - oa) / da;
        }
        let (or, dr) = (o - w * oa, d - w * da);
        if let Some(rho) = self.piece.radius {
            [taus[2], taus[3]] = quadratic_roots(dr.dot(dr), 2.0 * or.dot(dr), or.dot(or) - rho * rho);
        }
        if let Some((sb, cb)) = self.piece.cone {
            let (s2, c2) = (sb * sb, cb * cb);
            [taus[4], taus[5]] = quadratic_roots(s2 * da * da - c2 * dr.dot(dr), 2.0 * (s2 * oa * da - c2 * or.dot(dr)), s2 * oa * oa - c2 * or.dot(or));
        }
        for t in taus {
            self.consider(u0 + t * du, s0 + t * ds);
        }
    }
}

/// Real roots of A·τ² + B·τ + C = 0, numerically stable, NaN where there is none: a linear
/// equation when A = 0, and, when the discriminant is negative, the vertex −B/2A (a
/// near-tangency, harmless as an extra candidate). Nothing for 0 = 0 or non-finite input.
fn quadratic_roots(a: f64, b: f64, c: f64) -> [f64; 2] {
    const NONE: [f64; 2] = [f64::NAN; 2];
    if !(a.is_finite() && b.is_finite() && c.is_finite()) {
        return NONE;
    }
    if a == 0.0 {
        return if b != 0.0 { [-c / b, f64::NAN] } else { NONE };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return [-b / (2.0 * a), f64::NAN];
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q == 0.0 {
        return [0.0, f64::NAN];
    }
    [q / a, c / q]
}

#[cfg(test)]
mod tests;
