//! Tests of `check`'s exact geometry: against brute-force dense sampling of tip and point
//! on thousands of seeded random configurations, and on hand-made cases. Tests only; the
//! sampling here is a reference, never used by `check` itself.
//!
//! Agreement is required except near grazing contact: the sampled "penetration depth"
//! (a 1-Lipschitz signed distance-like margin, mm, positive strictly inside N′ beyond the
//! clearance) is compared only when its sampled maximum is at least [`GRAZE_SKIP`] away
//! from zero. The grid spacing keeps the sampling error below half of that.

use super::*;
use crate::printer::Printer;
use crate::testutil::Lcg;

/// Sampled maxima within this of zero (mm) are grazing: not compared.
const GRAZE_SKIP: f64 = 0.02;

/// The grids are fine enough that no point of P is farther than this (mm) from a sample,
/// so a margin (1-Lipschitz) is under-estimated by at most this.
const SAMPLING_ERROR: f64 = 0.008;

/// Random cases per test: `base`, times `WIREPLAN_STRESS` when set (for long runs).
fn cases(base: usize) -> usize {
    base * std::env::var("WIREPLAN_STRESS").ok().and_then(|v| v.parse::<usize>().ok()).unwrap_or(1).max(1)
}

/// The margin of `y` in one piece: positive strictly inside, 1-Lipschitz.
fn piece_margin(p: &Piece, y: DVec3, w: DVec3) -> f64 {
    let a = y.dot(w);
    let r = (y - w * a).length();
    let mut m = (a - p.a_lo).min(p.a_hi - a);
    if let Some(rho) = p.radius {
        m = m.min(rho - r);
    }
    if let Some((sb, cb)) = p.cone {
        m = m.min(a * sb - r * cb);
    }
    m
}

/// The margin of `y` in N′ beyond the clearance.
fn margin(n: &ForgivenNozzle, y: DVec3, w: DVec3) -> f64 {
    let inside = n.pieces.iter().map(|p| piece_margin(p, y, w)).fold(f64::NEG_INFINITY, f64::max);
    inside.min(y.length() - n.clearance)
}

/// Largest sampled margin over P = {y0 + u e + s f} on a `k`×`k` grid fine enough that
/// the sampling error stays below [`SAMPLING_ERROR`], and that error bound.
fn sampled_max(n: &ForgivenNozzle, w: DVec3, y0: DVec3, e: DVec3, f: DVec3) -> (f64, f64) {
    let k = (((e.length() + f.length()) / (2.0 * SAMPLING_ERROR)).ceil() as usize).max(1);
    let mut best = f64::NEG_INFINITY;
    for i in 0..=k {
        let u = i as f64 / k as f64;
        for j in 0..=k {
            let s = j as f64 / k as f64;
            best = best.max(margin(n, y0 + e * u + f * s, w));
        }
    }
    (best, (e.length() + f.length()) / (2.0 * k as f64))
}

fn random_nozzle(g: &mut Lcg) -> ForgivenNozzle {
    let nozzle = Nozzle {
        cone_half_angle_deg: g.range(12.0, 50.0),
        cone_length_mm: g.range(1.5, 3.0),
        head_radius_mm: g.range(0.8, 3.5),
        head_height_mm: g.range(0.6, 3.0),
        tip_clearance_mm: g.range(0.05, 0.6),
    };
    // Large allowances so that the neck is a real piece in the tests.
    let (mm, deg) = if g.chance(0.5) { (g.range(0.05, 0.25), g.range(0.5, 3.0)) } else { (0.0, 0.0) };
    ForgivenNozzle::with_graze(&nozzle, mm, deg)
}

/// A random point near the nozzle at orientation `w`, relative to the tip.
fn near_nozzle(g: &mut Lcg, n: &ForgivenNozzle, w: DVec3) -> DVec3 {
    let top = n.pieces.iter().map(|p| p.a_hi).fold(0.0, f64::max);
    let rad = n.pieces.iter().map(|p| p.r_max(p.a_hi)).fold(0.0, f64::max);
    let (u1, u2) = w.any_orthonormal_pair();
    let a = g.range(-0.8, top + 0.8);
    let r = g.range(0.0, rad + 0.8);
    let th = g.range(0.0, std::f64::consts::TAU);
    w * a + (u1 * th.cos() + u2 * th.sin()) * r
}

