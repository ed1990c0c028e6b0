//! Base flattening of a placed mesh: vertices within a distance of the lowest point are
//! moved straight down onto it, so a remeshed model that almost rests on its base rests
//! on it with every such vertex. Changes only heights; keeps the connectivity (apart from
//! what re-validation welds or drops when moved vertices meet).

use serde::{Deserialize, Serialize};

use super::{free_lines, grounded_marks, rebuild, PrepError};
use crate::mesh::{Warning, WireMesh};

/// What [`flatten_base`] did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlattenReport {
    /// The distance asked for, mm.
    pub tolerance_mm: f64,
    /// Vertices moved down.
    pub vertices_moved: usize,
    /// The largest move, mm.
    pub max_move_mm: f64,
    /// Vertices at the lowest height afterwards.
    pub vertices_on_base: usize,
    /// What re-validation dropped or welded.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<Warning>,
}

/// Moves every vertex of `mesh` less than `tolerance_mm` above the lowest vertex down to
/// the lowest height (z = 0 for a placed mesh).
///
/// # Errors
/// A negative or non-finite `tolerance_mm`.
pub fn flatten_base(mesh: &WireMesh, tolerance_mm: f64) -> Result<(WireMesh, FlattenReport), PrepError> {
    if !(tolerance_mm.is_finite() && tolerance_mm >= 0.0) {
        return Err(PrepError::BadDistance { what: "flatten distance", mm: tolerance_mm });
    }
    let z0 = mesh.bbox().0.z;
    let mut moved = 0;
    let mut max_move: f64 = 0.0;
    let vertices: Vec<_> = mesh
        .vertices()
        .iter()
        .map(|&p| {
            let dz = p.z - z0;
            if dz > 0.0 && dz <= tolerance_mm {
                moved += 1;
                max_move = max_move.max(dz);
                p.with_z(z0)
            } else {
                p
            }
        })
        .collect();
    let faces = mesh.faces().to_vec();
    let (out, warnings) = rebuild(vertices, faces, free_lines(mesh), &grounded_marks(mesh))?;
    let vertices_on_base = out.vertices().iter().filter(|p| p.z <= z0).count();
    Ok((out, FlattenReport { tolerance_mm, vertices_moved: moved, max_move_mm: max_move, vertices_on_base, warnings }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::RawMesh;
    use glam::DVec3;

    #[test]
    fn near_base_vertices_move_down_and_the_rest_stay() {
        let raw = RawMesh {
            positions: vec![
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(10.0, 0.0, 0.3),
                DVec3::new(10.0, 10.0, 1.9),
                DVec3::new(0.0, 10.0, 2.5),
                DVec3::new(5.0, 5.0, 20.0),
            ],
            faces: vec![vec![0, 1, 4], vec![1, 2, 4], vec![2, 3, 4], vec![3, 0, 4]],
            lines: vec![[0, 2]],
            ..RawMesh::default()
        };
        let (m, _) = WireMesh::try_new(raw).unwrap();
        let (f, r) = flatten_base(&m, 2.0).unwrap();
        assert_eq!((r.vertices_moved, r.vertices_on_base), (2, 3));
        assert!((r.max_move_mm - 1.9).abs() < 1e-12);
        assert_eq!(f.vertices()[3].z, 2.5);
        assert_eq!(f.vertices()[1].z, 0.0);
        assert_eq!((f.edges().len(), f.faces().len(), f.free_edges().len()), (m.edges().len(), 4, 1));
        assert!(flatten_base(&m, -1.0).is_err());
        assert!(flatten_base(&m, f64::NAN).is_err());
        let (same, r) = flatten_base(&m, 0.0).unwrap();
        assert_eq!((r.vertices_moved, same.vertices()), (0, m.vertices()));
    }

    #[test]
    fn vertices_meeting_on_the_base_are_welded() {
        // A vertical edge shorter than the distance collapses to a point and is dropped.
        let raw = RawMesh {
            positions: vec![DVec3::new(0.0, 0.0, 0.0), DVec3::new(0.0, 0.0, 0.5), DVec3::new(3.0, 0.0, 0.0), DVec3::new(0.0, 0.0, 9.0)],
            lines: vec![[0, 1], [1, 2], [1, 3]],
            ..RawMesh::default()
        };
        let (m, _) = WireMesh::try_new(raw).unwrap();
        let (f, r) = flatten_base(&m, 1.0).unwrap();
        assert_eq!(r.vertices_moved, 1);
        assert_eq!((f.vertices().len(), f.edges().len()), (3, 2));
        assert!(r.warnings.iter().any(|w| w.kind == crate::mesh::WarningKind::WeldedVertices), "{:?}", r.warnings);
    }
}
