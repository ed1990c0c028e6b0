//! Wavefront OBJ reader (via `tobj`, triangulation off): polygon faces stay polygons and
//! `l` lines become free edges. Materials are ignored; a missing `mtllib` is fine.

use std::io::BufReader;
use std::path::Path;

use glam::DVec3;

use super::{ReadError, ReadErrorKind, ReadLimits};
use crate::mesh::RawMesh;

/// Reads an OBJ document from memory, within the default [`ReadLimits`].
///
/// # Errors
/// As [`read_obj_limited`].
pub fn read_obj(bytes: &[u8], path: &Path) -> Result<RawMesh, ReadError> {
    read_obj_limited(bytes, path, &ReadLimits::default())
}

/// Reads an OBJ document from memory.
///
/// # Errors
/// Unparsable numbers, face or line indices past the end, nothing to read, more vertices
/// than `limits.max_vertices` or more faces and lines than `limits.max_elements()`.
pub fn read_obj_limited(bytes: &[u8], path: &Path, limits: &ReadLimits) -> Result<RawMesh, ReadError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| ReadError::new(path, ReadErrorKind::Syntax(format!("not UTF-8 text (byte {})", e.valid_up_to()))))?;
    // Our own pass first: it knows line numbers, which tobj does not report, and it
    // collects `l` elements, which tobj drops.
    let scan = scan(text, path, limits)?;
    let opts = tobj::LoadOptions { triangulate: false, single_index: false, ignore_points: true, ignore_lines: true };
    let mut reader = BufReader::new(bytes);
    let (models, _) = tobj::load_obj_buf(&mut reader, &opts, |_| Ok(Default::default()))
        .map_err(|e| ReadError::new(path, ReadErrorKind::Syntax(format!("{e}"))))?;
    let mut raw = RawMesh::default();
    for m in &models {
        let mesh = &m.mesh;
        let base = raw.positions.len();
        raw.positions.extend(mesh.positions.chunks_exact(3).map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)));
        let mut at = 0usize;
        let arities: Vec<u32> = if mesh.face_arities.is_empty() { vec![3; mesh.indices.len() / 3] } else { mesh.face_arities.clone() };
        for n in arities {
            let n = n as usize;
            let face = mesh.indices.get(at..at + n).ok_or_else(|| ReadError::new(path, ReadErrorKind::Syntax("face index list is shorter than its arity".into())))?;
            raw.faces.push(face.iter().map(|&i| base + i as usize).collect());
            at += n;
        }
    }
    // Lines index the file's global vertex list; append those positions (welding merges
    // them with the faces' copies).
    if !scan.lines.is_empty() {
        let base = raw.positions.len();
        raw.positions.extend(scan.vertices.iter().copied());
        raw.lines.extend(scan.lines.iter().map(|&[a, b]| [base + a, base + b]));
    }
    if raw.faces.is_empty() && raw.lines.is_empty() {
        return Err(ReadError::new(path, ReadErrorKind::Syntax("no faces (`f`) or lines (`l`) found".into())));
    }
    Ok(raw)
}

struct Scan {
    vertices: Vec<DVec3>,
    lines: Vec<[usize; 2]>,
}

