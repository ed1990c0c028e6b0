//! Placement of a mesh into the printing frame: up axis to +z, optional scale to a
//! height, resting on z = 0 and centred on the platform's rotation axis. Knows nothing
//! of collisions or files.

use std::fmt;
use std::str::FromStr;

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use crate::mesh::{VertexId, WireMesh};

/// Which axis of the input points up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum UpAxis {
    /// +X up.
    #[serde(rename = "+x")]
    PosX,
    /// −X up.
    #[serde(rename = "-x")]
    NegX,
    /// +Y up (OBJ and glTF default).
    #[serde(rename = "+y")]
    PosY,
    /// −Y up.
    #[serde(rename = "-y")]
    NegY,
    /// +Z up (3MF, STL and frame JSON default).
    #[serde(rename = "+z")]
    PosZ,
    /// −Z up.
    #[serde(rename = "-z")]
    NegZ,
}

impl UpAxis {
    /// The rotation taking this axis to +z, proper (det = 1), chosen so that +Y up maps
    /// the file's −Z (glTF's "front") to −Y.
    pub fn rotation(self) -> DMat3 {
        match self {
            UpAxis::PosZ => DMat3::IDENTITY,
            UpAxis::NegZ => DMat3::from_cols(DVec3::X, -DVec3::Y, -DVec3::Z),
            // (x, y, z) -> (x, -z, y)
            UpAxis::PosY => DMat3::from_cols(DVec3::X, DVec3::Z, -DVec3::Y),
            // (x, y, z) -> (x, z, -y)
            UpAxis::NegY => DMat3::from_cols(DVec3::X, -DVec3::Z, DVec3::Y),
            // (x, y, z) -> (-z, y, x)
            UpAxis::PosX => DMat3::from_cols(DVec3::Z, DVec3::Y, -DVec3::X),
            // (x, y, z) -> (z, y, -x)
            UpAxis::NegX => DMat3::from_cols(-DVec3::Z, DVec3::Y, DVec3::X),
        }
    }
}

impl FromStr for UpAxis {
    type Err = String;
    fn from_str(s: &str) -> Result<UpAxis, String> {
        Ok(match s {
            "+x" | "x" => UpAxis::PosX,
            "-x" => UpAxis::NegX,
            "+y" | "y" => UpAxis::PosY,
            "-y" => UpAxis::NegY,
            "+z" | "z" => UpAxis::PosZ,
            "-z" => UpAxis::NegZ,
            _ => return Err(format!("unknown up axis `{s}` (use +x, -x, +y, -y, +z or -z)")),
        })
    }
}

impl fmt::Display for UpAxis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            UpAxis::PosX => "+x",
            UpAxis::NegX => "-x",
            UpAxis::PosY => "+y",
            UpAxis::NegY => "-y",
            UpAxis::PosZ => "+z",
            UpAxis::NegZ => "-z",
        })
    }
}

/// How to place a mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaceOptions {
    /// Which input axis is up.
    pub up: UpAxis,
    /// An extra rotation applied after `up` (the automatic orientation's choice).
    pub extra_rotation: DMat3,
    /// Millimetres per input unit when no height is asked for.
    pub unit_mm: f64,
    /// Scale uniformly so the model is this tall (mm).
    pub height_mm: Option<f64>,
}

/// What placement did, written into outputs so they can be traced back to the input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    /// Up axis used.
    pub up: UpAxis,
    /// Full rotation applied (row-major 3×3), after which the scale and translation.
    pub rotation: [[f64; 3]; 3],
    /// Uniform scale, mm per input unit.
    pub scale: f64,
    /// Translation after rotation and scale, mm.
    pub translation: [f64; 3],
    /// Size of the placed model, mm.
    pub size_mm: [f64; 3],
    /// Vertices the source marks as grounded that were lifted above the platform and were
    /// put onto it (z = 0), and the largest such lift, mm.
    pub grounded_snapped: (usize, f64),
}

/// Why a mesh could not be placed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
#[allow(missing_docs)] // variant fields are described by the messages
pub enum PlaceError {
    /// A requested height needs a model with some height.
    #[error("the model is flat along the up axis ({up}), so it cannot be scaled to a height")]
    Flat { up: UpAxis },
    /// The requested height is not a positive number.
    #[error("height {0} mm is not a positive number")]
    BadHeight(f64),
    /// The placed model is larger than any print (or its size overflows).
    #[error("the placed model measures {} x {} x {} mm, more than {max} mm along an axis: are the units right? (--height rescales it)", size[0], size[1], size[2])]
    TooLarge { size: [f64; 3], max: f64 },
}

