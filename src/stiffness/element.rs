//! The 12×12 stiffness matrix of a 3D Euler–Bernoulli beam with a circular section, in the
//! global frame (the planner's side of the stiffness analysis). Knows no structures, loads
//! or solvers.
//!
//! Degrees of freedom per end node: translations x, y, z then rotations x, y, z; node i's
//! six come first. The local x axis runs from i to j; the section is circular
//! (I_y = I_z), so the choice of the local y and z axes about x does not change the matrix.

use glam::DVec3;

/// Section and material constants a beam needs, in N and mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamSection {
    /// Young's modulus times area, N.
    pub ea: f64,
    /// Young's modulus times the second moment of area (either bending axis), N·mm².
    pub ei: f64,
    /// Shear modulus times the polar moment, N·mm².
    pub gj: f64,
}

/// The global 12×12 stiffness of the beam from `p` to `q`, row-major. `None` for a beam
/// shorter than `min_len` (no stiffness is defined for it).
pub fn global_stiffness(p: DVec3, q: DVec3, s: &BeamSection, min_len: f64) -> Option<[[f64; 12]; 12]> {
    let d = q - p;
    let l = d.length();
    if l.is_nan() || l <= min_len || !l.is_finite() {
        return None;
    }
    let ex = d / l;
    // Any unit vector normal to the axis: the section is circular.
    let helper = if ex.z.abs() < 0.9 { DVec3::Z } else { DVec3::X };
    let ey = helper.cross(ex).normalize();
    let ez = ex.cross(ey);
    let lam = [ex, ey, ez];

    let mut k = [[0.0f64; 12]; 12];
    let (l2, l3) = (l * l, l * l * l);
    let a = s.ea / l;
    let t = s.gj / l;
    let b12 = 12.0 * s.ei / l3;
    let b6 = 6.0 * s.ei / l2;
    let b4 = 4.0 * s.ei / l;
    let b2 = 2.0 * s.ei / l;
    let mut set = |i: usize, j: usize, v: f64| {
        k[i][j] = v;
        k[j][i] = v;
    };
    set(0, 0, a);
    set(0, 6, -a);
    set(6, 6, a);
    set(3, 3, t);
    set(3, 9, -t);
    set(9, 9, t);
    // Bending in the local x–y plane (v, θz).
    set(1, 1, b12);
    set(1, 5, b6);
    set(1, 7, -b12);
    set(1, 11, b6);
    set(5, 5, b4);
    set(5, 7, -b6);
    set(5, 11, b2);
    set(7, 7, b12);
    set(7, 11, -b6);
    set(11, 11, b4);
    // Bending in the local x–z plane (w, θy).
    set(2, 2, b12);
    set(2, 4, -b6);
    set(2, 8, -b12);
    set(2, 10, -b6);
    set(4, 4, b4);
    set(4, 8, b6);
    set(4, 10, b2);
    set(8, 8, b12);
    set(8, 10, b6);
    set(10, 10, b4);

    // K_global = Tᵀ K_local T with T = diag(Λ, Λ, Λ, Λ), Λ's rows the local axes.
    let tr = |r: usize, c: usize| -> f64 {
        if r / 3 != c / 3 {
            0.0
        } else {
            lam[r % 3][c % 3]
        }
    };
    let mut kt = [[0.0f64; 12]; 12]; // K_local · T
    for (r, row) in kt.iter_mut().enumerate() {
        for (c, out) in row.iter_mut().enumerate() {
            let blk = c / 3;
            let mut acc = 0.0;
            for m in 0..3 {
                acc += k[r][blk * 3 + m] * tr(blk * 3 + m, c);
            }
            *out = acc;
        }
    }
    let mut g = [[0.0f64; 12]; 12];
    for (r, row) in g.iter_mut().enumerate() {
        let blk = r / 3;
        for (c, out) in row.iter_mut().enumerate() {
            let mut acc = 0.0;
            for m in 0..3 {
                acc += tr(blk * 3 + m, r) * kt[blk * 3 + m][c];
            }
            *out = acc;
        }
    }
    Some(g)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sec() -> BeamSection {
        BeamSection { ea: 1000.0, ei: 50.0, gj: 40.0 }
    }

    #[test]
    fn symmetric_and_rigid_body_modes_are_free() {
        let (p, q) = (DVec3::new(1.0, 2.0, 0.5), DVec3::new(4.0, -1.0, 7.0));
        let k = global_stiffness(p, q, &sec(), 1e-9).unwrap();
        for (r, row) in k.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                assert!((v - k[c][r]).abs() < 1e-9 * (1.0 + v.abs()));
            }
        }
        // A rigid translation and a rigid rotation about an axis through p give no force.
        let w = DVec3::new(0.3, -0.2, 0.9);
        for mode in 0..2 {
            let mut u = [0.0f64; 12];
            for (node, x) in [(0usize, p), (1, q)] {
                let t = if mode == 0 { DVec3::new(1.0, 2.0, 3.0) } else { w.cross(x - p) };
                let r = if mode == 0 { DVec3::ZERO } else { w };
                u[node * 6..node * 6 + 3].copy_from_slice(&t.to_array());
                u[node * 6 + 3..node * 6 + 6].copy_from_slice(&r.to_array());
            }
            for row in &k {
                let f: f64 = row.iter().zip(&u).map(|(a, b)| a * b).sum();
                assert!(f.abs() < 1e-9 * 1000.0, "mode {mode}: {f}");
            }
        }
        assert!(global_stiffness(p, p, &sec(), 1e-9).is_none());
    }

    #[test]
    fn axial_term_along_the_axis() {
        let k = global_stiffness(DVec3::ZERO, DVec3::new(0.0, 0.0, 10.0), &sec(), 1e-9).unwrap();
        assert!((k[2][2] - 100.0).abs() < 1e-12);
        assert!((k[0][0] - 12.0 * 50.0 / 1000.0).abs() < 1e-12);
    }
}
