//! `check`'s own stiffness analysis: recomputes a schedule's `stiffness` figures with an
//! assembly of its own — each beam as the product Bᵀ·k_b·B of its six basic deformations
//! (axial, torsion, two end rotations per bending plane) and their 6×6 stiffness, assembled
//! afresh per step over the nodes of that step's structure only, factored with faer's
//! sparse Cholesky — and compares them with what the schedule says. Shares no code with
//! `crate::stiffness`; plans nothing; never panics.

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::Llt;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};
use glam::DVec3;
use rayon::prelude::*;

use crate::schedule::{Schedule, StiffnessMaterial};
use crate::tolerance::{STIFFNESS_CHECK_ABSOLUTE, STIFFNESS_CHECK_RELATIVE, STIFFNESS_POSE_DEG};

/// One step's figures as `check` computes them: (max deflection, start, end).
pub type Figures = (f64, Option<f64>, Option<f64>);

/// The 12 × 12 global beam stiffness from p to q as Bᵀ k_b B.
fn beam(p: DVec3, q: DVec3, m: &StiffnessMaterial) -> Option<Vec<[f64; 12]>> {
    let axis = q - p;
    let l = axis.length();
    if l.is_nan() || l <= 0.0 || !l.is_finite() {
        return None;
    }
    let x = axis / l;
    // Local y: the global axis least aligned with x, made orthogonal (Gram–Schmidt).
    let pick = [DVec3::X, DVec3::Y, DVec3::Z].into_iter().min_by(|a, b| a.dot(x).abs().total_cmp(&b.dot(x).abs())).unwrap_or(DVec3::Y);
    let y = (pick - x * pick.dot(x)).normalize();
    let z = x.cross(y);
    let d = m.diameter_mm;
    let pi = std::f64::consts::PI;
    let (e, g) = (m.youngs_modulus_mpa, m.shear_modulus_mpa);
    let (a, i, j) = (pi * d * d / 4.0, pi * d.powi(4) / 64.0, pi * d.powi(4) / 32.0);
    // Basic deformations in terms of global DOFs [u_i, θ_i, u_j, θ_j]:
    // 0 axial: x·(u_j − u_i); 1 torsion: x·(θ_j − θ_i);
    // 2,3 bending about z: z·θ_i − y·(u_j − u_i)/L, z·θ_j − y·(u_j − u_i)/L;
    // 4,5 bending about y: y·θ_i + z·(u_j − u_i)/L, y·θ_j + z·(u_j − u_i)/L.
    let mut b = [[0.0f64; 12]; 6];
    let put = |row: &mut [f64; 12], at: usize, v: DVec3, s: f64| {
        row[at] += s * v.x;
        row[at + 1] += s * v.y;
        row[at + 2] += s * v.z;
    };
    put(&mut b[0], 0, x, -1.0);
    put(&mut b[0], 6, x, 1.0);
    put(&mut b[1], 3, x, -1.0);
    put(&mut b[1], 9, x, 1.0);
    for (r, th) in [(2usize, 3usize), (3, 9)] {
        put(&mut b[r], th, z, 1.0);
        put(&mut b[r], 0, y, 1.0 / l);
        put(&mut b[r], 6, y, -1.0 / l);
    }
    for (r, th) in [(4usize, 3usize), (5, 9)] {
        put(&mut b[r], th, y, 1.0);
        put(&mut b[r], 0, z, -1.0 / l);
        put(&mut b[r], 6, z, 1.0 / l);
    }
    let ei = e * i;
    let mut kb = [[0.0f64; 6]; 6];
    kb[0][0] = e * a / l;
    kb[1][1] = g * j / l;
    for (p0, p1) in [(2usize, 3usize), (4, 5)] {
        kb[p0][p0] = 4.0 * ei / l;
        kb[p1][p1] = 4.0 * ei / l;
        kb[p0][p1] = 2.0 * ei / l;
        kb[p1][p0] = 2.0 * ei / l;
    }
    let mut k = vec![[0.0f64; 12]; 12];
    for r in 0..12 {
        for c in 0..12 {
            let mut acc = 0.0;
            for s in 0..6 {
                for t in 0..6 {
                    acc += b[s][r] * kb[s][t] * b[t][c];
                }
            }
            k[r][c] = acc;
        }
    }
    Some(k)
}

