//! Touch compliance for the planner (issue 16, `--stiffness order`): an oracle over the
//! strands printed so far — the frame of every mesh edge over `stiffness::solver`, strands
//! switched on in print order, answered through the Schur complement on the nodes touched
//! since a lazy refactorization — giving each step's 3×3 compliance where it touches wire,
//! and the choice of orientations that prices those touches in: the nozzle presses along
//! −orientation, and a node of a partial shell is often tens of times stiffer in one
//! direction than another. Changes neither the order nor any constraint: orientations are
//! chosen from the same open sets. The schedule's figures are `stiffness::analyse`'s.

use glam::DVec3;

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
    epoch: u64,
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
            epoch: 0,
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

    /// The 3×3 compliance of vertex `v` now (column j: its translation under 1 N along
    /// axis j): zero on the platform, `None` where no printed wire holds it or the
    /// structure cannot be solved.
    pub(crate) fn matrix(&mut self, v: VertexId) -> Option<[DVec3; 3]> {
        if self.clamped[v] {
            return Some([DVec3::ZERO; 3]);
        }
        let u = self.translations(v, &[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])?;
        let m = [DVec3::from(u[0]), DVec3::from(u[1]), DVec3::from(u[2])];
        m.iter().all(|c| c.is_finite()).then_some(m)
    }

    /// The translations of free vertex `v` under each of `forces` (N, on its three
    /// translations) in the structure printed so far.
    fn translations(&mut self, v: VertexId, forces: &[[f64; 3]]) -> Option<Vec<[f64; 3]>> {
        let d0 = self.frame.dof(v)?;
        if !self.frame.node_present(d0) {
            return None;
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
        let mut f = Mat::<f64>::zeros(t, forces.len());
        for (j, fj) in forces.iter().enumerate() {
            for c in 0..3 {
                f[(6 * s + c, j)] = fj[c];
            }
        }
        let u = self.m.as_ref()?.1.solve(f);
        Some((0..forces.len()).map(|j| [u[(6 * s, j)], u[(6 * s + 1, j)], u[(6 * s + 2, j)]]).collect())
    }

}

/// The touches of a printed order, for the choice of orientations: per step, the 3×3
/// compliance at `from` (a touch when the step starts anew) and at `to` (when it closes
/// onto printed wire), in the structure of the steps before it; and how much a touch
/// weighs against rotation.
pub(crate) struct TouchCosts {
    pub start: Vec<Option<[DVec3; 3]>>,
    pub end: Vec<Option<[DVec3; 3]>>,
    /// Radians of rotation one mm/N of touch compliance is worth.
    pub weight: f64,
    pub max: Option<f64>,
}

impl TouchCosts {
    /// The compliances of `steps` (printed in this order) with the oracle of `opts`;
    /// `None` when the frame cannot be built or no step touches free wire. The weight makes
    /// a touch of the median compliance (mean of the three axes) worth π radians.
    pub(crate) fn new(mesh: &WireMesh, platform: &[bool], opts: &TouchOptions, steps: &[super::strips::RawStep]) -> Option<TouchCosts> {
        let mut o = TouchOracle::new(mesh, platform, opts)?;
        let (mut start, mut end) = (Vec::with_capacity(steps.len()), Vec::with_capacity(steps.len()));
        for st in steps {
            start.push(o.matrix(st.from));
            end.push(o.matrix(st.to));
            o.print(st.edge);
        }
        let mut scale: Vec<f64> = start.iter().chain(&end).flatten().map(|m| (m[0].x + m[1].y + m[2].z) / 3.0).filter(|c| *c > 0.0).collect();
        if scale.is_empty() {
            return None;
        }
        scale.sort_by(f64::total_cmp);
        let median = scale[scale.len() / 2];
        Some(TouchCosts { start, end, weight: std::f64::consts::PI / median, max: opts.max_compliance })
    }

    /// The cost (radians) of touching with compliance matrix `m` while pressing along −`d`.
    pub(crate) fn cost(&self, m: &Option<[DVec3; 3]>, d: DVec3) -> f64 {
        let Some(m) = m else { return 0.0 };
        let c = (m[0] * d.x + m[1] * d.y + m[2] * d.z).length();
        self.weight * c + if self.max.is_some_and(|x| c > x) { TOUCH_OVER_COST } else { 0.0 }
    }
}

/// The cost (radians) of a touch over `--max-touch-compliance`: more than any rotation
/// saved, so such a touch is taken only where every open orientation exceeds it.
const TOUCH_OVER_COST: f64 = 1e3;

/// [`super::strips::choose_orientations`] with the touches priced in: per strip, the path
/// through the open sets of minimum total rotation plus low tilt plus each touch's cost —
/// the closure onto `to` along the step's orientation, and the restart at `from` that
/// every change of orientation (a new platform pose) makes, as the first step of a strip
/// away from the previous end does. A touch over `--max-touch-compliance` is taken only
/// where every open orientation exceeds it.
pub(crate) fn choose_orientations(steps: &[super::strips::RawStep], dirs: &[DVec3], angles: &super::strips::Angles, touch: &TouchCosts) -> Vec<usize> {
    use super::strips::{cheapest_path, strip_runs, TILT_WEIGHT};
    let nd = dirs.len();
    let angle = |a: usize, b: usize| angles.get(a, b);
    let tilt = |a: usize| dirs[a].z.clamp(-1.0, 1.0).acos();
    let mut chosen = Vec::with_capacity(steps.len());
    let mut prev: usize = 0; // +z
    let mut prev_to: Option<VertexId> = None;
    for run in strip_runs(steps) {
        let i = run.start;
        let anew = prev_to != Some(steps[i].from);
        let layer_cost = |s: usize, c: usize| TILT_WEIGHT * tilt(c) + touch.cost(&touch.end[s], dirs[c]);
        // The restart at step i + s in orientation c, priced once per (s, c) rather than
        // once per pair of orientations: restart[s][c].
        let restart: Vec<Vec<f64>> = run
            .clone()
            .map(|s| {
                let mut r = vec![0.0; nd];
                for &c in &steps[s].open {
                    r[c as usize] = touch.cost(&touch.start[s], dirs[c as usize]);
                }
                r
            })
            .collect();
        let part = cheapest_path(
            &steps[run.clone()],
            |k| {
                let restart = if anew || k != prev { touch.cost(&touch.start[i], dirs[k]) } else { 0.0 };
                angle(prev, k) + restart + layer_cost(i, k)
            },
            |s, l, c, at| at + if l == c { 0.0 } else { angle(c, l) + restart[s][c] },
            |s, c| layer_cost(i + s, c),
            |_| 0.0,
        );
        prev = *part.last().expect("a strip has a step");
        prev_to = Some(steps[run.end - 1].to);
        chosen.extend(part);
    }
    chosen
}
