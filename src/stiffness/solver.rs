//! The growing frame of the planner's stiffness analysis: one sparse pattern for every
//! strand that may be printed (upper triangle, six degrees of freedom per free node), its
//! symbolic Cholesky factorization (faer) made once, and the numeric values of the strands
//! printed so far; nodes not yet printed keep a decoupled unit diagonal, so every partial
//! structure factors with the same symbolic analysis. Knows no schedules or loads beyond
//! nodal forces; does not decide which strands are printed.

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Mat, Side};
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
    llt_symbolic: SymbolicLlt<usize>,
    /// Per strand: its 12×12 global stiffness and the value slots of its upper entries.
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
    k: Box<[[f64; 12]; 12]>,
    /// (local row, local col, value slot) for the upper-triangle entries on free DOFs.
    slots: Vec<(u8, u8, usize)>,
    ends: [usize; 2],
}

/// A numeric factorization of one partial structure.
pub struct Factor {
    llt: Llt<usize, f64>,
    n: usize,
}

impl Factor {
    /// Solves K·u = f for several right-hand sides (columns of `rhs`, length 6·free nodes
    /// each), in place.
    pub fn solve(&self, rhs: &mut Mat<f64>) {
        debug_assert_eq!(rhs.nrows(), self.n);
        self.llt.solve_in_place(rhs.as_mut());
    }
}

impl Frame {
    /// The frame of `strands` (vertex pairs) over `vertices`, with the vertices marked in
    /// `clamped` fixed in all six degrees of freedom. No strand is printed yet.
    ///
    /// # Errors
    /// A strand shorter than `min_len` (its index), or faer failing on the pattern.
    pub fn new(vertices: &[DVec3], clamped: &[bool], strands: &[[usize; 2]], section: &BeamSection, min_len: f64) -> Result<Frame, SolveError> {
        let mut node = vec![u32::MAX; vertices.len()];
        let mut nfree = 0u32;
        for &[a, b] in strands {
            for v in [a, b] {
                if !clamped[v] && node[v] == u32::MAX {
                    node[v] = nfree;
                    nfree += 1;
                }
            }
        }
        let ndof = nfree as usize * 6;
        // Column-wise sets of upper rows (row ≤ col): node blocks joined by a strand.
        let mut cols: Vec<Vec<usize>> = (0..ndof).map(|c| vec![c]).collect();
        for &[a, b] in strands {
            let (na, nb) = (node[a], node[b]);
            for (x, y) in [(na, na), (na, nb), (nb, na), (nb, nb)] {
                if x == u32::MAX || y == u32::MAX {
                    continue;
                }
                for r in 0..6 {
                    for c in 0..6 {
                        let (gr, gc) = (x as usize * 6 + r, y as usize * 6 + c);
                        if gr <= gc {
                            cols[gc].push(gr);
                        }
                    }
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(ndof + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0usize);
        for c in cols.iter_mut() {
            c.sort_unstable();
            c.dedup();
            row_idx.extend_from_slice(c);
            col_ptr.push(row_idx.len());
        }
        let slot = |r: usize, c: usize| -> usize {
            let (lo, hi) = (col_ptr[c], col_ptr[c + 1]);
            lo + row_idx[lo..hi].binary_search(&r).expect("entry in the pattern")
        };
        let diag: Vec<usize> = (0..ndof).map(|d| slot(d, d)).collect();
        let mut out = Vec::with_capacity(strands.len());
        for (i, &[a, b]) in strands.iter().enumerate() {
            let k = global_stiffness(vertices[a], vertices[b], section, min_len).ok_or(SolveError::Degenerate(i))?;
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
            out.push(StrandSlots { k: Box::new(k), slots, ends: [a, b] });
        }
        let nnz = row_idx.len();
        let symbolic = SymbolicSparseColMat::new_checked(ndof, ndof, col_ptr, None, row_idx);
        let llt_symbolic = SymbolicLlt::try_new(symbolic.as_ref(), Side::Upper).map_err(|e| SolveError::Backend(format!("{e:?}")))?;
        let mut values = vec![0.0; nnz];
        for &d in &diag {
            values[d] = 1.0;
        }
        Ok(Frame { node, symbolic, llt_symbolic, strands: out, diag, values, degree: vec![0; nfree as usize], present: vec![false; strands.len()] })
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
        ([self.dof(st.ends[0]), self.dof(st.ends[1])], &st.k)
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
            self.values[slot] += s.k[lr as usize][lc as usize];
        }
    }

    /// Factors the structure printed so far.
    ///
    /// # Errors
    /// [`SolveError::Singular`] when it is a mechanism.
    pub fn factor(&self) -> Result<Factor, SolveError> {
        let mat = SparseColMatRef::new(self.symbolic.as_ref(), &self.values);
        match Llt::try_new_with_symbolic(self.llt_symbolic.clone(), mat, Side::Upper) {
            Ok(llt) => Ok(Factor { llt, n: self.dofs() }),
            Err(faer::sparse::linalg::LltError::Numeric(_)) => Err(SolveError::Singular),
            Err(e) => Err(SolveError::Backend(format!("{e:?}"))),
        }
    }
}
