//! Mesh preparation between reading and planning, one operation per file: quad recovery
//! for triangulated inputs (`quads`), face recovery for edge-only inputs (`faces`), and
//! base preparation of the placed mesh (`flatten`, `cut`). Each operation takes a mesh and
//! returns a new, re-validated mesh with a report of what it changed. Reads no files,
//! parses no flags and plans nothing.

mod cut;
mod faces;
mod flatten;
mod matching;
mod quads;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::mesh::{MeshError, RawMesh, VertexId, Warning, WarningKind, WireMesh};
use crate::place::Placement;

pub use cut::{cut_base, CutReport};
pub use faces::{recover_faces, FaceOptions, FaceReport};
pub use flatten::{flatten_base, FlattenReport};
pub use quads::{recover_quads, QuadOptions, QuadReport};

/// Why a preparation step could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
#[allow(missing_docs)] // variant fields are described by the messages
pub enum PrepError {
    /// A base distance is negative or not a number.
    #[error("{what} {mm} mm is not a non-negative number")]
    BadDistance { what: &'static str, mm: f64 },
    /// The cut plane lies at or above the top of the model.
    #[error("cutting {height_mm} mm above the lowest point leaves nothing of the model, which is {model_mm:.3} mm tall")]
    CutRemovesAll { height_mm: f64, model_mm: f64 },
    /// The prepared mesh failed validation.
    #[error("the prepared mesh is invalid: {0}")]
    Mesh(#[from] MeshError),
}

/// Which preparation steps to run; `None` skips a step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PrepOptions {
    /// Pair triangles into quads ([`recover_quads`]).
    pub quads: Option<QuadOptions>,
    /// Turn short cycles of free edges into faces ([`recover_faces`]).
    pub faces: Option<FaceOptions>,
    /// Cut the placed model this far above its lowest point ([`cut_base`]).
    pub cut_base_mm: Option<f64>,
    /// Snap vertices this close to the lowest point onto it ([`flatten_base`]).
    pub flatten_base_mm: Option<f64>,
}

/// What the preparation steps did; a step that did not run is absent.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PrepReport {
    /// Quad recovery.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quads: Option<QuadReport>,
    /// Face recovery.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub faces: Option<FaceReport>,
    /// Base cut.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cut: Option<CutReport>,
    /// Base flattening.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flatten: Option<FlattenReport>,
    /// What re-validating the prepared meshes dropped or welded.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<Warning>,
}

impl PrepReport {
    /// Whether no step ran.
    pub fn is_empty(&self) -> bool {
        self.quads.is_none() && self.faces.is_none() && self.cut.is_none() && self.flatten.is_none()
    }

    /// One line per step that ran, then the re-validation warnings, for the user.
    pub fn summary(&self) -> Vec<Warning> {
        let mut out = Vec::new();
        if let Some(q) = &self.quads {
            out.push(Warning {
                kind: WarningKind::PrepQuads,
                message: format!(
                    "quad recovery: {} of {} triangles paired into {} quads ({} well shaped{}), {} triangles left, {} diagonal edges removed",
                    2 * q.quads,
                    q.triangles_in,
                    q.quads,
                    q.well_shaped_pairs,
                    if q.completed { format!(", {} by completing the matching", q.completion_pairs) } else { String::new() },
                    q.triangles_left,
                    q.edges_removed
                ),
            });
        }
        if let Some(f) = &self.faces {
            out.push(Warning {
                kind: WarningKind::PrepFaces,
                message: format!(
                    "face recovery: {} faces from edge cycles ({} triangles, {} quads, {} pentagons), {} edges stay free, {} boundary edges, {} orientation conflicts",
                    f.faces_added, f.added_by_arity[0], f.added_by_arity[1], f.added_by_arity[2], f.free_edges_after, f.boundary_edges, f.orientation_conflicts
                ),
            });
        }
        if let Some(c) = &self.cut {
            out.push(Warning {
                kind: WarningKind::PrepCutBase,
                message: format!(
                    "base cut at {} mm: {} vertices and {} edges removed, {} edges cut, {} faces clipped, {} platform loop edges added ({} closed loops)",
                    c.height_mm, c.vertices_removed, c.edges_removed, c.edges_cut, c.faces_clipped, c.loop_edges_added, c.loops
                ),
            });
        }
        if let Some(f) = &self.flatten {
            out.push(Warning {
                kind: WarningKind::PrepFlattenBase,
                message: format!(
                    "base flattened within {} mm: {} vertices moved onto the platform (at most {:.3} mm), {} vertices on it",
                    f.tolerance_mm, f.vertices_moved, f.max_move_mm, f.vertices_on_base
                ),
            });
        }
        out.extend(self.warnings.iter().cloned());
        out
    }
}

