//! A run of steps analysed on one factorization, through the Schur complement on the
//! degrees of freedom T that the run's strands touch (all known in advance).
//!
//! With K_a the factored structure, Z = K_a⁻¹P (P selects T) and G = PᵀZ, the structure
//! after more strands is K = K_a + PΔPᵀ (Δ dense on T) and M = G⁻¹ + Δ is the inverse of
//! PᵀK⁻¹P, so a load f_T on T moves T by u_T = M⁻¹f_T, and a load f = f₀ + Pδ moves the
//! whole structure by u = K_a⁻¹f₀ + Z(δ − Δu_T) with u_T = M⁻¹G⁻¹(PᵀK_a⁻¹f₀ + Gδ). One
//! multi-column solve per run (Z's columns and K_a⁻¹ of the run's base loads); each step
//! then costs one dense t×t Cholesky and one n×t product. Nodes first printed after the
//! factorization keep a decoupled unit diagonal in K_a, so their columns of Z are unit
//! vectors and cost no solve. Knows no schedules: loads and strands come from the caller.

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

use super::solver::{Frame, SolveError};

/// The run: T, Z, G⁻¹ and the accumulated update Δ.
pub struct Batch {
    n: usize,
    /// T's nodes (first DOF), six DOFs each; those printed at the factorization first.
    nodes: Vec<usize>,
    /// Of `nodes`, how many were printed at the factorization.
    present: usize,
    /// Slot in T per free node (first DOF / 6), `u32::MAX` outside T.
    slot: Vec<u32>,
    /// n × (b + 6·present): K_a⁻¹ of the caller's `b` base loads, then Z's columns of the
    /// present nodes (the other nodes' columns are unit vectors).
    zp: Mat<f64>,
    base_loads: usize,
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
        let b = loads.ncols();
        let mut zp = Mat::<f64>::zeros(n, b + 6 * present);
        zp.subcols_mut(0, b).copy_from(&loads);
        for (i, &d0) in order[..present].iter().enumerate() {
            for c in 0..6 {
                zp[(d0 + c, b + 6 * i + c)] = 1.0;
            }
        }
        frame.factor()?.solve(&mut zp);
        let t = 6 * order.len();
        let mut g = Mat::<f64>::identity(t, t);
        let tp = 6 * present;
        for i in 0..tp {
            let row = order[i / 6] + i % 6;
            for j in 0..tp {
                g[(i, j)] = zp[(row, b + j)];
            }
        }
        // Symmetrize: the solve leaves a rounding-level asymmetry.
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
        Ok(Batch { n, nodes: order, present, slot, zp, base_loads: b, ginv, g, delta: Mat::zeros(t, t), m: None })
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

    /// K_a⁻¹ of base load `c` (column `c` of the loads given to [`Batch::new`]).
    pub fn base(&self, c: usize) -> faer::ColRef<'_, f64> {
        self.zp.col(c)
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

    /// The displacement of the current structure under f = Σ_c w_c·(base load c) + Pδ
    /// (`delta` per DOF of T, slot-major), every DOF.
    ///
    /// # Errors
    /// The current structure is singular.
    pub fn displacement(&mut self, w: &[f64], delta: &[f64]) -> Result<Vec<f64>, SolveError> {
        let t = self.len();
        let b = self.base_loads;
        let mut y0 = vec![0.0; self.n];
        for (c, &wc) in w.iter().enumerate() {
            if wc != 0.0 {
                for (y, z) in y0.iter_mut().zip(self.zp.col(c).iter()) {
                    *y += wc * z;
                }
            }
        }
        if t == 0 {
            return Ok(y0);
        }
        // a = PᵀK_a⁻¹f₀ + Gδ; u_T = M⁻¹G⁻¹a.
        let mut a = Mat::<f64>::zeros(t, 1);
        for i in 0..t {
            let mut acc = y0[self.nodes[i / 6] + i % 6];
            for (j, dj) in delta.iter().enumerate() {
                if *dj != 0.0 {
                    acc += self.g[(i, j)] * dj;
                }
            }
            a[(i, 0)] = acc;
        }
        let q = &self.ginv * &a;
        let ut = self.m()?.solve(q);
        // coef = δ − Δu_T.
        let du = &self.delta * &ut;
        let coef: Vec<f64> = (0..t).map(|i| delta[i] - du[(i, 0)]).collect();
        let tp = 6 * self.present;
        if tp > 0 {
            let c = faer::Col::<f64>::from_fn(tp, |j| coef[j]);
            let y = self.zp.subcols(b, tp) * &c;
            for (yi, v) in y0.iter_mut().zip(y.iter()) {
                *yi += v;
            }
        }
        for (j, cj) in coef.iter().enumerate().skip(tp) {
            y0[self.nodes[j / 6] + j % 6] += cj;
        }
        Ok(y0)
    }
}
