//! Nozzle-volume kernels in the nozzle frame: swept nozzle versus segment (exact in the
//! tip position and in the point on the other segment), fixed tip versus segment (the
//! paper's sampled reference), the edge's own drawn part, and the platform.
//!
//! # Method (swept nozzle versus segment)
//! With the tip `t` on segment A and `x` on segment B, the differences `y = x − t` fill
//! the parallelogram P = B ⊖ A (the Minkowski difference of two segments). Printing A
//! collides with B iff P meets the nozzle N (cone ∪ head) outside the clearance ball.
//!
//! * Head: P clipped to the slab `L ≤ z ≤ L + H` is a convex polygon; it meets the
//!   cylinder iff its projection on the xy-plane comes within R of the origin (inside
//!   test, then point-to-edge distances). Exact.
//! * Cone: C = P ∩ {0 ≤ z ≤ L} ∩ cone is compact and convex; the collision exists iff
//!   max |y| over C ≥ c. A convex function attains its maximum over C at an extreme point,
//!   and every extreme point of C is (1) a vertex of the clipped polygon inside the cone,
//!   (2) a crossing of a polygon edge with the cone surface (a quadratic), or (3) a point
//!   of the conic plane(P) ∩ cone surface. On the cone surface |y| = z / cos α, so a
//!   maximiser of type (3) is a stationary point of z along the conic, where the
//!   Lagrange condition reduces to `y_xy ∥ n_xy` (n the plane normal): two closed-form
//!   candidates (a circle point when the plane is horizontal). Every candidate is tested
//!   for membership, so the maximum over candidates is the maximum over C. Exact.

use glam::{DVec2, DVec3};

use super::DirFrame;
use crate::printer::Nozzle;
use crate::tolerance::{KERNEL_SLACK_MM, PLAN_MARGIN_DEG, PLAN_MARGIN_MM, PLATFORM_SLACK_MM};

/// The nozzle volume with everything the kernels need precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NozzleShape {
    /// tan of the cone half-angle.
    pub tan_a: f64,
    /// cos of the cone half-angle.
    pub cos_a: f64,
    /// Cone half-angle, radians.
    pub half_angle: f64,
    /// Cone length L: the cone is `0 ≤ z ≤ cone_len`.
    pub cone_len: f64,
    /// Axial start of the head cylinder (L for the exact nozzle).
    pub head_start: f64,
    /// Axial end of the head cylinder (L + H for the exact nozzle).
    pub head_end: f64,
    /// Head radius R.
    pub head_radius: f64,
    /// Tip clearance c.
    pub clearance: f64,
    /// Distance from the tip beyond which only the head's radius can reach a point (past
    /// the cone's rim and the head's bottom rim, with the kernels' slack): where
    /// [`super::FarHead`] applies.
    pub far_from: f64,
}

impl NozzleShape {
    /// Exactly the nozzle of a profile.
    pub fn new(n: &Nozzle) -> NozzleShape {
        NozzleShape::grown(n, 0.0, 0.0)
    }

    /// The nozzle the planner plans with: grown by [`PLAN_MARGIN_MM`] and
    /// [`PLAN_MARGIN_DEG`] on every side (and the clearance shrunk), so that a plan stays
    /// clear of the true nozzle by that margin and passes checkers that forgive grazing
    /// contact in different ways.
    pub fn planning(n: &Nozzle) -> NozzleShape {
        NozzleShape::grown(n, PLAN_MARGIN_MM, PLAN_MARGIN_DEG)
    }

    fn grown(n: &Nozzle, mm: f64, deg: f64) -> NozzleShape {
        let a = (n.cone_half_angle_deg + deg).to_radians();
        let mut shape = NozzleShape {
            tan_a: a.tan(),
            cos_a: a.cos(),
            half_angle: a,
            cone_len: n.cone_length_mm + mm,
            head_start: (n.cone_length_mm - mm).max(0.0),
            head_end: n.cone_length_mm + n.head_height_mm + mm,
            head_radius: n.head_radius_mm + mm,
            clearance: (n.tip_clearance_mm - mm).max(0.0),
            far_from: 0.0,
        };
        let s = KERNEL_SLACK_MM;
        let r = shape.head_radius + s;
        let start = (shape.head_start - s).max(0.0);
        let cone_z = shape.cone_len + s;
        let cone_far = (cone_z * cone_z + (shape.tan_a * cone_z + s).powi(2)).sqrt();
        let near = (start * start + r * r).sqrt().max(cone_far).max(shape.clearance);
        shape.far_from = near * (1.0 + crate::tolerance::CULL_WIDEN) + crate::tolerance::CULL_WIDEN;
        shape
    }

