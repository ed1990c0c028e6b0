//! The growing frame of the planner's stiffness analysis: one sparse pattern for every
//! strand that may be printed (upper triangle, six degrees of freedom per free node), its
//! symbolic Cholesky factorization (faer) made once, and the numeric values of the strands
//! printed so far; nodes not yet printed keep a decoupled unit diagonal, so every partial
//! structure factors with the same symbolic analysis. A factor solves whole, or in its two
//! halves (forward from unit loads, over the supernodes they reach; backward), for the
//! Schur-complement runs of `batch`. Knows no schedules or loads beyond
//! nodal forces; does not decide which strands are printed.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, supernodal, LltRef, SymbolicCholesky, SymbolicCholeskyRaw};
use faer::sparse::linalg::triangular_solve;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Accum, Conj, Mat, MatMut, Par, Side};
use glam::DVec3;

use super::element::{global_stiffness, BeamSection};

/// Why a partial structure has no solution.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SolveError {
    /// The factorization met a non-positive pivot: the structure is a mechanism.
    Singular,
    /// A strand is too short to have a stiffness.
    Degenerate(usize),
    /// faer could not allocate or analyse the pattern.
    Backend(String),
}

/// A frame whose strands are switched on one at a time.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Free-node index per vertex (`u32::MAX` for platform vertices and vertices no strand
    /// can reach).
    node: Vec<u32>,
    symbolic: SymbolicSparseColMat<usize>,
    /// faer's symbolic Cholesky (fill-reducing order, supernodes), shared by every factor.
    llt_symbolic: Arc<SymbolicCholesky<usize>>,
    /// Every strand's 12×12 global stiffness (shared between frames of one schedule).
    elements: Arc<Vec<[[f64; 12]; 12]>>,
    /// Per strand: the value slots of its upper entries.
    strands: Vec<StrandSlots>,
    /// Diagonal value slot per degree of freedom.
    diag: Vec<usize>,
    values: Vec<f64>,
    /// Strands attached per free node (0: the node keeps its unit placeholder).
    degree: Vec<u32>,
    present: Vec<bool>,
}

#[derive(Debug, Clone)]
struct StrandSlots {
    /// (local row, local col, value slot) for the upper-triangle entries on free DOFs.
    slots: Vec<(u8, u8, usize)>,
    ends: [usize; 2],
}

/// A numeric factorization of one partial structure, K = QᵀLLᵀQ (Q faer's fill-reducing
/// permutation). Besides whole solves it offers the two halves apart, in the elimination
/// order: [`Factor::forward_units`] (L⁻¹Q of unit loads, visiting only the supernodes the
/// loads reach) and [`Factor::backward`] (QᵀL⁻ᵀ).
pub struct Factor {
    symbolic: Arc<SymbolicCholesky<usize>>,
    values: Vec<f64>,
    n: usize,
}

/// L⁻¹Q of unit loads: the rows they reach (in the elimination order, ascending) and the
/// values there, one column per load.
pub struct Forward {
    /// Elimination-order rows where some column may be nonzero.
    pub rows: Vec<usize>,
    /// `rows.len()` × loads.
    pub values: Mat<f64>,
}