/// One random configuration (w, y0, e, f) with occasional degenerate shapes.
fn random_config(g: &mut Lcg, n: &ForgivenNozzle) -> (DVec3, DVec3, DVec3, DVec3) {
    let w = if g.chance(0.15) { DVec3::Z } else { g.direction() };
    let len = |g: &mut Lcg| if g.chance(0.05) { 0.0 } else { g.range(0.05, 2.5) };
    let dir_a = g.direction();
    let la = len(g);
    let f = -dir_a * la; // f = p − q
    let b0 = near_nozzle(g, n, w);
    let lb = len(g);
    let mut e = g.direction() * lb;
    let mut y0 = b0;
    match (g.uniform() * 10.0) as u32 {
        0 => e = dir_a * lb * if g.chance(0.5) { 1.0 } else { -1.0 }, // parallel
        1 => {
            // Π ⊥ w: both segments perpendicular to the axis.
            let (u1, u2) = w.any_orthonormal_pair();
            e = (u1 * g.range(-1.0, 1.0) + u2 * g.range(-1.0, 1.0)) * 1.5;
            let fa = (u1 * g.range(-1.0, 1.0) + u2 * g.range(-1.0, 1.0)) * 1.5;
            return (w, y0, e, fa);
        }
        2 => {
            // Π ∥ w.
            let (u1, _) = w.any_orthonormal_pair();
            e = (w * g.range(-1.0, 1.0) + u1 * g.range(-1.0, 1.0)) * 1.5;
            let fa = (w * g.range(-1.0, 1.0) + u1 * g.range(-1.0, 1.0)) * 1.5;
            return (w, y0, e, fa);
        }
        3 => y0 = DVec3::ZERO, // B starts at the tip's start vertex p
        4 => y0 = -f,          // B starts at q
        _ => {}
    }
    if g.chance(0.03) {
        e = DVec3::ZERO;
    }
    (w, y0, e, f)
}

#[test]
fn parallelogram_test_agrees_with_dense_sampling() {
    let mut g = Lcg::new(0x5eed_c0ffee);
    let (mut compared, mut hits, mut skipped) = (0, 0, 0);
    for case in 0..cases(2500) {
        let n = random_nozzle(&mut g);
        let (w, y0, e, f) = random_config(&mut g, &n);
        let exact = n.reach_parallelogram(w, y0, e, f);
        let (m, err) = sampled_max(&n, w, y0, e, f);
        assert!(err < GRAZE_SKIP / 2.0, "grid too coarse: {err}");
        if let Some(r) = exact {
            // A reported point is a genuine point of P in N′ beyond the clearance.
            let y = y0 + e * r.u + f * r.s;
            assert!((y - r.y).length() < 1e-9, "case {case}: reported point is not P(u, s)");
            assert!(margin(&n, y, w) > -1e-6, "case {case}: reported point outside N′: {}", margin(&n, y, w));
        }
        if m.abs() < GRAZE_SKIP {
            skipped += 1;
            continue;
        }
        compared += 1;
        hits += usize::from(m > 0.0);
        assert_eq!(exact.is_some(), m > 0.0, "case {case}: exact {exact:?}, sampled max margin {m}\n n={n:?}\n w={w} y0={y0} e={e} f={f}");
    }
    eprintln!("parallelogram: {compared} compared ({hits} collisions), {skipped} grazing skipped");
    assert!(compared * 10 > cases(2500) * 8, "only {compared} compared, {skipped} grazing");
    assert!(hits > 500 && compared - hits > 500, "unbalanced: {hits} hits of {compared}");
}

