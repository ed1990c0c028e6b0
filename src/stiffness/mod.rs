//! Stiffness of the partial print (issue 16): a linear frame analysis of every step's
//! structure S_k — 3D Euler–Bernoulli beams with rigid joints, platform vertices clamped —
//! giving each step's self-weight deflection (gravity tilted by the step's platform pose)
//! and the touch compliance at the vertices the nozzle presses (`from` when a strand starts
//! anew, `to` when it closes onto printed wire). `element` is the beam matrix, `solver` the
//! growing sparse frame over faer's Cholesky.
//! Plans nothing and chooses no order itself; shares no code with `check::stiffness`.

pub mod batch;
pub mod element;
pub mod solver;

use std::sync::Arc;

use glam::DVec3;
use rayon::prelude::*;

use crate::printer::Printer;
use crate::schedule::{PlatformAngles, Schedule, StepStiffness, StiffnessMaterial, StiffnessReport};
use crate::tolerance::{STIFFNESS_MIN_STRAND_MM, STIFFNESS_POSE_DEG};
use batch::Batch;
use element::BeamSection;
use faer::Mat;
use solver::{Frame, SolveError};

/// Steps per unit of parallel work in [`analyse`].
const STIFFNESS_CHUNK_STEPS: usize = 128;

/// Degrees of freedom T of a run of steps may hold before the structure is refactored.
const STIFFNESS_UPDATE_DOFS: usize = 120;

/// PLA: Young's modulus, MPa.
pub const PLA_YOUNGS_MODULUS_MPA: f64 = 3500.0;
/// PLA: shear modulus, MPa.
pub const PLA_SHEAR_MODULUS_MPA: f64 = 1296.0;
/// PLA: weight per volume, N/mm³ (1.24 g/cm³ under g = 9.81 m/s²).
pub const PLA_WEIGHT_N_MM3: f64 = 1.2164e-5;

/// Why the analysis could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
#[allow(missing_docs)] // variant fields are described by the messages
pub enum StiffnessError {
    /// A material value out of range, naming the key it came from.
    #[error("`{key}` = {value}: {why}")]
    BadMaterial { key: String, value: f64, why: &'static str },
    /// S_k has a part that touches no platform vertex, or the factorization found it
    /// singular: the structure is a mechanism.
    #[error("the structure after step {step} is a mechanism (singular stiffness){}", .vertex.map(|v| format!(": vertex {v} is held by no strand path to the platform")).unwrap_or_default())]
    Mechanism { step: usize, vertex: Option<usize> },
    /// A strand of zero length.
    #[error("step {step}: its strand is shorter than {min} mm and has no beam stiffness")]
    Degenerate { step: usize, min: f64 },
    /// The sparse solver failed for another reason.
    #[error("sparse solver: {0}")]
    Backend(String),
}

/// The material of a schedule made from `printer` when the input brings none: the
/// profile's `[material]` section, PLA by default, with the profile's wire diameter.
pub fn material_from_profile(printer: &Printer) -> StiffnessMaterial {
    let m = printer.material.clone().unwrap_or_default();
    StiffnessMaterial {
        youngs_modulus_mpa: m.youngs_modulus_mpa,
        shear_modulus_mpa: m.shear_modulus_mpa,
        weight_n_mm3: m.weight_n_mm3,
        diameter_mm: m.diameter_mm.unwrap_or(printer.gcode.wire_diameter_mm),
    }
}

/// Checks a material's values; `prefix` names where they came from (`material.` for the
/// profile) so that the error names the key.
///
/// # Errors
/// E, G or d not a positive number, or a negative or non-finite weight.
pub fn validate_material(m: &StiffnessMaterial, prefix: &str) -> Result<(), StiffnessError> {
    let pos = |key: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(StiffnessError::BadMaterial { key: format!("{prefix}{key}"), value: v, why: "must be a positive number" })
        }
    };
    pos("youngs_modulus_mpa", m.youngs_modulus_mpa)?;
    pos("shear_modulus_mpa", m.shear_modulus_mpa)?;
    pos("diameter_mm", m.diameter_mm)?;
    if !(m.weight_n_mm3.is_finite() && m.weight_n_mm3 >= 0.0) {
        return Err(StiffnessError::BadMaterial { key: format!("{prefix}weight_n_mm3"), value: m.weight_n_mm3, why: "must be zero or more" });
    }
    Ok(())
}