/// Places `mesh` into the printing frame.
///
/// # Errors
/// A height for a flat model, a non-positive height, a placed model larger than
/// [`crate::tolerance::MAX_EXTENT_MM`].
pub fn place(mesh: &WireMesh, opts: &PlaceOptions) -> Result<(WireMesh, Placement), PlaceError> {
    let rot = opts.extra_rotation * opts.up.rotation();
    let rotated: Vec<DVec3> = mesh.vertices().iter().map(|p| rot * *p).collect();
    let (lo, hi) = crate::mesh::bbox(&rotated);
    let scale = match opts.height_mm {
        Some(h) => {
            if !(h.is_finite() && h > 0.0) {
                return Err(PlaceError::BadHeight(h));
            }
            let z = hi.z - lo.z;
            if z <= 0.0 {
                return Err(PlaceError::Flat { up: opts.up });
            }
            h / z
        }
        None => opts.unit_mm,
    };
    let centre = DVec3::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), lo.z) * scale;
    let t = -centre;
    let mut placed = mesh.map_vertices(|p| {
        let mut q = rot * p * scale + t;
        if q.z.abs() < 1e-12 {
            q.z = 0.0;
        }
        q
    });
    // Grounded vertices rest on the build plate by the source's word: put them there when
    // they are close to it. Farther up, moving them would change the model, so they stay
    // and are not taken as supported ([`grounded_above_platform`]).
    let snap = |v: usize, z: f64| placed.is_grounded(v) && z > 0.0 && z <= crate::tolerance::GROUNDED_SNAP_MM;
    let lifts: Vec<f64> = (0..placed.vertices().len()).filter(|&v| snap(v, placed.vertices()[v].z)).map(|v| placed.vertices()[v].z).collect();
    let grounded_snapped = (lifts.len(), lifts.iter().copied().fold(0.0, f64::max));
    if !lifts.is_empty() {
        placed = placed.map_vertices_indexed(|v, p| if snap(v, p.z) { glam::DVec3::new(p.x, p.y, 0.0) } else { p });
    }
    let size = (hi - lo) * scale;
    let max = crate::tolerance::MAX_EXTENT_MM;
    if !(size.is_finite() && size.max_element() <= max && scale.is_finite()) {
        return Err(PlaceError::TooLarge { size: size.to_array(), max });
    }
    let r = rot.transpose().to_cols_array_2d(); // rows of rot
    Ok((placed, Placement { up: opts.up, rotation: r, scale, translation: t.to_array(), size_mm: size.to_array(), grounded_snapped }))
}

/// Vertices that rest on the platform: within `tolerance_mm` of z = 0 — the rule `check`
/// applies. A vertex the source marks as grounded (frame JSON `is_grounded`) that the
/// placement leaves higher does not rest on it: a strand from it would start in mid-air
/// ([`grounded_above_platform`] lists those, for a warning).
pub fn platform_vertices(mesh: &WireMesh, tolerance_mm: f64) -> Vec<bool> {
    mesh.vertices().iter().map(|p| p.z <= tolerance_mm).collect()
}

/// Vertices the source marks as grounded that lie more than `tolerance_mm` above the
/// platform once placed.
pub fn grounded_above_platform(mesh: &WireMesh, tolerance_mm: f64) -> Vec<VertexId> {
    (0..mesh.vertices().len()).filter(|&v| mesh.is_grounded(v) && mesh.vertices()[v].z > tolerance_mm).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::RawMesh;

    #[test]
    fn up_rotations_take_axis_to_z_and_are_proper() {
        for (up, v) in [
            (UpAxis::PosX, DVec3::X),
            (UpAxis::NegX, -DVec3::X),
            (UpAxis::PosY, DVec3::Y),
            (UpAxis::NegY, -DVec3::Y),
            (UpAxis::PosZ, DVec3::Z),
            (UpAxis::NegZ, -DVec3::Z),
        ] {
            let r = up.rotation();
            assert!((r * v - DVec3::Z).length() < 1e-12, "{up}");
            assert!((r.determinant() - 1.0).abs() < 1e-12, "{up}");
            assert_eq!(up.to_string().parse::<UpAxis>().unwrap(), up);
        }
    }

    #[test]
    fn placement_rests_centres_and_scales() {
        let raw = RawMesh {
            positions: vec![DVec3::new(1.0, 2.0, 3.0), DVec3::new(3.0, 6.0, 4.0), DVec3::new(2.0, 2.0, 5.0)],
            faces: vec![vec![0, 1, 2]],
            ..RawMesh::default()
        };
        let (m, _) = WireMesh::try_new(raw).unwrap();
        let opts = PlaceOptions { up: UpAxis::PosY, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: Some(80.0) };
        let (p, info) = place(&m, &opts).unwrap();
        let (lo, hi) = p.bbox();
        assert!(lo.z.abs() < 1e-12);
        assert!((hi.z - 80.0).abs() < 1e-9);
        assert!((lo.x + hi.x).abs() < 1e-9 && (lo.y + hi.y).abs() < 1e-9);
        assert!((info.scale - 20.0).abs() < 1e-12);
        let plat = platform_vertices(&p, 0.1);
        assert_eq!(plat.iter().filter(|b| **b).count(), 2);
    }

    #[test]
    fn grounded_vertices_near_the_platform_are_put_onto_it_and_far_ones_are_not() {
        // Lowest vertex at z = 0; grounded vertices 3 mm and 8 mm up, and one not grounded.
        let raw = RawMesh {
            positions: vec![
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(10.0, 0.0, 3.0),
                DVec3::new(0.0, 10.0, 8.0),
                DVec3::new(10.0, 10.0, 2.0),
                DVec3::new(5.0, 5.0, 20.0),
            ],
            faces: vec![vec![0, 1, 4], vec![1, 3, 4], vec![3, 2, 4], vec![2, 0, 4]],
            grounded: vec![0, 1, 2],
            ..RawMesh::default()
        };
        let (m, _) = WireMesh::try_new(raw).unwrap();
        let opts = PlaceOptions { up: UpAxis::PosZ, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: None };
        let (p, info) = place(&m, &opts).unwrap();
        let z: Vec<f64> = p.vertices().iter().map(|v| v.z).collect();
        assert_eq!(z, vec![0.0, 0.0, 8.0, 2.0, 20.0]);
        assert_eq!(info.grounded_snapped, (1, 3.0));
        assert_eq!(grounded_above_platform(&p, 0.1), vec![2]);
        assert_eq!(platform_vertices(&p, 0.1), vec![true, true, false, false, false]);
    }
}