/// Every step's figures for `s` made of `m`, computed afresh per step; an error message
/// for a structure that is singular or a strand of zero length.
pub fn recompute(s: &Schedule, m: &StiffnessMaterial) -> Result<Vec<Figures>, String> {
    let verts: Vec<DVec3> = s.vertices.iter().map(|&v| DVec3::from(v)).collect();
    let tol = s.printer.platform_tolerance_mm;
    let fixed: Vec<bool> = verts.iter().map(|v| v.z <= tol).collect();
    let mut beams = Vec::with_capacity(s.steps.len());
    for (k, st) in s.steps.iter().enumerate() {
        beams.push(beam(verts[st.from], verts[st.to], m).ok_or_else(|| format!("step {k}: a strand of zero length"))?);
    }
    let weight: Vec<f64> = s.steps.iter().map(|st| m.weight_n_mm3 * std::f64::consts::PI * m.diameter_mm * m.diameter_mm / 4.0 * verts[st.from].distance(verts[st.to])).collect();
    // The touch loads of every step: (slot, vertex, force) in S_{k−1}; figures fixed
    // without a solve (platform, or not asked for) are settled here.
    let mut figures: Vec<Figures> = Vec::with_capacity(s.steps.len());
    let mut loads: Vec<Vec<(usize, usize, DVec3)>> = vec![Vec::new(); s.steps.len() + 1];
    let mut seen = vec![false; verts.len()];
    for (k, st) in s.steps.iter().enumerate() {
        let ori = DVec3::from(st.orientation);
        let anew = k == 0 || {
            let p = &s.steps[k - 1];
            p.to != st.from || (p.platform.b_deg - st.platform.b_deg).abs() > STIFFNESS_POSE_DEG || (p.platform.c_deg - st.platform.c_deg).abs() > STIFFNESS_POSE_DEG
        };
        let mut fig: Figures = (0.0, None, None);
        for (slot, (wanted, v)) in [(anew, st.from), (true, st.to)].into_iter().enumerate() {
            let val = if !wanted {
                None
            } else if fixed[v] {
                Some(0.0)
            } else if seen[v] {
                loads[k].push((slot, v, -ori));
                None
            } else {
                None
            };
            if slot == 0 {
                fig.1 = val;
            } else {
                fig.2 = val;
            }
        }
        seen[st.from] = true;
        seen[st.to] = true;
        figures.push(fig);
    }
    // Per structure S_k (built from scratch): its self-weight deflection, and the touch
    // figures of step k + 1.
    let solved: Vec<(f64, Vec<(usize, f64)>)> = (0..s.steps.len())
        .into_par_iter()
        .map(|k| {
            let (index, mat) = assemble(s, &fixed, &beams, k + 1)?;
            if index.is_empty() {
                return Ok((0.0, Vec::new()));
            }
            let llt = factor(&mat, k)?;
            let defl = self_weight(s, &index, &llt, &weight, k)?;
            let touch = match loads.get(k + 1) {
                Some(l) if !l.is_empty() => solve_touch(&index, &llt, l),
                _ => Vec::new(),
            };
            Ok((defl, touch))
        })
        .collect::<Result<_, String>>()?;
    for (k, (defl, _)) in solved.iter().enumerate() {
        figures[k].0 = *defl;
        if k + 1 < figures.len() {
            for &(slot, c) in &solved[k].1 {
                if slot == 0 {
                    figures[k + 1].1 = Some(c);
                } else {
                    figures[k + 1].2 = Some(c);
                }
            }
        }
    }
    Ok(figures)
}

/// Free nodes (vertex → index) and the matrix of a structure.
type Assembled = (std::collections::BTreeMap<usize, usize>, SparseColMat<usize, f64>);

/// The structure of steps `0..n`: its free nodes (vertex → index) and matrix.
fn assemble(s: &Schedule, fixed: &[bool], beams: &[Vec<[f64; 12]>], n: usize) -> Result<Assembled, String> {
    let mut index = std::collections::BTreeMap::new();
    for st in &s.steps[..n] {
        for v in [st.from, st.to] {
            if !fixed[v] {
                let next = index.len();
                index.entry(v).or_insert(next);
            }
        }
    }
    let mut trip = Vec::new();
    for (st, k) in s.steps[..n].iter().zip(beams) {
        let ends = [st.from, st.to];
        for r in 0..12 {
            let Some(&nr) = index.get(&ends[r / 6]).filter(|_| !fixed[ends[r / 6]]) else { continue };
            for c in 0..12 {
                let Some(&nc) = index.get(&ends[c / 6]).filter(|_| !fixed[ends[c / 6]]) else { continue };
                trip.push(Triplet::new(nr * 6 + r % 6, nc * 6 + c % 6, k[r][c]));
            }
        }
    }
    let dim = index.len() * 6;
    let mat = SparseColMat::try_new_from_triplets(dim, dim, &trip).map_err(|e| format!("assembly: {e:?}"))?;
    Ok((index, mat))
}

fn factor(mat: &SparseColMat<usize, f64>, k: usize) -> Result<Llt<usize, f64>, String> {
    // The full matrix is assembled; the lower triangle is read.
    mat.sp_cholesky(Side::Lower).map_err(|_| format!("the structure of steps 0..={k} is singular (a mechanism)"))
}

fn solve_touch(index: &std::collections::BTreeMap<usize, usize>, llt: &Llt<usize, f64>, loads: &[(usize, usize, DVec3)]) -> Vec<(usize, f64)> {
    let mut rhs = Mat::<f64>::zeros(index.len() * 6, loads.len());
    for (j, (_, v, f)) in loads.iter().enumerate() {
        let n = index[v];
        for c in 0..3 {
            rhs[(n * 6 + c, j)] = f[c];
        }
    }
    llt.solve_in_place(rhs.as_mut());
    loads
        .iter()
        .enumerate()
        .map(|(j, (slot, v, _))| {
            let n = index[v];
            (*slot, DVec3::new(rhs[(n * 6, j)], rhs[(n * 6 + 1, j)], rhs[(n * 6 + 2, j)]).length())
        })
        .collect()
}