    /// How far below the tip (in world z) the nozzle can reach along any orientation of
    /// the upper hemisphere, with the kernels' slack: a segment whose every point lies
    /// deeper than this below every tip position is never hit. A head point along ω is
    /// a·ω + r with a ≥ 0 and r ⊥ ω, so its height is at least −|r|, and |r| is at most
    /// the head's radius or the cone's rim radius.
    pub fn depth_below_tip(&self) -> f64 {
        let s = KERNEL_SLACK_MM;
        let rim = (self.head_radius + s).max(self.tan_a * (self.cone_len + s) + s);
        (rim + 2.0 * s) * (1.0 + crate::tolerance::CULL_WIDEN) + crate::tolerance::CULL_WIDEN
    }

    /// Farthest distance of any nozzle point from the tip.
    pub fn reach(&self) -> f64 {
        let top = self.head_end;
        let cone_rim = self.cone_len / self.cos_a;
        (top * top + self.head_radius * self.head_radius).sqrt().max(cone_rim)
    }
    /// Whether world vector `y` (from the tip) is in the closed nozzle along unit `w`,
    /// beyond the clearance, given `yy = |y|²`. One dot product: the culling's inner test.
    #[inline]
    pub fn contains_along(&self, w: DVec3, y: DVec3, yy: f64) -> bool {
        let a = w.dot(y);
        let r2 = (yy - a * a).max(0.0);
        if a >= self.head_start && a <= self.head_end && r2 <= self.head_radius * self.head_radius {
            return true;
        }
        a >= 0.0 && a <= self.cone_len && yy >= self.clearance * self.clearance && r2 <= self.tan_a * self.tan_a * a * a
    }

    /// Whether local point `y` (nozzle frame) is in the closed nozzle, beyond the clearance.
    #[inline]
    pub fn contains_local(&self, y: DVec3) -> bool {
        let s = KERNEL_SLACK_MM;
        if y.z < -s || y.z > self.head_end + s {
            return false;
        }
        if y.length_squared() < self.clearance * self.clearance - s {
            return false;
        }
        let r2 = y.x * y.x + y.y * y.y;
        if y.z >= self.head_start - s && y.z <= self.head_end + s {
            let rr = self.head_radius + s;
            if r2 <= rr * rr {
                return true;
            }
        }
        if y.z <= self.cone_len + s {
            let rr = (self.tan_a * y.z + s).max(0.0);
            return r2 <= rr * rr;
        }
        false
    }
}

/// `i` modulo `n` for `i ≤ n`: the next vertex of a polygon without an integer division
/// (the kernels' loops are hot).
#[inline(always)]
fn wrap(i: usize, n: usize) -> usize {
    if i >= n {
        i - n
    } else {
        i
    }
}

/// A small convex polygon in the nozzle frame (at most 8 vertices: a parallelogram
/// clipped by two planes).
#[derive(Clone, Copy)]
struct Poly {
    v: [DVec3; 8],
    n: usize,
}

impl Poly {
    fn clip_z(&self, z0: f64, z1: f64) -> Poly {
        let a = self.clip(z0, true);
        a.clip(z1, false)
    }
    /// Keeps the part with z ≥ k (`above`) or z ≤ k.
    fn clip(&self, k: f64, above: bool) -> Poly {
        let mut out = Poly { v: [DVec3::ZERO; 8], n: 0 };
        if self.n == 0 {
            return out;
        }
        let inside = |p: &DVec3| if above { p.z >= k } else { p.z <= k };
        for i in 0..self.n {
            let p = self.v[i];
            let q = self.v[wrap(i + 1, self.n)];
            let (ip, iq) = (inside(&p), inside(&q));
            if ip && out.n < 8 {
                out.v[out.n] = p;
                out.n += 1;
            }
            if ip != iq && out.n < 8 {
                let t = (k - p.z) / (q.z - p.z);
                let mut x = p + (q - p) * t;
                x.z = k;
                out.v[out.n] = x;
                out.n += 1;
            }
        }
        out
    }
}

/// Does printing segment A = `[a0, a1]` with the nozzle along `f.w` hit segment
/// B = `[b0, b1]` for some tip position on A? All points in world coordinates.
#[inline]
pub fn collides_swept_nozzle_segment(shape: &NozzleShape, f: &DirFrame, a0: DVec3, a1: DVec3, b0: DVec3, b1: DVec3) -> bool {
    // The parallelogram's corners in cyclic order.
    let corners = [f.local(b0 - a0), f.local(b1 - a0), f.local(b1 - a1), f.local(b0 - a1)];
    collides_nozzle_polygon(shape, &corners)
}

/// Does the nozzle with its tip fixed at `tip` hit segment `[b0, b1]`? (The paper's
/// per-sample test; used by the sampled reference mode.)
#[inline]
pub fn collides_nozzle_segment(shape: &NozzleShape, f: &DirFrame, tip: DVec3, b0: DVec3, b1: DVec3) -> bool {
    let corners = [f.local(b0 - tip), f.local(b1 - tip)];
    collides_nozzle_polygon(shape, &corners)
}

/// Does the nozzle (tip at the origin of the nozzle frame) meet the convex polygon with
/// the given local corners (2 corners: a segment) outside the clearance ball?
pub fn collides_nozzle_polygon(shape: &NozzleShape, corners: &[DVec3]) -> bool {
    collides_nozzle_polygon_parts(shape, corners, true, true)
}