impl Factor {
    /// Solves K·u = f for several right-hand sides (columns of `rhs`, length 6·free nodes
    /// each), in place.
    pub fn solve(&self, rhs: &mut Mat<f64>) {
        debug_assert_eq!(rhs.nrows(), self.n);
        let llt = LltRef::new(&self.symbolic, &self.values);
        let mut buf = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(rhs.ncols(), Par::Seq));
        llt.solve_in_place_with_conj(Conj::No, rhs.as_mut(), Par::Seq, MemStack::new(&mut buf));
    }

    /// Whether faer chose its supernodal factorization (else the simplicial one).
    #[cfg(test)]
    pub(crate) fn is_supernodal(&self) -> bool {
        matches!(self.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_))
    }

    /// The position of DOF `d` in the elimination order.
    fn position(&self, d: usize) -> usize {
        self.symbolic.perm().map_or(d, |p| p.arrays().1[d])
    }

    /// L⁻¹Q·[e_d for d in `dofs`]: a unit load per DOF, forward-solved. On the supernodal
    /// factor only the supernodes the loads reach are visited (those with a nonzero row);
    /// a simplicial factor (small structures) is solved whole.
    pub fn forward_units(&self, dofs: &[usize]) -> Forward {
        let (n, k) = (self.n, dofs.len());
        let mut x = Mat::<f64>::zeros(n, k);
        for (j, &d) in dofs.iter().enumerate() {
            x[(self.position(d), j)] = 1.0;
        }
        let mut reached = vec![false; n];
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(sym) => {
                let l = supernodal::SupernodalLltRef::new(sym, &self.values);
                let mut tmp = Mat::<f64>::zeros(0, 0);
                for s in 0..sym.n_supernodes() {
                    let sn = l.supernode(s);
                    let (start, size) = (sn.start(), sn.val().ncols());
                    let top = x.as_ref().subrows(start, size);
                    if top.col_iter().all(|c| c.iter().all(|v| *v == 0.0)) {
                        continue;
                    }
                    reached[start..start + size].iter_mut().for_each(|r| *r = true);
                    let (l_top, l_bot) = sn.val().split_at_row(size);
                    let mut x_top = x.as_mut().subrows_mut(start, size);
                    faer::linalg::triangular_solve::solve_lower_triangular_in_place(l_top, x_top.as_mut(), Par::Seq);
                    let pattern = sn.pattern();
                    tmp.resize_with(pattern.len(), k, |_, _| 0.0);
                    faer::linalg::matmul::matmul(tmp.as_mut(), Accum::Replace, l_bot, x_top.as_ref(), 1.0, Par::Seq);
                    for j in 0..k {
                        for (idx, &i) in pattern.iter().enumerate() {
                            x[(i, j)] -= tmp[(idx, j)];
                        }
                    }
                }
            }
            SymbolicCholeskyRaw::Simplicial(sym) => {
                let l = SparseColMatRef::new(sym.factor(), &self.values);
                triangular_solve::solve_lower_triangular_in_place(l, Conj::No, x.as_mut(), Par::Seq);
                reached.iter_mut().for_each(|r| *r = true);
            }
        }
        let rows: Vec<usize> = (0..n).filter(|&i| reached[i]).collect();
        let values = Mat::from_fn(rows.len(), k, |r, j| x[(rows[r], j)]);
        Forward { rows, values }
    }

    /// QᵀL⁻ᵀ·x for columns `x` given in the elimination order, in place: with `x = L⁻¹Q·f`
    /// it finishes the solve of K·u = f.
    pub fn backward(&self, x: &mut Mat<f64>) {
        debug_assert_eq!(x.nrows(), self.n);
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(sym) => {
                let l = supernodal::SupernodalLltRef::new(sym, &self.values);
                let mut buf = MemBuffer::new(sym.solve_in_place_scratch::<f64>(x.ncols(), Par::Seq));
                l.l_transpose_solve_with_conj(Conj::No, x.as_mut(), Par::Seq, MemStack::new(&mut buf));
            }
            SymbolicCholeskyRaw::Simplicial(sym) => {
                let l = SparseColMatRef::new(sym.factor(), &self.values);
                triangular_solve::solve_lower_triangular_transpose_in_place(l, Conj::No, x.as_mut(), Par::Seq);
            }
        }
        if let Some(p) = self.symbolic.perm() {
            let inv = p.arrays().1;
            let permuted = x.clone();
            unpermute(x.as_mut(), &permuted, inv);
        }
    }
}