#[test]
fn self_test_agrees_with_dense_sampling() {
    let mut g = Lcg::new(0xabcdef12345);
    let (mut compared, mut hits) = (0, 0);
    for case in 0..cases(2000) {
        let n = random_nozzle(&mut g);
        let w = g.direction();
        let p = DVec3::ZERO;
        // Half the strands run roughly against the nozzle direction, where it can collide.
        let back = if g.chance(0.5) { (g.direction() - w * 1.5).normalize() } else { g.direction() };
        let q = back * g.range(0.0, 4.0);
        let exact = n.reach_self(w, p, q);
        // Brute force: every tip s and every drawn point λ ≤ s (spacing |q − p| / k).
        let k = ((q.length() / (2.0 * SAMPLING_ERROR)).ceil() as usize).max(1);
        let mut m = f64::NEG_INFINITY;
        for i in 0..=k {
            let t = p + (q - p) * (i as f64 / k as f64);
            for j in 0..=i {
                let x = p + (q - p) * (j as f64 / k as f64);
                m = m.max(margin(&n, x - t, w));
            }
        }
        if m.abs() < GRAZE_SKIP {
            continue;
        }
        compared += 1;
        hits += usize::from(m > 0.0);
        assert_eq!(exact.is_some(), m > 0.0, "case {case}: exact {exact:?}, sampled {m}, w={w} q={q} n={n:?}");
    }
    eprintln!("self: {compared} compared ({hits} collisions)");
    assert!(compared * 10 > cases(2000) * 8 && hits > 300 && compared - hits > 300, "{hits} hits of {compared}");
}

#[test]
fn lowest_point_agrees_with_dense_sampling() {
    let mut g = Lcg::new(0x1234_5678);
    for case in 0..cases(200) {
        let n = random_nozzle(&mut g);
        let w = if case % 3 == 0 { g.direction() } else { let v = g.direction(); DVec3::new(v.x, v.y, v.z.abs()) };
        let exact = n.lowest_point(w);
        let (u1, u2) = w.any_orthonormal_pair();
        let top = n.pieces.iter().map(|p| p.a_hi).fold(0.0, f64::max);
        let rad = n.pieces.iter().map(|p| p.r_max(p.a_hi)).fold(0.0, f64::max);
        let (ka, kr, kt) = (100, 60, 90);
        let mut best = f64::INFINITY;
        for i in 0..=ka {
            let a = top * i as f64 / ka as f64;
            for j in 0..=kr {
                let r = rad * j as f64 / kr as f64;
                if a * a + r * r < n.clearance * n.clearance || !n.pieces.iter().any(|p| piece_margin(p, w * a + u1 * r, w) >= -1e-12) {
                    continue;
                }
                for t in 0..kt {
                    let th = std::f64::consts::TAU * t as f64 / kt as f64;
                    best = best.min((w * a + (u1 * th.cos() + u2 * th.sin()) * r).z);
                }
            }
        }
        // A profile corner can be acute (cone side against a flat face): a grid point
        // inside is within one a-step and (1 + tan β) r-steps of it.
        let tan_max = n.pieces.iter().filter_map(|p| p.cone).map(|(sb, cb)| sb / cb).fold(0.0, f64::max);
        let spacing = top / ka as f64 * (1.0 + tan_max) + rad / kr as f64 + rad * (1.0 - (std::f64::consts::PI / kt as f64).cos());
        match exact {
            Some((z, y, _)) => {
                assert!((y.z - z).abs() < 1e-9 && margin(&n, y, w) > -1e-6, "case {case}: reported point");
                assert!(z <= best + 1e-9, "case {case}: exact {z} above a sampled point {best}");
                assert!(best - z <= spacing, "case {case}: exact {z} at {y} ({:?}), sampled {best}, spacing {spacing}, w {w}, {n:?}", exact);
            }
            None => assert!(best.is_infinite(), "case {case}: exact none, sampled {best}"),
        }
    }
}

