//! Touch compliance for the planner (issue 16, `--stiffness order`): an oracle over the
//! strands printed so far — the frame of every mesh edge over `stiffness::solver`, strands
//! switched on as the traversal prints them, answered through the Schur complement on the
//! nodes touched since a lazy refactorization — and the scoring hooks the strip builder
//! calls when it chooses the next edge: a closure onto a floppy printed vertex is left for
//! later, when more wire holds it. The compliance is the translation under 1 N along −z
//! (orientations are chosen after the order); the schedule's figures are
//! `stiffness::analyse`'s, not these. Changes no constraint: it only ranks what the strip
//! builder may print next.

use glam::DVec3;

use super::Traverser;
use crate::mesh::{EdgeId, VertexId, WireMesh};
use crate::schedule::StiffnessMaterial;
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

use crate::stiffness::solver::{Factor, Frame};
use crate::tolerance::STIFFNESS_MIN_STRAND_MM;

/// Degrees of freedom the oracle's low-rank update may hold before it refactors.
const TOUCH_UPDATE_DOFS: usize = 72;

/// What `--stiffness order` asks of the planner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TouchOptions {
    /// The strands' material.
    pub material: StiffnessMaterial,
    /// Touches above this compliance (mm/N) are avoided where another choice exists.
    pub max_compliance: Option<f64>,
}

/// The compliance of the partial print at its vertices: the frame's factorization made
/// lazily, and since then the Schur complement M = G⁻¹ + Δ on the nodes T that printed
/// strands or questions touched (G = PᵀK_a⁻¹P, Δ the strands added after the factorization),
/// so that a question about a node of T costs a t×t solve and no sparse solve.
pub(crate) struct TouchOracle {
    frame: Frame,
    factor: Option<Factor>,
    /// Per free node (first DOF / 6): printed when the factorization was made.
    base_present: Vec<bool>,
    /// T's nodes (first DOF), six DOFs each, and each free node's slot (`u32::MAX`: none).
    nodes: Vec<usize>,
    slot: Vec<u32>,
    /// G and Δ on T (t × t, inside `cap` × `cap`).
    g: Mat<f64>,
    delta: Mat<f64>,
    /// Cholesky factor of M for the current epoch.
    m: Option<(u64, faer::linalg::solvers::Llt<f64>)>,
    clamped: Vec<bool>,
    /// Per vertex: (epoch, compliance) of the last answer.
    cache: Vec<(u64, f64)>,
    epoch: u64,
    max: Option<f64>,
    /// Sum and count of the compliances of the closures printed so far.
    taken: (f64, usize),
}

impl TouchOracle {
    /// The oracle of `mesh` (printing frame) with nothing printed; `None` when the frame
    /// cannot be built (a strand too short for a stiffness), in which case the planner
    /// orders as without it.
    pub(crate) fn new(mesh: &WireMesh, platform: &[bool], opts: &TouchOptions) -> Option<TouchOracle> {
        let strands: Vec<[usize; 2]> = mesh.edges().to_vec();
        let verts: Vec<DVec3> = mesh.vertices().to_vec();
        let frame = Frame::new(&verts, platform, &strands, &crate::stiffness::section(&opts.material), STIFFNESS_MIN_STRAND_MM).ok()?;
        let nn = frame.dofs() / 6;
        let cap = TOUCH_UPDATE_DOFS;
        Some(TouchOracle {
            frame,
            factor: None,
            base_present: vec![false; nn],
            nodes: Vec::new(),
            slot: vec![u32::MAX; nn],
            g: Mat::zeros(cap, cap),
            delta: Mat::zeros(cap, cap),
            m: None,
            clamped: platform.to_vec(),
            cache: vec![(u64::MAX, 0.0); verts.len()],
            epoch: 0,
            max: opts.max_compliance,
            taken: (0.0, 0),
        })
    }

    /// Factors the structure printed so far; T empties.
    fn refactor(&mut self) -> Option<()> {
        for &d in &self.nodes {
            self.slot[d / 6] = u32::MAX;
        }
        self.nodes.clear();
        self.m = None;
        self.factor = None;
        for (i, p) in self.base_present.iter_mut().enumerate() {
            *p = self.frame.node_present(i * 6);
        }
        self.factor = Some(self.frame.factor().ok()?);
        Some(())
    }

    /// Puts node `d0` into T; false when T is full (refactor first).
    fn join(&mut self, d0: usize) -> bool {
        if self.slot[d0 / 6] != u32::MAX {
            return true;
        }
        let t = 6 * self.nodes.len();
        if t + 6 > TOUCH_UPDATE_DOFS {
            return false;
        }
        let Some(factor) = &self.factor else { return false };
        let n = self.frame.dofs();
        for r in 0..t + 6 {
            for c in 0..6 {
                self.g[(r, t + c)] = 0.0;
                self.g[(t + c, r)] = 0.0;
                self.delta[(r, t + c)] = 0.0;
                self.delta[(t + c, r)] = 0.0;
            }
        }
        if self.base_present[d0 / 6] {
            let mut z = Mat::<f64>::zeros(n, 6);
            for c in 0..6 {
                z[(d0 + c, c)] = 1.0;
            }
            factor.solve(&mut z);
            for c in 0..6 {
                for (i, &di) in self.nodes.iter().enumerate() {
                    for r in 0..6 {
                        let v = z[(di + r, c)];
                        self.g[(6 * i + r, t + c)] = v;
                        self.g[(t + c, 6 * i + r)] = v;
                    }
                }
                for r in 0..6 {
                    self.g[(t + r, t + c)] = 0.5 * (z[(d0 + r, c)] + z[(d0 + c, r)]);
                }
            }
        } else {
            for c in 0..6 {
                self.g[(t + c, t + c)] = 1.0;
            }
        }
        self.slot[d0 / 6] = self.nodes.len() as u32;
        self.nodes.push(d0);
        self.m = None;
        true
    }