/// `out[i] = x[inv[i]]`, column by column.
fn unpermute(mut out: MatMut<'_, f64>, x: &Mat<f64>, inv: &[usize]) {
    for j in 0..x.ncols() {
        for (i, &p) in inv.iter().enumerate() {
            out[(i, j)] = x[(p, j)];
        }
    }
}

/// The global 12×12 stiffness of every strand (vertex pairs over `vertices`), to share
/// between frames of the same strands ([`Frame::with_elements`]).
///
/// # Errors
/// A strand shorter than `min_len` (its index).
pub fn element_matrices(vertices: &[DVec3], strands: &[[usize; 2]], section: &BeamSection, min_len: f64) -> Result<Vec<[[f64; 12]; 12]>, SolveError> {
    strands.iter().enumerate().map(|(i, &[a, b])| global_stiffness(vertices[a], vertices[b], section, min_len).ok_or(SolveError::Degenerate(i))).collect()
}

impl Frame {
    /// The frame of `strands` (vertex pairs) over `vertices`, with the vertices marked in
    /// `clamped` fixed in all six degrees of freedom. No strand is printed yet.
    ///
    /// # Errors
    /// A strand shorter than `min_len` (its index), or faer failing on the pattern.
    pub fn new(vertices: &[DVec3], clamped: &[bool], strands: &[[usize; 2]], section: &BeamSection, min_len: f64) -> Result<Frame, SolveError> {
        let elements = Arc::new(element_matrices(vertices, strands, section, min_len)?);
        Frame::with_elements(clamped, strands, elements)
    }

    /// The frame of the first `strands.len()` strands whose stiffnesses are `elements`
    /// (from [`element_matrices`], possibly of more strands), `clamped` per vertex.
    ///
    /// # Errors
    /// faer failing on the pattern.
    pub fn with_elements(clamped: &[bool], strands: &[[usize; 2]], elements: Arc<Vec<[[f64; 12]; 12]>>) -> Result<Frame, SolveError> {
        debug_assert!(elements.len() >= strands.len());
        let mut node = vec![u32::MAX; clamped.len()];
        let mut nfree = 0u32;
        for &[a, b] in strands {
            for v in [a, b] {
                if !clamped[v] && node[v] == u32::MAX {
                    node[v] = nfree;
                    nfree += 1;
                }
            }
        }
        let nfree = nfree as usize;
        let ndof = nfree * 6;
        // Per free node y, the free nodes x ≤ y a strand joins it to, ascending (y last):
        // the node blocks of the upper triangle in y's six columns.
        let mut below: Vec<Vec<u32>> = (0..nfree as u32).map(|y| vec![y]).collect();
        for &[a, b] in strands {
            let (na, nb) = (node[a], node[b]);
            if na != u32::MAX && nb != u32::MAX && na != nb {
                below[na.max(nb) as usize].push(na.min(nb));
            }
        }
        for l in &mut below {
            l.sort_unstable();
            l.dedup();
        }
        // Column 6y + c holds rows 6x..6x+6 of every x < y, then 6y..=6y+c.
        let mut col_ptr = Vec::with_capacity(ndof + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0usize);
        for (y, xs) in below.iter().enumerate() {
            for c in 0..6 {
                for &x in xs {
                    let rows = if x as usize == y { c + 1 } else { 6 };
                    row_idx.extend((0..rows).map(|r| x as usize * 6 + r));
                }
                col_ptr.push(row_idx.len());
            }
        }
        // The value slot of (row, col), row ≤ col, both in the pattern.
        let slot = |r: usize, c: usize| -> usize {
            let p = below[c / 6].binary_search(&((r / 6) as u32)).expect("a node block in the pattern");
            col_ptr[c] + 6 * p + r % 6
        };
        let diag: Vec<usize> = (0..ndof).map(|d| slot(d, d)).collect();
        let mut out = Vec::with_capacity(strands.len());
        for &[a, b] in strands {
            let mut slots = Vec::new();
            let gn = [node[a], node[b]];
            for lr in 0..12 {
                for lc in 0..12 {
                    let (nr, nc) = (gn[lr / 6], gn[lc / 6]);
                    if nr == u32::MAX || nc == u32::MAX {
                        continue;
                    }
                    let (gr, gc) = (nr as usize * 6 + lr % 6, nc as usize * 6 + lc % 6);
                    if gr <= gc {
                        slots.push((lr as u8, lc as u8, slot(gr, gc)));
                    }
                }
            }
            out.push(StrandSlots { slots, ends: [a, b] });
        }
        let nnz = row_idx.len();
        let symbolic = SymbolicSparseColMat::new_checked(ndof, ndof, col_ptr, None, row_idx);
        let llt_symbolic = Arc::new(factorize_symbolic_cholesky(symbolic.as_ref(), Side::Upper, Default::default(), Default::default()).map_err(|e| SolveError::Backend(format!("{e:?}")))?);
        let mut values = vec![0.0; nnz];
        for &d in &diag {
            values[d] = 1.0;
        }
        Ok(Frame { node, symbolic, llt_symbolic, elements, strands: out, diag, values, degree: vec![0; nfree], present: vec![false; strands.len()] })
    }