#[test]
fn forgiven_nozzle_lies_strictly_inside_the_nozzle() {
    let nz = Printer::default().nozzle;
    let n = ForgivenNozzle::new(&nz);
    let w = DVec3::new(0.3, -0.2, 0.9).normalize();
    let (u1, _) = w.any_orthonormal_pair();
    let half = nz.cone_half_angle_deg.to_radians();
    let strictly_inside = |y: DVec3| {
        let a = y.dot(w);
        let r = (y - w * a).length();
        let cone = a > 0.0 && a < nz.cone_length_mm && r < a * half.tan();
        let head = a > nz.cone_length_mm && a < nz.cone_length_mm + nz.head_height_mm && r < nz.head_radius_mm;
        let join = a == nz.cone_length_mm && r < nz.head_radius_mm.min(a * half.tan());
        (cone || head || join) && y.length() > nz.tip_clearance_mm
    };
    let mut count = 0;
    for i in 0..=2000 {
        let a = 170.0 * i as f64 / 2000.0;
        for j in 0..=200 {
            let r = 16.0 * j as f64 / 200.0;
            let y = w * a + u1 * r;
            if margin(&n, y, w) >= 0.0 {
                count += 1;
                assert!(strictly_inside(y), "a = {a}, r = {r} is in N′ but not inside N");
            }
        }
    }
    assert!(count > 100_000);
}

#[test]
fn quadratic_roots_cover_the_cases() {
    let sorted = |mut v: [f64; 2]| {
        v.sort_by(|a, b| a.total_cmp(b));
        v
    };
    assert_eq!(sorted(quadratic_roots(1.0, -3.0, 2.0)), [1.0, 2.0]);
    assert_eq!(quadratic_roots(0.0, 2.0, -1.0)[0], 0.5);
    assert!(quadratic_roots(0.0, 0.0, 1.0).iter().all(|t| t.is_nan()));
    assert_eq!(quadratic_roots(1.0, 0.0, 1.0)[0], 0.0); // negative discriminant: the vertex
    assert_eq!(quadratic_roots(1.0, 0.0, 0.0)[0], 0.0);
    let r = sorted(quadratic_roots(1e-30, 1.0, -0.25));
    assert!((r[1] - 0.25).abs() < 1e-15, "{r:?}");
    assert!(quadratic_roots(f64::NAN, 1.0, 1.0).iter().all(|t| t.is_nan()));
}

// Hand-made cases with the default printer (cone 30°, length 15, head radius 15, height 150,
// clearance 1), forgiven.

fn default_nozzle() -> ForgivenNozzle {
    ForgivenNozzle::new(&Printer::default().nozzle)
}

fn v(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(x, y, z)
}

#[test]
fn parallel_edges() {
    let n = default_nozzle();
    let (p, q) = (v(0.0, 0.0, 0.0), v(0.0, 0.0, 10.0));
    // A vertical strand 3 mm beside the path and above the tip: inside the cone (and,
    // reaching z = 20, the head too: the reach reported is the farthest point).
    let hit = n.reach_segment(DVec3::Z, p, q, v(3.0, 0.0, 5.0), v(3.0, 0.0, 12.0)).expect("cone hit");
    assert_eq!(hit.piece, PieceKind::Cone, "{hit:?}");
    assert!(n.reach_segment(DVec3::Z, p, q, v(3.0, 0.0, 5.0), v(3.0, 0.0, 20.0)).is_some());
    // 9.5 mm beside: outside the cone (radius 8.66 at its top), inside the head.
    let hit = n.reach_segment(DVec3::Z, p, q, v(9.5, 0.0, 5.0), v(9.5, 0.0, 20.0)).expect("head hit");
    assert_eq!(hit.piece, PieceKind::Head);
    assert!(hit.s <= (20.0 - 15.01) / 10.0 + 1e-9, "the head reaches z = 20 only while the tip is low: {hit:?}");
    // 16 mm beside: beyond the head radius.
    assert!(n.reach_segment(DVec3::Z, p, q, v(16.0, 0.0, 0.0), v(16.0, 0.0, 200.0)).is_none());
    // Collinear, above and below the path.
    assert!(n.reach_segment(DVec3::Z, p, q, v(0.0, 0.0, 12.0), v(0.0, 0.0, 14.0)).is_some());
    assert!(n.reach_segment(DVec3::Z, p, q, v(0.0, 0.0, -6.0), v(0.0, 0.0, -1.0)).is_none());
    // Collinear, ahead of the tip, within the clearance of its final position only.
    let hit = n.reach_segment(DVec3::Z, p, q, v(0.0, 0.0, 10.5), v(0.0, 0.0, 10.9));
    assert!(hit.is_some_and(|h| h.s < 1.0), "ahead of the tip while it is still low: {hit:?}");
    // Horizontal parallel strands, one below (never), one 5 mm above (cone).
    assert!(n.reach_segment(DVec3::Z, v(0.0, 0.0, 5.0), v(10.0, 0.0, 5.0), v(0.0, 0.0, 0.0), v(10.0, 0.0, 0.0)).is_none());
    assert!(n.reach_segment(DVec3::Z, v(0.0, 0.0, 5.0), v(10.0, 0.0, 5.0), v(0.0, 0.0, 10.0), v(10.0, 0.0, 10.0)).is_some());
}