/// The beam constants of a material: A = πd²/4, I = πd⁴/64, J = πd⁴/32.
pub fn section(m: &StiffnessMaterial) -> BeamSection {
    let d = m.diameter_mm;
    let pi = std::f64::consts::PI;
    BeamSection { ea: m.youngs_modulus_mpa * pi * d * d / 4.0, ei: m.youngs_modulus_mpa * pi * d.powi(4) / 64.0, gj: m.shear_modulus_mpa * pi * d.powi(4) / 32.0 }
}

/// Gravity's direction in the printing frame at platform pose `p`: Rᵀ·(0, 0, −1) with
/// R = R_B(b)·R_C(c).
pub fn gravity(p: PlatformAngles) -> DVec3 {
    let (sb, cb) = p.b_deg.to_radians().sin_cos();
    let (sc, cc) = p.c_deg.to_radians().sin_cos();
    // Rᵀ = R_C(c)ᵀ · R_B(b)ᵀ; R_B(b)ᵀ·(0,0,−1) = (sin b, 0, −cos b).
    let v = DVec3::new(sb, 0.0, -cb);
    // R_C(c)ᵀ rotates by −c about z.
    DVec3::new(cc * v.x + sc * v.y, -sc * v.x + cc * v.y, v.z)
}

/// Whether step `k` starts its strand anew: the first step, a start away from the previous
/// end, or a platform pose change.
pub fn starts_anew(s: &Schedule, k: usize) -> bool {
    if k == 0 {
        return true;
    }
    let (a, b) = (&s.steps[k - 1], &s.steps[k]);
    a.to != b.from || (a.platform.b_deg - b.platform.b_deg).abs() > STIFFNESS_POSE_DEG || (a.platform.c_deg - b.platform.c_deg).abs() > STIFFNESS_POSE_DEG
}

/// The frame of the first `strands` of a schedule (strand k is step k), platform vertices
/// clamped, over the element matrices of all its steps.
fn frame_of(strands: &[[usize; 2]], elements: &Arc<Vec<[[f64; 12]; 12]>>, clamped: &[bool]) -> Result<Frame, StiffnessError> {
    Frame::with_elements(clamped, strands, Arc::clone(elements)).map_err(|e| StiffnessError::Backend(format!("{e:?}")))
}

