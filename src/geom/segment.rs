//! Distance between two 3D segments. Knows nothing of nozzles.

use glam::DVec3;

/// Distance between segments `[p0, p1]` and `[q0, q1]` (either may be a point).
pub fn distance_segment_segment(p0: DVec3, p1: DVec3, q0: DVec3, q1: DVec3) -> f64 {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.dot(d1);
    let e = d2.dot(d2);
    let f = d2.dot(r);
    let eps = 1e-18;
    let (s, t);
    if a <= eps && e <= eps {
        return r.length();
    }
    if a <= eps {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(r);
        if e <= eps {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s0 = if denom > eps * a * e { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - c) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    ((p0 + d1 * s) - (q0 + d2 * t)).length()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::Lcg;

    #[test]
    fn matches_dense_sampling() {
        let mut rng = Lcg::new(12345);
        let mut rnd = || rng.range(-2.0, 2.0);
        for _ in 0..300 {
            let p0 = DVec3::new(rnd(), rnd(), rnd());
            let p1 = DVec3::new(rnd(), rnd(), rnd());
            let q0 = DVec3::new(rnd(), rnd(), rnd());
            let q1 = if rnd() > 1.5 { q0 + (p1 - p0) * 0.5 } else { DVec3::new(rnd(), rnd(), rnd()) };
            let d = distance_segment_segment(p0, p1, q0, q1);
            let mut best = f64::MAX;
            let n = 200;
            for i in 0..=n {
                let a = p0 + (p1 - p0) * (i as f64 / n as f64);
                for j in 0..=n {
                    best = best.min(a.distance(q0 + (q1 - q0) * (j as f64 / n as f64)));
                }
            }
            assert!(d <= best + 1e-9 && d >= best - 0.05, "{d} vs {best}");
        }
    }
}