/// As [`collides_swept_nozzle_segment`], testing only the cone and/or the head (the
/// caller has proved the other part misses).
#[inline]
pub fn collides_swept_nozzle_segment_parts(shape: &NozzleShape, f: &DirFrame, a: (DVec3, DVec3), b: (DVec3, DVec3), cone: bool, head: bool) -> bool {
    let ((a0, a1), (b0, b1)) = (a, b);
    let corners = [f.local(b0 - a0), f.local(b1 - a0), f.local(b1 - a1), f.local(b0 - a1)];
    collides_nozzle_polygon_parts(shape, &corners, cone, head)
}

/// As [`collides_nozzle_polygon`], testing only the cone and/or the head.
pub fn collides_nozzle_polygon_parts(shape: &NozzleShape, corners: &[DVec3], cone: bool, head: bool) -> bool {
    let s = KERNEL_SLACK_MM;
    let l = shape.cone_len;
    let top = shape.head_end;
    let (mut zmin, mut zmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for c in corners {
        zmin = zmin.min(c.z);
        zmax = zmax.max(c.z);
    }
    if zmax < -s || zmin > top + s {
        return false;
    }
    // Quick accept: a corner inside.
    if corners.iter().any(|c| shape.contains_local(*c)) {
        return true;
    }
    let mut poly = Poly { v: [DVec3::ZERO; 8], n: corners.len().min(4) };
    poly.v[..poly.n].copy_from_slice(&corners[..poly.n]);
    // Squared distance of P's projection from the axis, once: the nozzle lies within
    // radius R of the axis (head) and radius min(z, L)·tan α (cone).
    let d2 = Vec2s::from_poly(&poly).distance2_to_origin();
    let head_r = shape.head_radius + s;
    let cone_r = shape.tan_a * zmax.min(l).max(0.0) + s;
    let reach_r = if head { head_r.max(if cone { cone_r } else { 0.0 }) } else { cone_r };
    if d2 > reach_r * reach_r {
        return false;
    }
    if head && zmax >= shape.head_start - s {
        if zmin >= shape.head_start && zmax <= top {
            // P lies within the head's slab: the head decides, and the cone's part of
            // that slab lies inside the head.
            return d2 <= head_r * head_r;
        }
        if head_hits(shape, &poly, zmin, zmax) {
            return true;
        }
    }
    if !cone || zmin >= l + s || d2 > cone_r * cone_r || (poly.n >= 3 && plane_separates_cone(shape, &poly)) {
        return false;
    }
    cone_hits(shape, &poly, zmin, zmax)
}

fn head_hits(shape: &NozzleShape, poly: &Poly, zmin: f64, zmax: f64) -> bool {
    let s = KERNEL_SLACK_MM;
    let l = shape.head_start;
    let top = shape.head_end;
    let r = shape.head_radius + s;
    if zmin >= l && zmax <= top {
        return Vec2s::from_poly(poly).distance_to_origin_at_most(r);
    }
    let p = poly.clip_z(l - s, top + s);
    p.n > 0 && Vec2s::from_poly(&p).distance_to_origin_at_most(r)
}

/// Up to 8 points in the xy-plane.
struct Vec2s {
    v: [DVec2; 8],
    n: usize,
}

impl Vec2s {
    fn from_poly(p: &Poly) -> Vec2s {
        let mut v = [DVec2::ZERO; 8];
        for (slot, q) in v.iter_mut().zip(&p.v[..p.n]) {
            *slot = q.truncate();
        }
        Vec2s { v, n: p.n }
    }
    /// Squared distance from the origin to the convex polygon (or segment, or point).
    fn distance2_to_origin(&self) -> f64 {
        let n = self.n;
        if n == 1 {
            return self.v[0].length_squared();
        }
        let mut area2 = 0.0;
        let mut scale: f64 = 0.0;
        for i in 0..n {
            let (p, q) = (self.v[i], self.v[wrap(i + 1, n)]);
            area2 += p.perp_dot(q);
            scale = scale.max(p.length_squared());
        }
        if n >= 3 && area2.abs() > 1e-12 * scale.max(1e-12) {
            let sign = area2.signum();
            let inside = (0..n).all(|i| {
                let (p, q) = (self.v[i], self.v[wrap(i + 1, n)]);
                sign * (q - p).perp_dot(-p) >= -1e-12 * scale.max(1e-12)
            });
            if inside {
                return 0.0;
            }
        }
        let edges = if n == 2 { 1 } else { n };
        let mut best = f64::INFINITY;
        for i in 0..edges {
            let (p, q) = (self.v[i], self.v[wrap(i + 1, n)]);
            let d = q - p;
            let dd = d.length_squared();
            let t = if dd > 0.0 { (-p.dot(d) / dd).clamp(0.0, 1.0) } else { 0.0 };
            best = best.min((p + d * t).length_squared());
        }
        best
    }

    /// Whether the convex polygon (or segment, or point) comes within `r` of the origin.
    fn distance_to_origin_at_most(&self, r: f64) -> bool {
        self.distance2_to_origin() <= r * r
    }
}

fn cone_hits(shape: &NozzleShape, poly: &Poly, zmin: f64, zmax: f64) -> bool {
    let s = KERNEL_SLACK_MM;
    let l = shape.cone_len;
    let clipped;
    let p = if zmin >= 0.0 && zmax <= l {
        poly
    } else {
        clipped = poly.clip_z(-s, l + s);
        &clipped
    };
    if p.n == 0 {
        return false;
    }
    let t = shape.tan_a;
    let t2 = t * t;
    let c2 = shape.clearance * shape.clearance - s;
    // (1) vertices.
    for i in 0..p.n {
        if shape.contains_local(p.v[i]) {
            return true;
        }
    }
    // (2) edge crossings with the cone surface.
    let edges = if p.n == 2 { 1 } else { p.n };
    for i in 0..edges {
        let a = p.v[i];
        let d = p.v[wrap(i + 1, p.n)] - a;
        let qa = d.x * d.x + d.y * d.y - t2 * d.z * d.z;
        let qb = 2.0 * (a.x * d.x + a.y * d.y - t2 * a.z * d.z);
        let qc = a.x * a.x + a.y * a.y - t2 * a.z * a.z;
        let mut roots = [f64::NAN; 2];
        if qa.abs() < 1e-14 * (d.length_squared() + 1e-300) {
            if qb.abs() > 0.0 {
                roots[0] = -qc / qb;
            }
        } else {
            let disc = qb * qb - 4.0 * qa * qc;
            let scale = qb * qb + (4.0 * qa * qc).abs();
            if disc >= -1e-12 * scale {
                let sq = disc.max(0.0).sqrt();
                // Numerically stable pair of roots.
                let q = -0.5 * (qb + qb.signum() * sq);
                if q != 0.0 {
                    roots[0] = q / qa;
                    roots[1] = qc / q;
                } else {
                    roots[0] = 0.0;
                }
            }
        }
        for &u in &roots {
            if u.is_finite() && (-1e-9..=1.0 + 1e-9).contains(&u) {
                let y = a + d * u.clamp(0.0, 1.0);
                if y.z >= -s && y.length_squared() >= c2 {
                    return true;
                }
            }
        }
    }
    if p.n < 3 {
        return false;
    }
    // (3) stationary points of z on the conic plane ∩ cone surface.
    let mut n = DVec3::ZERO;
    for i in 0..p.n {
        let (a, b) = (p.v[i], p.v[wrap(i + 1, p.n)]);
        n += a.cross(b);
    }
    let nl = n.length();
    let span = (0..p.n).map(|i| p.v[i].length()).fold(0.0f64, f64::max);
    if nl <= 1e-12 * span * span {
        return false; // degenerate polygon: its extreme points are covered by (1) and (2)
    }
    let n = n / nl;
    let d = n.dot(p.v[0]);
    let g = (n.x * n.x + n.y * n.y).sqrt();
    let mut cands = [DVec3::NAN; 2];
    if g > 1e-12 {
        let m = DVec2::new(n.x, n.y) / g;
        for (k, sigma) in [1.0f64, -1.0].into_iter().enumerate() {
            let den = sigma * t * g + n.z;
            if den.abs() > 1e-12 {
                let z = d / den;
                let xy = m * (sigma * t * z);
                cands[k] = DVec3::new(xy.x, xy.y, z);
            }
        }
    } else if n.z.abs() > 0.0 {
        let z = d / n.z;
        cands[0] = DVec3::new(t * z, 0.0, z);
    }
    for y in cands {
        if !y.is_finite() || y.z < -s || y.z > l + s || (y.z / shape.cos_a).powi(2) < c2 {
            continue;
        }
        if in_convex_polygon(p, n, y) {
            return true;
        }
    }
    false
}

/// Whether the plane of polygon `p` has the whole truncated cone strictly on one side.
/// The cone's support function along unit `u` (nozzle frame) is
/// `max(0, L·(u_z + tan α·|u_xy|))`.
fn plane_separates_cone(shape: &NozzleShape, p: &Poly) -> bool {
    let n = (p.v[1] - p.v[0]).cross(p.v[2] - p.v[1]);
    let nl = n.length();
    if nl < 1e-12 {
        return false;
    }
    let n = n / nl;
    let d = n.dot(p.v[0]);
    let support = |u: DVec3| (shape.cone_len * (u.z + shape.tan_a * (u.x * u.x + u.y * u.y).sqrt())).max(0.0);
    let s = KERNEL_SLACK_MM;
    d > support(n) + s || -d > support(-n) + s
}

/// Whether `y` (in the polygon's plane) lies in the convex polygon with normal `n`.
fn in_convex_polygon(p: &Poly, n: DVec3, y: DVec3) -> bool {
    let eps = KERNEL_SLACK_MM;
    for i in 0..p.n {
        let (a, b) = (p.v[i], p.v[wrap(i + 1, p.n)]);
        let e = b - a;
        let el = e.length();
        if el == 0.0 {
            continue;
        }
        // Signed distance of y from the edge line, inward positive.
        if n.cross(e).dot(y - a) / el < -eps {
            return false;
        }
    }
    true
}

/// Self-collision: printing segment `[from, to]` along `f.w` hits the part already drawn.
/// The drawn part seen from the tip is the segment back towards `from`, growing as the
/// tip moves, so the worst tip is `to`.
///
/// Closed form: the drawn part is the ray from the tip along ê = (from − to)/ℓ up to
/// ℓ = |from − to|, at angle θ from ω. The cone holds its points ρ ∈ [c, ℓ] iff θ ≤ α
/// (nearest point ρ = c decides, within the cone's length since c < L); the head holds
/// some ρ ≤ ℓ iff ρ cos θ can reach the head's start while ρ sin θ ≤ R, that is
/// `L ≤ ℓ cos θ` and `L tan θ ≤ R`. The kernels' slack enters as in
/// [`NozzleShape::contains_local`]; the tests hold it to the polygon kernel's answer.
#[inline]
pub fn self_collides_nozzle_segment(shape: &NozzleShape, f: &DirFrame, from: DVec3, to: DVec3) -> bool {
    let s = KERNEL_SLACK_MM;
    let e = from - to;
    let l = e.length();
    let c = shape.clearance;
    if c <= 1e-6 {
        // The tip itself is a point of the strand: the polygon kernel's answer.
        return collides_nozzle_segment(shape, f, to, from, to);
    }
    if l * l < c * c - s {
        return false; // all of it inside the clearance ball
    }
    let cos = (e.dot(f.w) / l).clamp(-1.0, 1.0);
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    // Cone, at ρ = c: z ≥ −s and r ≤ tan α · z + s.
    if c * cos >= -s && c * sin <= shape.tan_a * c * cos + s {
        return true;
    }
    // Head: z = ρ cos θ ≥ head_start − s for some ρ ≤ ℓ with ρ sin θ ≤ R + s.
    let start = shape.head_start - s;
    if cos <= 0.0 {
        return start <= 0.0 && l > 0.0;
    }
    start <= l * cos && start * sin <= (shape.head_radius + s) * cos
}

/// [`self_collides_nozzle_segment`] through the polygon kernel (a segment with a corner
/// at the tip): the reference the closed form is tested against.
#[cfg(test)]
fn self_collides_nozzle_segment_polygon(shape: &NozzleShape, f: &DirFrame, from: DVec3, to: DVec3) -> bool {
    collides_nozzle_segment(shape, f, to, from, to)
}

/// Does the nozzle along `w`, with its tip as low as `tip_z`, reach below the platform
/// plane z = 0 anywhere outside the clearance ball?
///
/// The lowest nozzle point is on the rim of the cone or of the head's bottom disk (both
/// at least L from the tip, so outside the clearance ball), at `L cos φ − r sin φ` for
/// tilt φ and rim radius r, when the cone's lowest generator points down.
#[inline]
pub fn collides_nozzle_platform(shape: &NozzleShape, w: DVec3, tip_z: f64) -> bool {
    let cos_phi = w.z.clamp(-1.0, 1.0);
    let sin_phi = (1.0 - cos_phi * cos_phi).max(0.0).sqrt();
    let l = shape.cone_len;
    // Candidates: the cone rim, the head's bottom and top rims, and the cone's lowest
    // generator when it dips below the tip.
    let mut low = (l * cos_phi - shape.tan_a * l * sin_phi)
        .min(shape.head_start * cos_phi - shape.head_radius * sin_phi)
        .min(shape.head_end * cos_phi - shape.head_radius * sin_phi);
    if shape.half_angle + cos_phi.acos() > std::f64::consts::FRAC_PI_2 {
        low = low.min(l / shape.cos_a * (cos_phi.acos() + shape.half_angle).cos());
    }
    tip_z + low < PLATFORM_SLACK_MM
        && (low < 0.0 || tip_z < 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::Lcg;
    use crate::printer::{Orientations, Printer};

    fn shape() -> NozzleShape {
        NozzleShape::new(&Printer::default().nozzle)
    }

    /// No orientation of the hemisphere hits a segment deeper below every tip than
    /// `depth_below_tip`, and the bound is tight: a level segment a little higher, off to
    /// the side, is hit by the horizontal orientations (the head's rim, or with a small
    /// head, the cone's).
    #[test]
    fn nothing_deeper_than_depth_below_tip_is_hit() {
        let mut small = Printer::default().nozzle;
        small.head_radius_mm = 4.0;
        let dirs = Orientations::new(305, 90.0);
        let frames: Vec<DirFrame> = dirs.dirs().iter().map(|w| DirFrame::new(*w)).collect();
        let mut rng = Lcg::new(41);
        for nozzle in [Printer::default().nozzle, small] {
            let shape = NozzleShape::planning(&nozzle);
            let depth = shape.depth_below_tip();
            let (a0, a1) = (DVec3::ZERO, DVec3::new(6.0, 0.0, 3.0));
            for _ in 0..300 {
                let b0 = DVec3::new(rng.range(-20.0, 26.0), rng.range(-20.0, 20.0), -depth - rng.range(0.0, 2.0));
                let b1 = DVec3::new(rng.range(-20.0, 26.0), rng.range(-20.0, 20.0), -depth - rng.range(0.0, 2.0));
                assert!(frames.iter().all(|f| !collides_swept_nozzle_segment(&shape, f, a0, a1, b0, b1)), "{b0} {b1}");
            }
            // Level segments 1 mm higher, just past the cone's rim or the head's bottom
            // (D's lowest orientations are a little above the horizon).
            let z = -depth + 1.0;
            let hit = [14.5, 16.0].iter().any(|&y| {
                let (b0, b1) = (DVec3::new(-20.0, y, z), DVec3::new(26.0, y, z));
                frames.iter().any(|f| collides_swept_nozzle_segment(&shape, f, a0, a1, b0, b1))
            });
            assert!(hit, "depth {depth}");
        }
    }

    #[test]
    fn planning_shape_is_the_exact_one_grown() {
        let exact = shape();
        let plan = NozzleShape::planning(&Printer::default().nozzle);
        assert!(plan.half_angle > exact.half_angle && plan.cone_len > exact.cone_len);
        assert!(plan.head_start < exact.head_start && plan.head_end > exact.head_end);
        assert!(plan.head_radius > exact.head_radius && plan.clearance < exact.clearance);
        // Grazing the true head's bottom rim from just inside the cone/head junction:
        // free for the exact nozzle, a collision for the planning one.
        let f = DirFrame::new(DVec3::Z);
        let b0 = DVec3::new(13.5, -5.0, 14.97);
        let b1 = DVec3::new(13.5, 5.0, 14.97);
        assert!(!collides_nozzle_segment(&exact, &f, DVec3::ZERO, b0, b1));
        assert!(collides_nozzle_segment(&plan, &f, DVec3::ZERO, b0, b1));
    }

    /// Brute force: sample tip and point densely; the minimum signed "depth" tells how
    /// deep (mm) the deepest sample is inside the nozzle outside the clearance ball, or
    /// how far the nearest is outside (negative).
    fn depth_local(sh: &NozzleShape, y: DVec3) -> f64 {
        // Signed distance-like margin: positive inside. Not a true distance, but zero
        // exactly on the boundary and Lipschitz, which is all the comparison needs.
        let r = (y.x * y.x + y.y * y.y).sqrt();
        let ball = y.length() - sh.clearance;
        let cone = (y.z * sh.tan_a - r).min(y.z).min(sh.cone_len - y.z) * sh.cos_a;
        let head = (sh.head_radius - r).min(y.z - sh.head_start).min(sh.head_end - y.z);
        cone.max(head).min(ball)
    }

    fn brute(sh: &NozzleShape, f: &DirFrame, a0: DVec3, a1: DVec3, b0: DVec3, b1: DVec3, n: usize) -> f64 {
        let mut best = f64::NEG_INFINITY;
        for i in 0..=n {
            let t = a0 + (a1 - a0) * (i as f64 / n as f64);
            for j in 0..=n {
                let x = b0 + (b1 - b0) * (j as f64 / n as f64);
                best = best.max(depth_local(sh, f.local(x - t)));
            }
        }
        best
    }

    /// Agreement with dense sampling on thousands of random configurations. Sampling at
    /// step h can miss a penetration shallower than about h, so cases whose sampled
    /// depth is within GRAZE of zero are not judged (stated tolerance of grazing contact).
    #[test]
    fn swept_kernel_agrees_with_dense_sampling() {
        let sh = shape();
        let mut rng = Lcg::new(7);
        let n = 60;
        let mut judged = 0;
        let (mut hits, mut misses) = (0, 0);
        for case in 0..3000 {
            let scale = if case % 3 == 0 { 6.0 } else { 30.0 };
            let a0 = DVec3::new(rng.range(-scale, scale), rng.range(-scale, scale), rng.range(-scale, scale));
            let a1 = a0 + rng.direction() * rng.range(0.5, 12.0);
            let b0 = DVec3::new(rng.range(-scale, scale), rng.range(-scale, scale), rng.range(-scale, 2.0 * scale));
            let b1 = if case % 7 == 0 { b0 + (a1 - a0) * rng.range(-1.0, 1.0) } else { b0 + rng.direction() * rng.range(0.5, 20.0) };
            let mut w = rng.direction();
            w.z = w.z.abs();
            let f = DirFrame::new(w);
            let exact = collides_swept_nozzle_segment(&sh, &f, a0, a1, b0, b1);
            let len = (a1 - a0).length().max((b1 - b0).length());
            let h = len / n as f64;
            let graze = 1.2 * h + 1e-3;
            let d = brute(&sh, &f, a0, a1, b0, b1, n);
            if d.abs() <= graze {
                continue;
            }
            judged += 1;
            assert_eq!(exact, d > 0.0, "case {case}: exact {exact}, sampled depth {d}, a {a0}..{a1} b {b0}..{b1} w {w}");
            if exact { hits += 1 } else { misses += 1 }
        }
        assert!(judged > 2000 && hits > 300 && misses > 300, "judged {judged} hits {hits} misses {misses}");
    }

    #[test]
    fn fixed_tip_kernel_agrees_with_dense_sampling() {
        let sh = shape();
        let mut rng = Lcg::new(99);
        let mut judged = 0;
        for case in 0..3000 {
            let t = DVec3::ZERO;
            let b0 = DVec3::new(rng.range(-25.0, 25.0), rng.range(-25.0, 25.0), rng.range(-10.0, 40.0));
            let b1 = b0 + rng.direction() * rng.range(0.1, 30.0);
            let mut w = rng.direction();
            w.z = w.z.abs();
            let f = DirFrame::new(w);
            let exact = collides_nozzle_segment(&sh, &f, t, b0, b1);
            let n = 4000;
            let mut d = f64::NEG_INFINITY;
            for j in 0..=n {
                d = d.max(depth_local(&sh, f.local(b0 + (b1 - b0) * (j as f64 / n as f64))));
            }
            let graze = (b1 - b0).length() / n as f64 + 1e-4;
            if d.abs() <= graze {
                continue;
            }
            judged += 1;
            assert_eq!(exact, d > 0.0, "case {case}: b {b0}..{b1} w {w} depth {d}");
        }
        assert!(judged > 2900);
    }

    #[test]
    fn hand_made_cases() {
        let sh = shape();
        let up = DirFrame::new(DVec3::Z);
        let o = DVec3::ZERO;
        // Parallel edges, the other 10 mm above: inside the cone's reach → collide.
        assert!(collides_swept_nozzle_segment(&sh, &up, o, DVec3::X * 10.0, DVec3::new(0.0, 0.0, 10.0), DVec3::new(10.0, 0.0, 10.0)));
        // Parallel edges side by side 40 mm apart: beyond the head radius → free.
        assert!(!collides_swept_nozzle_segment(&sh, &up, o, DVec3::X * 10.0, DVec3::new(0.0, 40.0, 10.0), DVec3::new(10.0, 40.0, 10.0)));
        // Shared vertex, other edge going down and away: free.
        assert!(!collides_swept_nozzle_segment(&sh, &up, o, DVec3::X * 10.0, DVec3::X * 10.0, DVec3::new(20.0, 0.0, -5.0)));
        // Shared vertex, other edge going straight up from it: inside the cone → collide.
        assert!(collides_swept_nozzle_segment(&sh, &up, o, DVec3::X * 10.0, DVec3::X * 10.0, DVec3::new(10.0, 0.0, 8.0)));
        // An edge that passes only through the tip clearance ball: free.
        let f = DirFrame::new(DVec3::Z);
        assert!(!collides_nozzle_segment(&sh, &f, o, DVec3::new(-1.0, 0.0, 0.5), DVec3::new(1.0, 0.0, 0.5)));
        // The same edge a little higher leaves the ball inside the cone: collide.
        assert!(collides_nozzle_segment(&sh, &f, o, DVec3::new(-1.0, 0.0, 1.5), DVec3::new(1.0, 0.0, 1.5)));
        // An edge entirely inside the head (no corner near the cone): collide.
        assert!(collides_nozzle_segment(&sh, &f, o, DVec3::new(-5.0, 2.0, 60.0), DVec3::new(5.0, -2.0, 70.0)));
        // A horizontal edge crossing the head above the cone, corners outside: collide.
        assert!(collides_nozzle_segment(&sh, &f, o, DVec3::new(-40.0, 0.0, 30.0), DVec3::new(40.0, 0.0, 30.0)));
        // A vertical edge just outside the head radius: free; just inside: collide.
        assert!(!collides_nozzle_segment(&sh, &f, o, DVec3::new(15.2, 0.0, 20.0), DVec3::new(15.2, 0.0, 90.0)));
        assert!(collides_nozzle_segment(&sh, &f, o, DVec3::new(14.8, 0.0, 20.0), DVec3::new(14.8, 0.0, 90.0)));
        // A segment crossing the cone near its tip but only through the chord of the cone
        // that lies outside the ball, corners outside: collide (type (2)/(3) point).
        assert!(collides_nozzle_segment(&sh, &f, o, DVec3::new(-10.0, 0.0, 5.0), DVec3::new(10.0, 0.0, 5.0)));
    }

    #[test]
    fn self_collision_and_platform() {
        let sh = shape();
        // Drawing straight up with the nozzle vertical: the drawn part lies below the tip.
        let up = DirFrame::new(DVec3::Z);
        assert!(!self_collides_nozzle_segment(&sh, &up, DVec3::ZERO, DVec3::Z * 10.0));
        // Drawing straight down with the nozzle vertical: the drawn part is inside the cone.
        assert!(self_collides_nozzle_segment(&sh, &up, DVec3::Z * 10.0, DVec3::ZERO));
        // A strand shorter than the clearance never collides with itself.
        assert!(!self_collides_nozzle_segment(&sh, &up, DVec3::Z * 0.9, DVec3::ZERO));
        // Horizontal strand, vertical nozzle: the strand is 90° off axis: free.
        assert!(!self_collides_nozzle_segment(&sh, &up, DVec3::ZERO, DVec3::X * 20.0));
        // Leaning 40° over the drawn part: outside the cone (30°) but the head rim (45°)
        // catches it once the strand is longer than L / cos 40° ≈ 19.6 mm.
        // ω at 40° from the drawn direction −x (a tilt of 50°).
        let w = DVec3::new(-40f64.to_radians().cos(), 0.0, 40f64.to_radians().sin());
        let tilted = DirFrame::new(w);
        let long = DVec3::new(-30.0, 0.0, 0.0);
        // from (-30,0,0) to (0,0,0): the drawn part lies towards -x, the nozzle leans to -x.
        assert!(self_collides_nozzle_segment(&sh, &tilted, long, DVec3::ZERO));
        assert!(!self_collides_nozzle_segment(&sh, &tilted, DVec3::new(-15.0, 0.0, 0.0) * 0.5, DVec3::ZERO));
        // Platform: vertical is fine on the platform, 45° is the limit, 50° hits.
        assert!(!collides_nozzle_platform(&sh, DVec3::Z, 0.0));
        let tilt = |deg: f64| DVec3::new(deg.to_radians().sin(), 0.0, deg.to_radians().cos());
        assert!(!collides_nozzle_platform(&sh, tilt(44.0), 0.0));
        assert!(collides_nozzle_platform(&sh, tilt(50.0), 0.0));
        // Tilt past 90° − half-angle high above the platform: fine.
        assert!(!collides_nozzle_platform(&sh, tilt(85.0), 30.0));
        // ... but near the base it reaches below.
        assert!(collides_nozzle_platform(&sh, tilt(85.0), 5.0));
    }

    #[test]
    fn self_collision_closed_form_agrees_with_the_polygon_kernel() {
        let sh = NozzleShape::planning(&Printer::default().nozzle);
        let dirs = Printer::default().orientations();
        let mut rng = Lcg::new(41);
        let (mut hits, mut differ, mut total) = (0, 0, 0);
        for case in 0..3000 {
            let from = DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            let len = if case % 3 == 0 { rng.range(0.5, 3.0) } else { rng.range(0.5, 40.0) };
            let to = from + DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)).normalize() * len;
            for w in dirs.dirs() {
                let f = DirFrame::new(*w);
                let (a, b) = (self_collides_nozzle_segment(&sh, &f, from, to), self_collides_nozzle_segment_polygon(&sh, &f, from, to));
                total += 1;
                hits += b as usize;
                differ += (a != b) as usize;
            }
        }
        // Both decide the same closed sets (915,000 cases, no grazing one among them).
        assert_eq!(differ, 0, "{differ} of {total} differ");
        assert!(hits > 50_000 && total - hits > 50_000, "{hits} of {total}");
    }

    #[test]
    fn platform_test_agrees_with_sampling() {
        let sh = shape();
        let mut rng = Lcg::new(3);
        for _ in 0..2000 {
            let phi = rng.range(0.0, 90f64.to_radians());
            let w = DVec3::new(phi.sin(), 0.0, phi.cos());
            let tip_z = rng.range(0.0, 40.0);
            let f = DirFrame::new(w);
            // The lowest point of the sampled nozzle surface.
            let mut low = f64::INFINITY;
            for i in 0..=200 {
                let a = sh.head_start + (sh.head_end - sh.head_start) * i as f64 / 200.0;
                for j in 0..64 {
                    let th = std::f64::consts::TAU * j as f64 / 64.0;
                    let p = f.w * a + (f.e1 * th.cos() + f.e2 * th.sin()) * sh.head_radius;
                    low = low.min(p.z);
                }
            }
            for i in 0..=100 {
                let a = sh.cone_len * i as f64 / 100.0;
                for j in 0..64 {
                    let th = std::f64::consts::TAU * j as f64 / 64.0;
                    let p = f.w * a + (f.e1 * th.cos() + f.e2 * th.sin()) * (a * sh.tan_a);
                    if p.length() > sh.clearance {
                        low = low.min(p.z);
                    }
                }
            }
            let sampled = tip_z + low < 0.0;
            if (tip_z + low).abs() < 0.05 {
                continue;
            }
            assert_eq!(collides_nozzle_platform(&sh, w, tip_z), sampled, "phi {} tip {tip_z} low {low}", phi.to_degrees());
        }
    }
}