/// The first step after which part of the structure is held by no strand path to a
/// clamped vertex (union–find over the steps), with a vertex of that part.
fn first_floating(s: &Schedule, clamped: &[bool]) -> Option<(usize, usize)> {
    let nv = s.vertices.len();
    let mut parent: Vec<usize> = (0..nv).collect();
    let mut grounded: Vec<bool> = clamped.to_vec();
    let mut seen = vec![false; nv];
    let mut floating = 0usize;
    fn root(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for (k, st) in s.steps.iter().enumerate() {
        for v in [st.from, st.to] {
            if !seen[v] {
                seen[v] = true;
                if !clamped[v] {
                    floating += 1;
                }
            }
        }
        let (ra, rb) = (root(&mut parent, st.from), root(&mut parent, st.to));
        if ra != rb {
            let (ga, gb) = (grounded[ra], grounded[rb]);
            floating -= usize::from(!ga) + usize::from(!gb);
            parent[ra] = rb;
            grounded[rb] = ga || gb;
            floating += usize::from(!(ga || gb));
        }
        if floating > 0 {
            let v = [st.from, st.to].into_iter().find(|&v| {
                let r = root(&mut parent, v);
                !grounded[r]
            });
            return Some((k, v.unwrap_or(st.to)));
        }
    }
    None
}

/// Every step's figures of schedule `s` made of `m`, and their summary.
///
/// # Errors
/// A bad material (naming `material.<key>`), a zero-length strand, a mechanism.
pub fn analyse(s: &Schedule, m: &StiffnessMaterial) -> Result<StiffnessReport, StiffnessError> {
    validate_material(m, "material.")?;
    let n = s.steps.len();
    if n == 0 {
        return Ok(summarise(*m, Vec::new()));
    }
    let verts: Vec<DVec3> = s.vertices.iter().map(|&v| DVec3::from(v)).collect();
    let clamped: Vec<bool> = verts.iter().map(|p| p.z <= s.printer.platform_tolerance_mm).collect();
    // Zero-length strands are named before any chunk is analysed.
    if let Some(k) = s.steps.iter().position(|st| verts[st.from].distance(verts[st.to]).is_nan() || verts[st.from].distance(verts[st.to]) <= STIFFNESS_MIN_STRAND_MM) {
        return Err(StiffnessError::Degenerate { step: k, min: STIFFNESS_MIN_STRAND_MM });
    }
    if let Some((step, vertex)) = first_floating(s, &clamped) {
        return Err(StiffnessError::Mechanism { step, vertex: Some(vertex) });
    }
    let area = std::f64::consts::PI * m.diameter_mm * m.diameter_mm / 4.0;
    // Strand k is step k; its beam matrix is made once and shared by every chunk's frame.
    let strands: Vec<[usize; 2]> = s.steps.iter().map(|st| [st.from, st.to]).collect();
    let elements = Arc::new(solver::element_matrices(&verts, &strands, &section(m), STIFFNESS_MIN_STRAND_MM).map_err(|e| match e {
        SolveError::Degenerate(step) => StiffnessError::Degenerate { step, min: STIFFNESS_MIN_STRAND_MM },
        other => StiffnessError::Backend(format!("{other:?}")),
    })?);
    let weights: Vec<f64> = s.steps.iter().map(|st| 0.5 * m.weight_n_mm3 * area * verts[st.from].distance(verts[st.to])).collect();
    // Each chunk's frame holds only the strands up to its end: early chunks factor small
    // structures. Chunks of a fixed length keep the output independent of the thread count.
    let chunk = STIFFNESS_CHUNK_STEPS;
    let chunks: Vec<(usize, usize)> = (0..n).step_by(chunk).map(|a| (a, (a + chunk).min(n))).collect();
    let results: Vec<Result<Vec<StepStiffness>, StiffnessError>> = chunks
        .par_iter()
        .map(|&(a, b)| analyse_chunk(s, &strands, &elements, &clamped, &weights, a, b))
        .collect();
    let mut per_step = Vec::with_capacity(n);
    for r in results {
        per_step.extend(r?);
    }
    Ok(summarise(*m, per_step))
}

/// The figures of steps `a..b`: a frame of the strands up to `b`, strands `0..a` printed,
/// then runs of steps whose strands touch at most [`STIFFNESS_UPDATE_DOFS`] degrees of
/// freedom, each on one factorization ([`Batch`]).
fn analyse_chunk(s: &Schedule, strands: &[[usize; 2]], elements: &Arc<Vec<[[f64; 12]; 12]>>, clamped: &[bool], weights: &[f64], a: usize, b: usize) -> Result<Vec<StepStiffness>, StiffnessError> {
    let mut frame = frame_of(&strands[..b], elements, clamped)?;
    let nd = frame.dofs();
    let mut node_w = vec![0.0f64; nd / 6];
    let mut printed = vec![false; s.vertices.len()];
    let singular = |step: usize| {
        move |e: SolveError| match e {
            SolveError::Singular => StiffnessError::Mechanism { step, vertex: None },
            other => StiffnessError::Backend(format!("{other:?}")),
        }
    };
    // Adds strand k to the frame; returns the first DOFs of the nodes it printed first.
    let add = |frame: &mut Frame, node_w: &mut [f64], printed: &mut [bool], k: usize| -> Vec<usize> {
        let st = &s.steps[k];
        let mut first = Vec::new();
        for v in [st.from, st.to] {
            if let Some(d0) = frame.dof(v) {
                if !frame.node_present(d0) && !first.contains(&d0) {
                    first.push(d0);
                }
            }
        }
        frame.add(k);
        for v in [st.from, st.to] {
            printed[v] = true;
            if let Some(d0) = frame.dof(v) {
                node_w[d0 / 6] += weights[k];
            }
        }
        first
    };
    for k in 0..a {
        add(&mut frame, &mut node_w, &mut printed, k);
    }
    let mut out = Vec::with_capacity(b - a);
    let mut k0 = a;
    while k0 < b {
        // The run: steps k0..k1 whose free ends fit in T.
        let mut nodes: Vec<usize> = Vec::new();
        let mut k1 = k0;
        while k1 < b {
            let st = &s.steps[k1];
            let mut more: Vec<usize> = [st.from, st.to].into_iter().filter_map(|v| frame.dof(v)).filter(|d| !nodes.contains(d)).collect();
            more.dedup();
            if k1 > k0 && 6 * (nodes.len() + more.len()) > STIFFNESS_UPDATE_DOFS {
                break;
            }
            nodes.extend(more);
            k1 += 1;
        }
        // Base loads: the structure's own weights along x, y and z.
        let mut loads = Mat::<f64>::zeros(nd, 3);
        for (i, w) in node_w.iter().enumerate() {
            for c in 0..3 {
                loads[(i * 6 + c, c)] = *w;
            }
        }
        let base_w = node_w.clone();
        let mut batch = Batch::new(&frame, &nodes, loads).map_err(singular(k0.saturating_sub(1)))?;
        let t = batch.len();
        for k in k0..k1 {
            let st = &s.steps[k];
            let down = -DVec3::from(st.orientation);
            let start_wanted = starts_anew(s, k) && (clamped[st.from] || printed[st.from]);
            let end_wanted = clamped[st.to] || printed[st.to];
            let mut touch_at = |v: usize| -> Result<Option<f64>, StiffnessError> {
                if clamped[v] {
                    return Ok(Some(0.0));
                }
                let Some(d0) = frame.dof(v) else { return Ok(None) };
                let u = batch.touch(d0, down.to_array()).map_err(singular(k.saturating_sub(1)))?;
                Ok(Some(DVec3::from(u).length()))
            };
            let start = if start_wanted { touch_at(st.from)? } else { None };
            let end = if end_wanted { touch_at(st.to)? } else { None };
            let first = add(&mut frame, &mut node_w, &mut printed, k);
            batch.add(&frame, k, &first);
            let g = gravity(st.platform);
            let mut delta = vec![0.0; t];
            for (i, (w, w0)) in node_w.iter().zip(&base_w).enumerate() {
                let dw = w - w0;
                if dw != 0.0 {
                    let sl = batch.slot(i * 6).expect("a weighted node of the run in T");
                    for c in 0..3 {
                        delta[sl * 6 + c] = dw * g[c];
                    }
                }
            }
            batch.queue_displacement(&g.to_array(), &delta).map_err(singular(k))?;
            out.push(StepStiffness { max_deflection_mm: 0.0, start_compliance_mm_per_n: start, end_compliance_mm_per_n: end });
        }
        // The run's displacements, finished together.
        let y = batch.displacements();
        for (j, k) in (k0..k1).enumerate() {
            let mut max_u = 0.0f64;
            for i in 0..nd / 6 {
                max_u = max_u.max(DVec3::new(y[(i * 6, j)], y[(i * 6 + 1, j)], y[(i * 6 + 2, j)]).length());
            }
            if !max_u.is_finite() {
                return Err(StiffnessError::Mechanism { step: k, vertex: None });
            }
            out[k - a].max_deflection_mm = max_u;
        }
        k0 = k1;
    }
    Ok(out)
}

/// The summary of per-step figures: the largest deflection, the p95 (nearest rank) of every
/// non-null touch compliance, and the step of the largest one.
pub fn summarise(material: StiffnessMaterial, per_step: Vec<StepStiffness>) -> StiffnessReport {
    let max_deflection_mm = per_step.iter().map(|p| p.max_deflection_mm).fold(0.0, f64::max);
    let mut all: Vec<f64> = Vec::new();
    let mut worst: Option<(usize, f64)> = None;
    for (k, p) in per_step.iter().enumerate() {
        for c in [p.start_compliance_mm_per_n, p.end_compliance_mm_per_n].into_iter().flatten() {
            all.push(c);
            if worst.is_none_or(|(_, w)| c > w) {
                worst = Some((k, c));
            }
        }
    }
    all.sort_by(f64::total_cmp);
    let p95 = (!all.is_empty()).then(|| all[((0.95 * all.len() as f64).ceil() as usize).clamp(1, all.len()) - 1]);
    StiffnessReport { material, per_step, max_deflection_mm, p95_touch_compliance_mm_per_n: p95, worst_step: worst.map(|w| w.0) }
}