fn self_weight(s: &Schedule, index: &std::collections::BTreeMap<usize, usize>, llt: &Llt<usize, f64>, weight: &[f64], k: usize) -> Result<f64, String> {
    // Gravity: Rᵀ(0,0,−1), R = R_B(b)·R_C(c), built as matrices here.
    let p = s.steps[k].platform;
    let (b, c) = (p.b_deg.to_radians(), p.c_deg.to_radians());
    let rb = glam::DMat3::from_rotation_y(b);
    let rc = glam::DMat3::from_rotation_z(c);
    let g = (rb * rc).transpose() * DVec3::new(0.0, 0.0, -1.0);
    let mut rhs = Mat::<f64>::zeros(index.len() * 6, 1);
    for (st, w) in s.steps[..=k].iter().zip(weight) {
        for v in [st.from, st.to] {
            if let Some(&n) = index.get(&v) {
                for cc in 0..3 {
                    rhs[(n * 6 + cc, 0)] += 0.5 * w * g[cc];
                }
            }
        }
    }
    llt.solve_in_place(rhs.as_mut());
    let mut max = 0.0f64;
    for n in 0..index.len() {
        max = max.max(DVec3::new(rhs[(n * 6, 0)], rhs[(n * 6 + 1, 0)], rhs[(n * 6 + 2, 0)]).length());
    }
    if !max.is_finite() {
        return Err(format!("the structure of steps 0..={k} is singular (a mechanism)"));
    }
    Ok(max)
}

/// Whether two figures agree within the check's tolerances.
pub fn agree(a: f64, b: f64) -> bool {
    (a - b).abs() <= STIFFNESS_CHECK_ABSOLUTE.max(STIFFNESS_CHECK_RELATIVE * a.abs().max(b.abs()))
}

/// The disagreements between the schedule's `stiffness` and `check`'s own figures, one
/// message each (at most `limit` per-step messages); none when the schedule has no
/// `stiffness`.
pub fn mismatches(s: &Schedule, limit: usize) -> Vec<(Option<usize>, String)> {
    let Some(rep) = &s.stiffness else { return Vec::new() };
    let mut out = Vec::new();
    if rep.per_step.len() != s.steps.len() {
        out.push((None, format!("stiffness.per_step has {} entries for {} steps", rep.per_step.len(), s.steps.len())));
        return out;
    }
    let ours = match recompute(s, &rep.material) {
        Ok(f) => f,
        Err(e) => {
            out.push((None, format!("stiffness: check cannot recompute the figures: {e}")));
            return out;
        }
    };
    let same_opt = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (None, None) => true,
        (Some(x), Some(y)) => agree(x, y),
        _ => false,
    };
    let mut all = Vec::new();
    let mut worst: Option<(usize, f64)> = None;
    let mut max_d = 0.0f64;
    for (k, (theirs, mine)) in rep.per_step.iter().zip(&ours).enumerate() {
        let (d, st, en) = *mine;
        max_d = max_d.max(d);
        for c in [st, en].into_iter().flatten() {
            all.push(c);
            if worst.is_none_or(|(_, w)| c > w) {
                worst = Some((k, c));
            }
        }
        let fine = agree(theirs.max_deflection_mm, d) && same_opt(theirs.start_compliance_mm_per_n, st) && same_opt(theirs.end_compliance_mm_per_n, en);
        if !fine && out.len() < limit {
            out.push((Some(k), format!(
                "step {k}: stiffness says deflection {} mm, start {:?}, end {:?} mm/N; check computes {d} mm, {st:?}, {en:?}",
                theirs.max_deflection_mm, theirs.start_compliance_mm_per_n, theirs.end_compliance_mm_per_n
            )));
        }
    }
    all.sort_by(f64::total_cmp);
    let p95 = (!all.is_empty()).then(|| all[((0.95 * all.len() as f64).ceil() as usize).clamp(1, all.len()) - 1]);
    if !agree(rep.max_deflection_mm, max_d) {
        out.push((None, format!("stiffness.max_deflection_mm is {}, check computes {max_d}", rep.max_deflection_mm)));
    }
    if !same_opt(rep.p95_touch_compliance_mm_per_n, p95) {
        out.push((None, format!("stiffness.p95_touch_compliance_mm_per_n is {:?}, check computes {p95:?}", rep.p95_touch_compliance_mm_per_n)));
    }
    // Equal maxima may be told apart by rounding: the worst step must have the largest
    // figure within the tolerance.
    let worst_ok = match (rep.worst_step, worst) {
        (None, None) => true,
        (Some(k), Some((_, w))) => ours.get(k).is_some_and(|&(_, a, b)| [a, b].into_iter().flatten().any(|c| agree(c, w))),
        _ => false,
    };
    if !worst_ok {
        out.push((None, format!("stiffness.worst_step is {:?}, check finds {:?}", rep.worst_step, worst.map(|w| w.0))));
    }
    out
}
