//! Low-rank updates between refactorizations: the structure after a few more strands is
//! the factored one plus a dense update Δ on the degrees of freedom T those strands touch,
//! solved by the push-through (Woodbury) identity
//! (K + P Δ Pᵀ)⁻¹ = K⁻¹ − Z (I + Δ G)⁻¹ Δ Pᵀ K⁻¹ with Z = K⁻¹ P and G = Pᵀ Z.
//! Nodes first printed after the factorization have a decoupled unit diagonal in K, so
//! their columns of Z are unit vectors and cost no solve. Knows no schedules or loads.

use std::collections::HashMap;

use faer::linalg::solvers::Solve;
use faer::Mat;

use super::solver::{Factor, Frame, SolveError};

/// The factored structure and the strands added since.
pub struct Batch {
    factor: Factor,
    n: usize,
    /// Per free node (first DOF / 6): printed when the factorization was made.
    base_present: Vec<bool>,
    /// The nodes of T (first DOF), six DOFs each, in the order they joined.
    nodes: Vec<usize>,
    slot: HashMap<usize, usize>,
    /// Z's columns, one per DOF of T, each of length n.
    z: Vec<Vec<f64>>,
    /// Δ on T × T, row-major with stride `cap`.
    delta: Vec<f64>,
    cap: usize,
    /// (I + ΔG) factored, for the current update.
    lu: Option<faer::linalg::solvers::PartialPivLu<f64>>,
}

impl Batch {
    /// A batch over the frame's current structure, factored now, with room for `cap`
    /// updated DOFs.
    ///
    /// # Errors
    /// The structure is singular.
    pub fn new(frame: &Frame, cap: usize) -> Result<Batch, SolveError> {
        let n = frame.dofs();
        let base_present = (0..n / 6).map(|i| frame.node_present(i * 6)).collect();
        Ok(Batch { factor: frame.factor()?, n, base_present, nodes: Vec::new(), slot: HashMap::new(), z: Vec::new(), delta: vec![0.0; cap * cap], cap, lu: None })
    }

    /// DOFs in T.
    pub fn len(&self) -> usize {
        self.nodes.len() * 6
    }

    /// Whether nothing was added since the factorization.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// T's nodes (first DOFs), slot by slot.
    pub fn nodes(&self) -> &[usize] {
        &self.nodes
    }

    /// The slot of node `d0` in T, if it is there.
    pub fn slot(&self, d0: usize) -> Option<usize> {
        self.slot.get(&d0).copied()
    }

    /// Column `j` of Z (K⁻¹ applied to the unit load on T's DOF `j`).
    pub fn z(&self, j: usize) -> &[f64] {
        &self.z[j]
    }

    /// K⁻¹ of the factored structure applied to `rhs` (columns of length n), in place.
    pub fn base_solve(&self, rhs: &mut Mat<f64>) {
        self.factor.solve(rhs);
    }

    fn join(&mut self, d0: usize) -> usize {
        if let Some(&s) = self.slot.get(&d0) {
            return s;
        }
        let s = self.nodes.len();
        self.nodes.push(d0);
        self.slot.insert(d0, s);
        if self.base_present[d0 / 6] {
            let mut rhs = Mat::<f64>::zeros(self.n, 6);
            for c in 0..6 {
                rhs[(d0 + c, c)] = 1.0;
            }
            self.factor.solve(&mut rhs);
            for c in 0..6 {
                self.z.push(rhs.col(c).iter().copied().collect());
            }
        } else {
            for c in 0..6 {
                let mut col = vec![0.0; self.n];
                col[d0 + c] = 1.0;
                self.z.push(col);
            }
        }
        s
    }

    /// Adds strand `i` of `frame` (already added to the frame); `first` are the ends
    /// (first DOFs) that it printed first, whose unit placeholder leaves. Returns false,
    /// changing nothing, when T would pass the capacity: refactor instead.
    pub fn add(&mut self, frame: &Frame, i: usize, first: &[usize]) -> bool {
        let (ends, k) = frame.strand(i);
        let mut extra: Vec<usize> = ends.iter().flatten().copied().filter(|d| !self.slot.contains_key(d)).collect();
        extra.dedup();
        if self.len() + 6 * extra.len() > self.cap {
            return false;
        }
        let at: [Option<usize>; 2] = [ends[0].map(|d| self.join(d)), ends[1].map(|d| self.join(d))];
        for r in 0..12 {
            let Some(sr) = at[r / 6] else { continue };
            for c in 0..12 {
                let Some(sc) = at[c / 6] else { continue };
                self.delta[(sr * 6 + r % 6) * self.cap + sc * 6 + c % 6] += k[r][c];
            }
        }
        for d0 in first {
            let s = self.slot[d0];
            for c in 0..6 {
                self.delta[(s * 6 + c) * self.cap + s * 6 + c] -= 1.0;
            }
        }
        self.lu = None;
        true
    }

    /// Turns y = K⁻¹f of the factored structure into the solution for the updated one, in
    /// place.
    pub fn correct(&mut self, y: &mut [f64]) {
        let t = self.len();
        if t == 0 {
            return;
        }
        if self.lu.is_none() {
            let mut m = Mat::<f64>::identity(t, t);
            for i in 0..t {
                for l in 0..t {
                    let d = self.delta[i * self.cap + l];
                    if d == 0.0 {
                        continue;
                    }
                    let row = self.nodes[l / 6] + l % 6;
                    for j in 0..t {
                        m[(i, j)] += d * self.z[j][row];
                    }
                }
            }
            self.lu = Some(m.partial_piv_lu());
        }
        let mut r = Mat::<f64>::zeros(t, 1);
        for i in 0..t {
            let mut acc = 0.0;
            for l in 0..t {
                acc += self.delta[i * self.cap + l] * y[self.nodes[l / 6] + l % 6];
            }
            r[(i, 0)] = acc;
        }
        let h = self.lu.as_ref().map(|lu| lu.solve(&r)).unwrap_or(r);
        for j in 0..t {
            let hj = h[(j, 0)];
            if hj != 0.0 {
                for (yi, zi) in y.iter_mut().zip(&self.z[j]) {
                    *yi -= hj * zi;
                }
            }
        }
    }
}