    /// Degrees of freedom of the whole pattern.
    pub fn dofs(&self) -> usize {
        self.diag.len()
    }

    /// The first of the six DOF indices of vertex `v`, or `None` for a clamped vertex or
    /// one no strand reaches.
    pub fn dof(&self, v: usize) -> Option<usize> {
        let n = *self.node.get(v)?;
        (n != u32::MAX).then_some(n as usize * 6)
    }

    /// Strand `i`'s global 12×12 stiffness and the first DOF of each end (`None` when
    /// clamped).
    pub fn strand(&self, i: usize) -> ([Option<usize>; 2], &[[f64; 12]; 12]) {
        let st = &self.strands[i];
        ([self.dof(st.ends[0]), self.dof(st.ends[1])], &self.elements[i])
    }

    /// Whether the free node whose first DOF is `d0` has a printed strand.
    pub fn node_present(&self, d0: usize) -> bool {
        self.degree[d0 / 6] > 0
    }

    /// Whether strand `i` is printed.
    pub fn has(&self, i: usize) -> bool {
        self.present[i]
    }

    /// Prints strand `i` (its index in the list given to [`Frame::new`]); twice is once.
    pub fn add(&mut self, i: usize) {
        if self.present[i] {
            return;
        }
        self.present[i] = true;
        let s = &self.strands[i];
        let k = &self.elements[i];
        for v in s.ends {
            if let Some(d0) = self.dof(v) {
                let n = d0 / 6;
                if self.degree[n] == 0 {
                    for d in d0..d0 + 6 {
                        self.values[self.diag[d]] -= 1.0;
                    }
                }
                self.degree[n] += 1;
            }
        }
        // A strand whose ends are the same free node's block twice does not occur
        // (`Frame::new` refuses zero-length strands), so each slot is hit once per pair.
        for &(lr, lc, slot) in &s.slots {
            self.values[slot] += k[lr as usize][lc as usize];
        }
    }