/// Runs the connectivity steps that `opts` asks for, quads first, then faces, on a
/// validated mesh in any frame (before or after placement).
///
/// # Errors
/// When the prepared mesh fails validation (not expected for valid input).
pub fn prepare_connectivity(mesh: &WireMesh, opts: &PrepOptions) -> Result<(WireMesh, PrepReport), PrepError> {
    let mut report = PrepReport::default();
    let mut mesh = mesh.clone();
    if let Some(q) = &opts.quads {
        let (m, r) = recover_quads(&mesh, q)?;
        mesh = m;
        report.warnings.extend(r.warnings.iter().cloned());
        report.quads = Some(r);
    }
    if let Some(f) = &opts.faces {
        let (m, r) = recover_faces(&mesh, f)?;
        mesh = m;
        report.warnings.extend(r.warnings.iter().cloned());
        report.faces = Some(r);
    }
    Ok((mesh, report))
}

/// Runs the base steps that `opts` asks for on a *placed* mesh (printing frame, mm): the
/// cut first, then flattening. Returns the mesh, the placement updated by the shift the
/// cut made (the model rests on z = 0 and is centred again), and `report` extended.
///
/// # Errors
/// A negative or non-finite distance; a cut that leaves nothing.
pub fn prepare_base(mesh: &WireMesh, placement: &Placement, opts: &PrepOptions, mut report: PrepReport) -> Result<(WireMesh, Placement, PrepReport), PrepError> {
    let mut mesh = mesh.clone();
    let mut placement = placement.clone();
    if let Some(mm) = opts.cut_base_mm {
        let (m, r) = cut_base(&mesh, mm)?;
        mesh = m;
        for k in 0..3 {
            placement.translation[k] += r.shift_mm[k];
        }
        report.warnings.extend(r.warnings.iter().cloned());
        report.cut = Some(r);
    }
    if let Some(mm) = opts.flatten_base_mm {
        let (m, r) = flatten_base(&mesh, mm)?;
        mesh = m;
        report.warnings.extend(r.warnings.iter().cloned());
        report.flatten = Some(r);
    }
    // Re-validation can drop vertices (welded or left without edges).
    let (lo, hi) = mesh.bbox();
    placement.size_mm = (hi - lo).to_array();
    Ok((mesh, placement, report))
}

/// The edges of `mesh` that belong to no face, as vertex pairs.
fn free_lines(mesh: &WireMesh) -> Vec<[VertexId; 2]> {
    mesh.free_edges().into_iter().map(|e| mesh.edges()[e]).collect()
}

/// Builds a validated mesh from prepared parts, dropping vertices nothing uses (silently:
/// the operations remove them on purpose) and keeping the grounded marks.
fn rebuild(vertices: Vec<DVec3>, faces: Vec<Vec<VertexId>>, lines: Vec<[VertexId; 2]>, grounded: &[bool]) -> Result<(WireMesh, Vec<Warning>), PrepError> {
    let mut used = vec![false; vertices.len()];
    for &v in faces.iter().flatten().chain(lines.iter().flatten()) {
        if let Some(u) = used.get_mut(v) {
            *u = true;
        }
    }
    let mut compact = vec![usize::MAX; vertices.len()];
    let mut positions = Vec::with_capacity(vertices.len());
    let mut marks = Vec::new();
    for (i, p) in vertices.iter().enumerate() {
        if used[i] {
            compact[i] = positions.len();
            if grounded.get(i).copied().unwrap_or(false) {
                marks.push(positions.len());
            }
            positions.push(*p);
        }
    }
    // An index past the end stays out of range, so validation reports it.
    let map = |v: usize| compact.get(v).copied().filter(|&c| c != usize::MAX).unwrap_or(usize::MAX);
    let faces = faces.iter().map(|f| f.iter().map(|&v| map(v)).collect()).collect();
    let lines = lines.iter().map(|l| [map(l[0]), map(l[1])]).collect();
    let raw = RawMesh { positions, faces, lines, grounded: marks, ..RawMesh::default() };
    Ok(WireMesh::try_new(raw)?)
}

/// The grounded marks of `mesh`, one per vertex.
fn grounded_marks(mesh: &WireMesh) -> Vec<bool> {
    (0..mesh.vertices().len()).map(|v| mesh.is_grounded(v)).collect()
}

/// Angle between two vectors, degrees (0 when either is zero).
fn angle_deg(u: DVec3, v: DVec3) -> f64 {
    u.cross(v).length().atan2(u.dot(v)).to_degrees()
}
