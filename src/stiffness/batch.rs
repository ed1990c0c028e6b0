//! A run of steps analysed on one factorization, through the Schur complement on the
//! degrees of freedom T that the run's strands touch (all known in advance).
//!
//! With K_a = QᵀLLᵀQ the factored structure, P selecting T, Z = K_a⁻¹P and G = PᵀZ, the
//! structure after more strands is K = K_a + PΔPᵀ (Δ dense on T) and M = G⁻¹ + Δ is the
//! inverse of PᵀK⁻¹P, so a load f_T on T moves T by u_T = M⁻¹f_T, and a load f = f₀ + Pδ
//! moves the whole structure by u = K_a⁻¹f₀ + Z(δ − Δu_T) with
//! u_T = M⁻¹G⁻¹(PᵀK_a⁻¹f₀ + Gδ).
//!
//! Per run: one whole solve of the caller's base loads (K_a⁻¹f₀), and W = L⁻¹QP, a forward
//! solve of unit loads that visits only the supernodes they reach; then G = WᵀW. Z is never
//! formed: the displacements of the run's steps are queued as their coefficients
//! c = δ − Δu_T and finished together by one backward solve, Zc = QᵀL⁻ᵀ(Wc). Each step costs
//! one dense t×t Cholesky. Nodes first printed after the factorization keep a decoupled unit
//! diagonal in K_a, so their columns of Z are unit vectors and cost no solve. Knows no
//! schedules: loads and strands come from the caller.

use faer::linalg::solvers::Solve;
use faer::{Accum, Mat, Par, Side};

use super::solver::{Factor, Forward, Frame, SolveError};

/// The run: T, the factor of K_a with W and G⁻¹, the accumulated update Δ, and the
/// displacements queued.
pub struct Batch {
    n: usize,
    /// T's nodes (first DOF), six DOFs each; those printed at the factorization first.
    nodes: Vec<usize>,
    /// Of `nodes`, how many were printed at the factorization.
    present: usize,
    /// Slot in T per free node (first DOF / 6), `u32::MAX` outside T.
    slot: Vec<u32>,
    factor: Factor,
    /// n × b: K_a⁻¹ of the caller's `b` base loads.
    base: Mat<f64>,
    /// W = L⁻¹QP on the present nodes' DOFs (the other nodes' columns of Z are unit
    /// vectors), on the rows the forward solve reached.
    w: Forward,
    /// Queued displacements: the base-load weights and the coefficients c of each.
    queued: Vec<(Vec<f64>, Vec<f64>)>,
    ginv: Mat<f64>,
    g: Mat<f64>,
    delta: Mat<f64>,
    /// Cholesky factor of M = G⁻¹ + Δ, made when Δ changed.
    m: Option<faer::linalg::solvers::Llt<f64>>,
}

impl Batch {
    /// A run over the frame's current structure, factored now; `nodes` are T's nodes
    /// (first DOFs, distinct); `loads` (n × b) are base loads whose K_a⁻¹ the run needs.
    ///
    /// # Errors
    /// The structure, or G, is singular.
    pub fn new(frame: &Frame, nodes: &[usize], loads: Mat<f64>) -> Result<Batch, SolveError> {
        let n = frame.dofs();
        let mut order: Vec<usize> = nodes.iter().copied().filter(|&d| frame.node_present(d)).collect();
        let present = order.len();
        order.extend(nodes.iter().copied().filter(|&d| !frame.node_present(d)));
        let mut slot = vec![u32::MAX; n / 6];
        for (i, &d) in order.iter().enumerate() {
            slot[d / 6] = i as u32;
        }
        let factor = frame.factor()?;
        let mut base = loads;
        factor.solve(&mut base);
        let dofs: Vec<usize> = order[..present].iter().flat_map(|&d0| d0..d0 + 6).collect();
        let w = factor.forward_units(&dofs);
        let t = 6 * order.len();
        let tp = dofs.len();
        let mut g = Mat::<f64>::identity(t, t);
        if tp > 0 {
            faer::linalg::matmul::matmul(g.as_mut().submatrix_mut(0, 0, tp, tp), Accum::Replace, w.values.transpose(), w.values.as_ref(), 1.0, Par::Seq);
        }
        // Symmetrize: the products leave a rounding-level asymmetry.
        for i in 0..tp {
            for j in 0..i {
                let v = 0.5 * (g[(i, j)] + g[(j, i)]);
                g[(i, j)] = v;
                g[(j, i)] = v;
            }
        }
        let ginv = if t == 0 {
            Mat::zeros(0, 0)
        } else {
            let llt = g.llt(Side::Lower).map_err(|_| SolveError::Singular)?;
            llt.solve(Mat::<f64>::identity(t, t))
        };
        Ok(Batch { n, nodes: order, present, slot, factor, base, w, queued: Vec::new(), ginv, g, delta: Mat::zeros(t, t), m: None })
    }