/// Checks `v`, `f` and `l` lines with their line numbers; returns vertices and segments.
fn scan(text: &str, path: &Path, limits: &ReadLimits) -> Result<Scan, ReadError> {
    let mut vertices = Vec::new();
    let mut lines = Vec::new();
    let mut pending: Vec<(usize, Vec<i64>, &'static str)> = Vec::new();
    for (no, line) in text.lines().enumerate() {
        let lineno = no + 1;
        let at = |msg: String| ReadError::at(path, format!("line {lineno}"), ReadErrorKind::Syntax(msg));
        let line = line.split('#').next().unwrap_or("");
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let mut c = [0.0f64; 3];
                for (k, slot) in c.iter_mut().enumerate() {
                    let tok = it.next().ok_or_else(|| at(format!("vertex has {k} coordinates, needs 3")))?;
                    *slot = tok.parse().map_err(|_| at(format!("`{tok}` is not a number")))?;
                }
                vertices.push(DVec3::from(c));
                if vertices.len() > limits.max_vertices {
                    return Err(ReadError::at(
                        path,
                        format!("line {lineno}"),
                        ReadErrorKind::TooLarge(format!("more than {} vertices (raise it with --max-vertices)", limits.max_vertices)),
                    ));
                }
            }
            Some(kind @ ("f" | "l")) => {
                let mut idx = Vec::new();
                for tok in it {
                    let first = tok.split('/').next().unwrap_or("");
                    let i: i64 = first.parse().map_err(|_| at(format!("`{tok}` is not a vertex index")))?;
                    if i == 0 {
                        return Err(at("vertex index 0 (OBJ indices start at 1)".into()));
                    }
                    // Relative indices count back from the vertices read so far.
                    let abs = if i < 0 { vertices.len() as i64 + i } else { i - 1 };
                    idx.push(abs);
                }
                let need = if kind == "f" { 3 } else { 2 };
                if idx.len() < need {
                    return Err(at(format!("`{kind}` needs at least {need} vertices, has {}", idx.len())));
                }
                pending.push((lineno, idx, if kind == "f" { "face" } else { "line" }));
                if pending.len() > limits.max_elements() {
                    return Err(ReadError::at(
                        path,
                        format!("line {lineno}"),
                        ReadErrorKind::TooLarge(format!("more than {} faces and lines (raise --max-vertices)", limits.max_elements())),
                    ));
                }
            }
            _ => {}
        }
    }
    let n = vertices.len() as i64;
    for (lineno, idx, what) in &pending {
        if let Some(bad) = idx.iter().find(|&&i| i < 0 || i >= n) {
            return Err(ReadError::at(
                path,
                format!("line {lineno}"),
                ReadErrorKind::Syntax(format!("{what} refers to vertex {} but the file has {n} vertices", bad + 1)),
            ));
        }
        if *what == "line" {
            for w in idx.windows(2) {
                lines.push([w[0] as usize, w[1] as usize]);
            }
        }
    }
    Ok(Scan { vertices, lines })
}

/// Writes a mesh as OBJ text (`v`, `f` for faces, `l` for free edges), 1-based, with a
/// header comment line.
pub fn obj_text(mesh: &crate::mesh::WireMesh, header: &str) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    for line in header.lines() {
        let _ = writeln!(s, "# {line}");
    }
    for p in mesh.vertices() {
        let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
    }
    for f in mesh.faces() {
        s.push('f');
        for v in f {
            let _ = write!(s, " {}", v + 1);
        }
        s.push('\n');
    }
    for e in mesh.free_edges() {
        let [a, b] = mesh.edges()[e];
        let _ = writeln!(s, "l {} {}", a + 1, b + 1);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_obj_reads_back() {
        let (m, _) = crate::mesh::WireMesh::try_new(crate::generate::woven_sticks(2.0)).unwrap();
        let text = obj_text(&m, "woven sticks");
        let raw = read_obj(text.as_bytes(), Path::new("w.obj")).unwrap();
        let (back, _) = crate::mesh::WireMesh::try_new(raw).unwrap();
        assert_eq!(back.edges(), m.edges());
        let (c, _) = crate::mesh::WireMesh::try_new(crate::generate::cube_with_blind_hole(4, 1, 2, 10.0)).unwrap();
        let raw = read_obj(obj_text(&c, "").as_bytes(), Path::new("c.obj")).unwrap();
        assert_eq!(crate::mesh::WireMesh::try_new(raw).unwrap().0.faces().len(), c.faces().len());
    }

    #[test]
    fn keeps_polygons_and_lines() {
        let text = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 4\nl 1 5\n";
        let raw = read_obj(text, Path::new("t.obj")).unwrap();
        assert_eq!(raw.faces.len(), 1);
        assert_eq!(raw.faces[0].len(), 4);
        assert_eq!(raw.lines.len(), 1);
    }

    #[test]
    fn index_past_end_names_the_line() {
        let text = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 9\n";
        let e = read_obj(text, Path::new("bad.obj")).unwrap_err().to_string();
        assert!(e.contains("bad.obj") && e.contains("line 4") && e.contains("vertex 9"), "{e}");
    }
}
