//! Writes a mesh's faces as binary STL bytes (fan-triangulated polygons), so that an
//! external slicer such as CuraEngine sees exactly the placed model. Returns bytes; the
//! caller writes the file ([`crate::io::write_atomic`]). Reads nothing.

use crate::mesh::WireMesh;

/// Binary STL of `mesh`'s faces, in its own frame (the printing frame, mm, once placed).
/// A mesh without faces gives a valid STL with no triangles.
pub fn stl_bytes(mesh: &WireMesh) -> Vec<u8> {
    let v = mesh.vertices();
    let tris: Vec<[usize; 3]> = mesh.faces().iter().flat_map(|f| (1..f.len().saturating_sub(1)).map(move |i| [f[0], f[i], f[i + 1]])).collect();
    let mut out = Vec::with_capacity(84 + 50 * tris.len());
    let mut header = [0u8; 80];
    let text = b"wireplan placed mesh (printing frame, mm)";
    header[..text.len()].copy_from_slice(text);
    out.extend_from_slice(&header);
    out.extend_from_slice(&(tris.len().min(u32::MAX as usize) as u32).to_le_bytes());
    for [a, b, c] in tris {
        let n = (v[b] - v[a]).cross(v[c] - v[a]).normalize_or_zero();
        for x in [n, v[a], v[b], v[c]] {
            for k in 0..3 {
                out.extend_from_slice(&(x[k] as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{read_stl, ReadLimits};

    #[test]
    fn round_trips_through_the_stl_reader() {
        let (m, _) = WireMesh::try_new(crate::generate::cube_with_blind_hole(2, 0, 0, 10.0)).unwrap();
        let bytes = stl_bytes(&m);
        assert_eq!(bytes.len(), 84 + 50 * 2 * m.faces().len());
        let raw = read_stl(&bytes, std::path::Path::new("x.stl"), &ReadLimits::default()).unwrap();
        let (back, _) = WireMesh::try_new(raw).unwrap();
        assert_eq!(back.vertices().len(), m.vertices().len());
        // Quads became two triangles each: the edges are the quads' plus one diagonal each.
        assert_eq!(back.edges().len(), m.edges().len() + m.faces().len());
    }
}