#[test]
fn edge_sharing_a_vertex() {
    let n = default_nozzle();
    let (p, q) = (v(0.0, 0.0, 10.0), v(10.0, 0.0, 10.0));
    // The post below the start: never.
    assert!(n.reach_segment(DVec3::Z, p, q, v(0.0, 0.0, 0.0), p).is_none());
    // A post above the start: the cone, already with the tip at the start.
    assert!(n.reach_segment(DVec3::Z, p, q, p, v(0.0, 0.0, 20.0)).is_some());
    assert!(n.reach_segment(DVec3::Z, p, p, p, v(0.0, 0.0, 20.0)).is_some());
    // A strand leaving the start at 45° up and back: outside a vertical cone...
    assert!(n.reach_segment(DVec3::Z, p, q, p, v(-10.0, 0.0, 20.0)).is_none());
    // ...inside a cone tilted 20° towards it.
    let w = v(-(20f64.to_radians().sin()), 0.0, 20f64.to_radians().cos());
    assert!(n.reach_segment(w, p, q, p, v(-10.0, 0.0, 20.0)).is_some());
    // Sharing the end vertex q, coming from above at 10° off the axis: hit near s = 1.
    let hit = n.reach_segment(DVec3::Z, p, q, v(10.0 + 10.0 * 10f64.to_radians().tan(), 0.0, 20.0), q).expect("end");
    assert!(hit.s > 0.5, "{hit:?}");
}

#[test]
fn edge_through_the_clearance_ball_only() {
    let n = default_nozzle();
    let t = DVec3::ZERO;
    // Within the ball entirely.
    assert!(n.reach_segment(DVec3::Z, t, t, v(-0.3, 0.0, 0.8), v(0.3, 0.0, 0.8)).is_none());
    // Through the ball, and outside the cone where it leaves the ball (atan(0.617/0.8) > 30°).
    assert!(n.reach_segment(DVec3::Z, t, t, v(-2.0, 0.0, 0.8), v(2.0, 0.0, 0.8)).is_none());
    // A little higher it crosses the cone beyond the ball.
    let hit = n.reach_segment(DVec3::Z, t, t, v(-2.0, 0.0, 1.2), v(2.0, 0.0, 1.2)).expect("beyond the ball");
    assert!(hit.y.length() > 1.01);
    // Through the tip itself.
    assert!(n.reach_segment(DVec3::Z, t, t, v(-2.0, 0.0, -1.0), v(2.0, 0.0, 1.0)).is_none());
}

#[test]
fn edge_inside_the_head_cylinder() {
    let n = default_nozzle();
    let t = v(5.0, 5.0, 5.0);
    let hit = n.reach_segment(DVec3::Z, t, t, t + v(3.0, 0.0, 40.0), t + v(-3.0, 2.0, 60.0)).expect("inside the head");
    assert_eq!(hit.piece, PieceKind::Head);
    // The same strand with the nozzle tilted 60° away: far outside.
    let w = v(60f64.to_radians().sin(), 0.0, 60f64.to_radians().cos());
    assert!(n.reach_segment(w, t, t, t + v(-3.0, 0.0, 40.0), t + v(-3.0, 2.0, 60.0)).is_none());
    // Above the head's top (a > 165): nothing.
    assert!(n.reach_segment(DVec3::Z, t, t, t + v(0.0, 0.0, 166.0), t + v(1.0, 0.0, 170.0)).is_none());
}