    /// DOFs in T.
    pub fn len(&self) -> usize {
        self.nodes.len() * 6
    }

    /// Whether T is empty.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The slot of node `d0` in T, if it is there.
    pub fn slot(&self, d0: usize) -> Option<usize> {
        let s = *self.slot.get(d0 / 6)?;
        (s != u32::MAX).then_some(s as usize)
    }

    /// Adds strand `i` of `frame` (already added to the frame); `first` are its ends (first
    /// DOFs) printed by it, whose unit placeholder leaves. Every end must be in T.
    pub fn add(&mut self, frame: &Frame, i: usize, first: &[usize]) {
        let (ends, k) = frame.strand(i);
        let at: [Option<usize>; 2] = [ends[0].and_then(|d| self.slot(d)), ends[1].and_then(|d| self.slot(d))];
        debug_assert!(ends.iter().zip(&at).all(|(e, a)| e.is_none() == a.is_none()), "a strand end outside T");
        for r in 0..12 {
            let Some(sr) = at[r / 6] else { continue };
            for c in 0..12 {
                let Some(sc) = at[c / 6] else { continue };
                self.delta[(sr * 6 + r % 6, sc * 6 + c % 6)] += k[r][c];
            }
        }
        for &d0 in first {
            if let Some(s) = self.slot(d0) {
                for c in 0..6 {
                    self.delta[(s * 6 + c, s * 6 + c)] -= 1.0;
                }
            }
        }
        self.m = None;
    }

    fn m(&mut self) -> Result<&faer::linalg::solvers::Llt<f64>, SolveError> {
        if self.m.is_none() {
            let mut m = self.ginv.clone();
            m += &self.delta;
            self.m = Some(m.llt(Side::Lower).map_err(|_| SolveError::Singular)?);
        }
        Ok(self.m.as_ref().expect("just made"))
    }

    /// The translation of node `d0` (in T) of the current structure under the force `f`
    /// on its three translations.
    ///
    /// # Errors
    /// The current structure is singular.
    pub fn touch(&mut self, d0: usize, f: [f64; 3]) -> Result<[f64; 3], SolveError> {
        let s = self.slot(d0).expect("a touched node in T");
        let t = self.len();
        let mut rhs = Mat::<f64>::zeros(t, 1);
        for c in 0..3 {
            rhs[(s * 6 + c, 0)] = f[c];
        }
        let u = self.m()?.solve(rhs);
        Ok([u[(s * 6, 0)], u[(s * 6 + 1, 0)], u[(s * 6 + 2, 0)]])
    }

    /// Queues the displacement of the current structure under
    /// f = Σ_c w_c·(base load c) + Pδ (`delta` per DOF of T, slot-major), to be given by the
    /// next [`Batch::displacements`] with the others queued since.
    ///
    /// # Errors
    /// The current structure is singular.
    pub fn queue_displacement(&mut self, w: &[f64], delta: &[f64]) -> Result<(), SolveError> {
        let t = self.len();
        if t == 0 {
            self.queued.push((w.to_vec(), Vec::new()));
            return Ok(());
        }
        // a = PᵀK_a⁻¹f₀ + Gδ; u_T = M⁻¹G⁻¹a.
        let mut a = Mat::<f64>::zeros(t, 1);
        for i in 0..t {
            let row = self.nodes[i / 6] + i % 6;
            let mut acc: f64 = w.iter().enumerate().map(|(c, wc)| wc * self.base[(row, c)]).sum();
            for (j, dj) in delta.iter().enumerate() {
                if *dj != 0.0 {
                    acc += self.g[(i, j)] * dj;
                }
            }
            a[(i, 0)] = acc;
        }
        let q = &self.ginv * &a;
        let ut = self.m()?.solve(q);
        // c = δ − Δu_T.
        let du = &self.delta * &ut;
        let coef: Vec<f64> = (0..t).map(|i| delta[i] - du[(i, 0)]).collect();
        self.queued.push((w.to_vec(), coef));
        Ok(())
    }