    /// Factors the structure printed so far.
    ///
    /// # Errors
    /// [`SolveError::Singular`] when it is a mechanism.
    pub fn factor(&self) -> Result<Factor, SolveError> {
        let mat = SparseColMatRef::new(self.symbolic.as_ref(), &self.values);
        let sym = &self.llt_symbolic;
        let mut values = vec![0.0; sym.len_val()];
        let mut buf = MemBuffer::try_new(sym.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())).map_err(|e| SolveError::Backend(format!("{e:?}")))?;
        match sym.factorize_numeric_llt(&mut values, mat, Side::Upper, Default::default(), Par::Seq, MemStack::new(&mut buf), Default::default()) {
            Ok(_) => Ok(Factor { symbolic: Arc::clone(sym), values, n: self.dofs() }),
            // The only numeric failure is a non-positive pivot.
            Err(_) => Err(SolveError::Singular),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// An `m × m` lattice tower of `h` layers 10 mm apart (layer 0 clamped): verticals,
    /// both horizontal directions and one diagonal per cell, strand by strand from the
    /// bottom, so every prefix is held by the platform.
    pub(crate) fn tower(m: usize, h: usize) -> (Vec<DVec3>, Vec<bool>, Vec<[usize; 2]>) {
        let id = |i: usize, j: usize, k: usize| (k * m + j) * m + i;
        let mut verts = vec![DVec3::ZERO; m * m * h];
        for k in 0..h {
            for j in 0..m {
                for i in 0..m {
                    // A slight skew, so that no two strands are parallel by construction.
                    verts[id(i, j, k)] = DVec3::new(10.0 * i as f64 + 0.7 * k as f64, 10.0 * j as f64 + 0.3 * (i * k) as f64, 10.0 * k as f64);
                }
            }
        }
        let clamped = (0..verts.len()).map(|v| v < m * m).collect();
        let mut strands = Vec::new();
        for k in 1..h {
            for j in 0..m {
                for i in 0..m {
                    strands.push([id(i, j, k - 1), id(i, j, k)]);
                    if i + 1 < m && j + 1 < m {
                        strands.push([id(i, j, k - 1), id(i + 1, j + 1, k)]);
                    }
                }
            }
            for j in 0..m {
                for i in 0..m {
                    if i + 1 < m {
                        strands.push([id(i, j, k), id(i + 1, j, k)]);
                    }
                    if j + 1 < m {
                        strands.push([id(i, j, k), id(i, j + 1, k)]);
                    }
                }
            }
        }
        (verts, clamped, strands)
    }

    pub(crate) fn section() -> BeamSection {
        BeamSection { ea: 1759.3, ei: 70.4, gj: 52.1 }
    }

    /// The forward half from unit loads, scattered and finished by the backward half, is
    /// the whole solve; on both of faer's factorizations and on a partial structure.
    #[test]
    fn forward_and_backward_halves_make_the_whole_solve() {
        let mut kinds = Vec::new();
        for (m, h, printed) in [(2, 3, 1.0), (5, 10, 1.0), (5, 10, 0.6)] {
            let (verts, clamped, strands) = tower(m, h);
            let mut frame = Frame::new(&verts, &clamped, &strands, &section(), 1e-6).unwrap();
            for i in 0..(printed * strands.len() as f64) as usize {
                frame.add(i);
            }
            let factor = frame.factor().unwrap();
            kinds.push(factor.is_supernodal());
            let n = frame.dofs();
            // A few DOFs high in the printed part, and one near the bottom.
            let dofs: Vec<usize> = [frame.dof(strands[strands.len() / 2][1]).unwrap(), frame.dof(strands[0][1]).unwrap()].iter().flat_map(|&d0| [d0, d0 + 2, d0 + 4]).collect();
            let fw = factor.forward_units(&dofs);
            assert!(fw.rows.windows(2).all(|w| w[0] < w[1]));
            let mut x = Mat::<f64>::zeros(n, dofs.len());
            for (r, &row) in fw.rows.iter().enumerate() {
                for j in 0..dofs.len() {
                    x[(row, j)] = fw.values[(r, j)];
                }
            }
            factor.backward(&mut x);
            let mut want = Mat::<f64>::zeros(n, dofs.len());
            for (j, &d) in dofs.iter().enumerate() {
                want[(d, j)] = 1.0;
            }
            factor.solve(&mut want);
            let scale = want.norm_max();
            assert!(scale > 0.0);
            let err = (&x - &want).norm_max();
            assert!(err <= 1e-10 * scale, "m {m}, h {h}: {err} against {scale}");
        }
        assert!(kinds.contains(&true), "no supernodal factorization among the towers: {kinds:?}");
    }
}