#[test]
fn vertical_and_horizontal_strands_and_orientations() {
    let n = default_nozzle();
    // Horizontal nozzle (tilt 90°) drawing a vertical strand; an earlier strand beside
    // it in the nozzle's direction, 5 mm away.
    let w = DVec3::X;
    let (p, q) = (v(0.0, 0.0, 0.0), v(0.0, 0.0, 10.0));
    assert!(n.reach_segment(w, p, q, v(5.0, 0.0, 0.0), v(5.0, 0.0, 10.0)).is_some());
    assert!(n.reach_segment(w, p, q, v(-5.0, 0.0, 0.0), v(-5.0, 0.0, 10.0)).is_none());
    // Self-collision: drawing straight down with a vertical nozzle, yes; up, no;
    // horizontally with the nozzle tilted 70° back over the drawn part, yes; 50°, no.
    assert!(n.reach_self(DVec3::Z, v(0.0, 0.0, 10.0), v(0.0, 0.0, 0.0)).is_some());
    assert!(n.reach_self(DVec3::Z, v(0.0, 0.0, 0.0), v(0.0, 0.0, 10.0)).is_none());
    let tilt = |deg: f64| v(-deg.to_radians().sin(), 0.0, deg.to_radians().cos());
    assert!(n.reach_self(tilt(70.0), v(0.0, 0.0, 5.0), v(10.0, 0.0, 5.0)).is_some());
    assert!(n.reach_self(tilt(50.0), v(0.0, 0.0, 5.0), v(10.0, 0.0, 5.0)).is_none());
    // A long strand whose far part reaches the head although it misses the cone (40°).
    assert!(n.reach_self(tilt(50.0), v(0.0, 0.0, 5.0), v(40.0, 0.0, 5.0)).is_some());
    // Zero-length strands never collide with themselves.
    assert!(n.reach_self(DVec3::Z, v(1.0, 1.0, 1.0), v(1.0, 1.0, 1.0)).is_none());
}

#[test]
fn tilt_past_ninety_minus_half_angle_near_the_platform() {
    // A slim head (radius 5) so that the cone's rim is the lowest part.
    let mut nz = Printer::default().nozzle;
    nz.head_radius_mm = 5.0;
    let n = ForgivenNozzle::new(&nz);
    let tilt = |deg: f64| v(deg.to_radians().sin(), 0.0, deg.to_radians().cos());
    // 65° > 90° − 30°: the cone's rim dips below the tip by slant · cos(65° + 29.99°).
    let (z, y, piece) = n.lowest_point(tilt(65.0)).unwrap();
    let half = 29.99f64.to_radians();
    let expect = 14.99 / half.cos() * (65f64.to_radians() + half).cos();
    assert!((z - expect).abs() < 1e-9, "{z} vs {expect}");
    assert!(y.x > 0.0 && piece == PieceKind::Cone, "{y} {piece:?}"); // on the side the nozzle leans to
    // Below 60° the cone stays above the tip; the lowest point is where the clearance
    // sphere cuts the lowest cone line.
    let (z, _, _) = n.lowest_point(tilt(55.0)).unwrap();
    assert!((z - 1.01 * (55f64.to_radians() + half).cos()).abs() < 1e-9, "{z}");
    // The default (wide) head dips lower: its bottom rim at a = 15.01, r = 14.99.
    let (z, _, piece) = default_nozzle().lowest_point(tilt(65.0)).unwrap();
    let rim = 15.01 * 65f64.to_radians().cos() - 14.99 * 65f64.to_radians().sin();
    assert!((z - rim).abs() < 1e-9 && piece != PieceKind::Cone, "{z} vs {rim}");
    // Vertical: the lowest point is the clearance sphere on the cone, above the tip.
    let (z, _, _) = default_nozzle().lowest_point(DVec3::Z).unwrap();
    assert!((z - 1.01 * half.cos()).abs() < 1e-9);
}