    /// The queued displacements, one column each (every DOF), in the order queued; the
    /// queue empties.
    pub fn displacements(&mut self) -> Mat<f64> {
        let queued = std::mem::take(&mut self.queued);
        let s = queued.len();
        let tp = 6 * self.present;
        // Zc for the present nodes' part of c: QᵀL⁻ᵀ(W·c).
        let mut y = Mat::<f64>::zeros(self.n, s);
        if tp > 0 && s > 0 {
            let c = Mat::<f64>::from_fn(tp, s, |i, j| queued[j].1[i]);
            let wc = &self.w.values * &c;
            for j in 0..s {
                for (r, &row) in self.w.rows.iter().enumerate() {
                    y[(row, j)] = wc[(r, j)];
                }
            }
            self.factor.backward(&mut y);
        }
        let b = self.base.ncols();
        for (j, (w, coef)) in queued.iter().enumerate() {
            for (c, &wc) in w.iter().enumerate().take(b) {
                if wc != 0.0 {
                    for i in 0..self.n {
                        y[(i, j)] += wc * self.base[(i, c)];
                    }
                }
            }
            for (k, cj) in coef.iter().enumerate().skip(tp) {
                y[(self.nodes[k / 6] + k % 6, j)] += cj;
            }
        }
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stiffness::solver::tests::{section, tower};
    use glam::DVec3;

    /// Through a run of strands added after the factorization, the batch's touches and
    /// displacements are those of the structure factored afresh after each strand.
    #[test]
    fn a_run_matches_a_fresh_factorization_after_every_strand() {
        let (verts, clamped, strands) = tower(4, 8);
        let mut frame = Frame::new(&verts, &clamped, &strands, &section(), 1e-6).unwrap();
        let a = strands.len() / 2;
        for i in 0..a {
            frame.add(i);
        }
        let run = a..a + 12;
        let mut nodes: Vec<usize> = Vec::new();
        for i in run.clone() {
            for v in strands[i] {
                if let Some(d0) = frame.dof(v) {
                    if !nodes.contains(&d0) {
                        nodes.push(d0);
                    }
                }
            }
        }
        let n = frame.dofs();
        // Base loads: a downward weight on every node, and a sideways one.
        let base = Mat::<f64>::from_fn(n, 2, |r, c| match (r % 6, c) {
            (2, 0) => -0.01,
            (0, 1) => 0.003,
            _ => 0.0,
        });
        let mut batch = Batch::new(&frame, &nodes, base.clone()).unwrap();
        let mut expected = Vec::new();
        for i in run.clone() {
            let first: Vec<usize> = strands[i].iter().filter_map(|&v| frame.dof(v)).filter(|&d0| !frame.node_present(d0)).collect();
            frame.add(i);
            batch.add(&frame, i, &first);
            let fresh = frame.factor().unwrap();
            // A touch at the strand's upper end, against a fresh solve.
            let d0 = frame.dof(strands[i][1]).unwrap();
            let f = DVec3::new(0.2, -0.5, -1.0);
            let got = DVec3::from(batch.touch(d0, f.to_array()).unwrap());
            let mut rhs = Mat::<f64>::zeros(n, 1);
            for c in 0..3 {
                rhs[(d0 + c, 0)] = f[c];
            }
            fresh.solve(&mut rhs);
            let want = DVec3::new(rhs[(d0, 0)], rhs[(d0 + 1, 0)], rhs[(d0 + 2, 0)]);
            assert!((got - want).length() <= 1e-9 * want.length(), "strand {i}: touch {got} against {want}");
            // The base loads weighted, plus a load on T's first slot.
            let w = [1.0, -2.0];
            let mut delta = vec![0.0; batch.len()];
            delta[1] = 0.05;
            batch.queue_displacement(&w, &delta).unwrap();
            let mut rhs = Mat::<f64>::from_fn(n, 1, |r, _| w[0] * base[(r, 0)] + w[1] * base[(r, 1)]);
            rhs[(nodes[0] + 1, 0)] += 0.05;
            // The placeholder diagonal of a node not printed yet carries no load.
            for d0 in (0..n).step_by(6) {
                if !frame.node_present(d0) {
                    for c in 0..6 {
                        rhs[(d0 + c, 0)] = 0.0;
                    }
                }
            }
            fresh.solve(&mut rhs);
            expected.push(rhs);
        }
        let got = batch.displacements();
        assert_eq!(got.ncols(), run.len());
        for (j, want) in expected.iter().enumerate() {
            // Only printed nodes' displacements mean anything.
            for d0 in (0..n).step_by(6).filter(|&d0| frame.node_present(d0)) {
                for c in 0..6 {
                    let (g, w) = (got[(d0 + c, j)], want[(d0 + c, 0)]);
                    assert!((g - w).abs() <= 1e-9 * want.norm_max(), "step {j}, DOF {}: {g} against {w}", d0 + c);
                }
            }
        }
    }
}