    /// Edge `e` is printed.
    pub(crate) fn print(&mut self, e: EdgeId) {
        if self.frame.has(e) {
            return;
        }
        let (ends, _) = self.frame.strand(e);
        let mut first: Vec<usize> = ends.iter().flatten().copied().filter(|&d| !self.frame.node_present(d)).collect();
        first.dedup();
        self.frame.add(e);
        self.epoch += 1;
        self.m = None;
        if self.factor.is_none() {
            return;
        }
        if !ends.iter().flatten().all(|&d| self.join(d)) {
            // T is full: the next question refactors.
            self.factor = None;
            return;
        }
        let (ends, k) = self.frame.strand(e);
        let at: [Option<usize>; 2] = [ends[0].map(|d| self.slot[d / 6] as usize), ends[1].map(|d| self.slot[d / 6] as usize)];
        for r in 0..12 {
            let Some(sr) = at[r / 6] else { continue };
            for c in 0..12 {
                let Some(sc) = at[c / 6] else { continue };
                self.delta[(sr * 6 + r % 6, sc * 6 + c % 6)] += k[r][c];
            }
        }
        for d0 in first {
            let s = self.slot[d0 / 6] as usize;
            for c in 0..6 {
                self.delta[(s * 6 + c, s * 6 + c)] -= 1.0;
            }
        }
    }

    /// The translation (mm) of vertex `v` under 1 N along −z now: 0 on the platform,
    /// `None` where no printed wire holds it (no touch) or the structure cannot be solved.
    pub(crate) fn compliance(&mut self, v: VertexId) -> Option<f64> {
        if self.clamped[v] {
            return Some(0.0);
        }
        let d0 = self.frame.dof(v)?;
        if !self.frame.node_present(d0) {
            return None;
        }
        if self.cache[v].0 == self.epoch {
            return Some(self.cache[v].1);
        }
        if self.factor.is_none() || !self.join(d0) {
            self.refactor()?;
            if !self.join(d0) {
                return None;
            }
        }
        let t = 6 * self.nodes.len();
        if self.m.as_ref().is_none_or(|(e, _)| *e != self.epoch) {
            let g = self.g.as_ref().submatrix(0, 0, t, t).to_owned();
            let ginv = g.llt(Side::Lower).ok()?.solve(Mat::<f64>::identity(t, t));
            let m = ginv + self.delta.as_ref().submatrix(0, 0, t, t);
            self.m = Some((self.epoch, m.llt(Side::Lower).ok()?));
        }
        let s = self.slot[d0 / 6] as usize;
        let mut f = Mat::<f64>::zeros(t, 1);
        f[(6 * s + 2, 0)] = -1.0;
        let u = self.m.as_ref()?.1.solve(f);
        let c = DVec3::new(u[(6 * s, 0)], u[(6 * s + 1, 0)], u[(6 * s + 2, 0)]).length();
        let c = c.is_finite().then_some(c)?;
        self.cache[v] = (self.epoch, c);
        Some(c)
    }

    /// Whether compliance `c` is over `--max-touch-compliance`.
    fn over(&self, c: f64) -> bool {
        self.max.is_some_and(|x| c > x)
    }

    /// Whether a closure of compliance `c` is left for later: over the maximum, or more
    /// than [`TOUCH_DEFER_FACTOR`] times the mean of the closures printed so far.
    fn defer(&self, c: f64) -> bool {
        self.over(c) || (self.taken.1 >= TOUCH_DEFER_MIN_CLOSURES && c > TOUCH_DEFER_FACTOR * self.taken.0 / self.taken.1 as f64)
    }
}

impl Traverser<'_> {
    /// [touch hook] The strip builder's ranking of extension `f` to far end `far`: its key
    /// (more to print, far end held) and the value compared on a tie of keys (the field).
    /// With an oracle, a closure onto a held vertex that is floppy — over
    /// `--max-touch-compliance`, or more than [`TOUCH_DEFER_FACTOR`] times the mean of the
    /// closures printed so far — is left for later: it drops below every extension with
    /// as much more to print that closes onto nothing. Without one, the key and field
    /// unchanged.
    pub(crate) fn touch_rank(&mut self, key: (usize, u8), far: VertexId, field: f64) -> ((usize, u8), f64) {
        let Some(o) = self.touch.as_mut() else { return (key, field) };
        if key.1 == 0 {
            return (key, field);
        }
        match o.compliance(far) {
            Some(c) if o.defer(c) => ((key.0, 0), TOUCH_OVER_RANK + c),
            _ => (key, field),
        }
    }

    /// [touch hook] Tells the oracle that `e` is printed towards `to`; call it before `to`
    /// is marked supported (a closure is a `to` held before).
    pub(crate) fn touch_printed(&mut self, e: EdgeId, to: VertexId) {
        if let Some(o) = self.touch.as_mut() {
            if self.progress.supported[to] {
                if let Some(c) = o.compliance(to) {
                    o.taken.0 += c;
                    o.taken.1 += 1;
                }
            }
            o.print(e);
        }
    }
}

/// A closure more compliant than this many times the mean of the closures printed so far
/// is left for later where another extension exists.
const TOUCH_DEFER_FACTOR: f64 = 1.5;

/// Closures printed before [`TOUCH_DEFER_FACTOR`] applies (the mean needs a few).
const TOUCH_DEFER_MIN_CLOSURES: usize = 8;

/// Added to the rank of a closure over the maximum so that it sorts after every field
/// value (mm) of a mesh.
const TOUCH_OVER_RANK: f64 = 1e12;
