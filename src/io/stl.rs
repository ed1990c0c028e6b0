//! STL reader, ASCII and binary: every facet becomes a triangle with its own three
//! vertices (welding happens in `WireMesh::try_new`). Normals and attribute bytes are
//! ignored; colours and other vendor extensions are not read.

use std::path::Path;

use glam::DVec3;

use super::{ReadError, ReadErrorKind, ReadLimits};
use crate::mesh::RawMesh;

const HEADER: usize = 80;
const PREFIX: usize = HEADER + 4;
const RECORD: usize = 50;

/// Reads an STL document from memory.
///
/// Binary is recognised by its size (84 + 50·n bytes for the n triangles its header
/// declares), not by the `solid` prefix, which some binary exporters also write.
///
/// # Errors
/// Truncated or mis-sized binary files (naming the first incomplete triangle), ASCII
/// syntax errors (naming the line), files with no facet, and meshes over
/// `limits.max_vertices`.
pub fn read_stl(bytes: &[u8], path: &Path, limits: &ReadLimits) -> Result<RawMesh, ReadError> {
    if bytes.is_empty() {
        return Err(ReadError::new(path, ReadErrorKind::Syntax("empty file".into())));
    }
    if let Some(n) = binary_count(bytes) {
        if n.checked_mul(RECORD) == Some(bytes.len() - PREFIX) {
            return read_binary(bytes, n, path, limits);
        }
    }
    // Binary files may start with `solid` too: text that is not UTF-8 is binary.
    let looks_ascii = trim_ascii_start(bytes).starts_with(b"solid");
    if looks_ascii && (std::str::from_utf8(bytes).is_ok() || binary_count(bytes).is_none()) {
        return read_ascii(bytes, path, limits);
    }
    match binary_count(bytes) {
        None => Err(ReadError::new(
            path,
            ReadErrorKind::Syntax(format!("{} bytes: too short for binary STL (84-byte header) and not ASCII STL (no `solid`)", bytes.len())),
        )),
        Some(n) => {
            let body = bytes.len() - PREFIX;
            let have = body / RECORD;
            let msg = format!(
                "binary STL header declares {n} triangles ({} bytes) but the file has {} bytes",
                PREFIX as u128 + RECORD as u128 * n as u128,
                bytes.len()
            );
            if have < n {
                Err(ReadError::at(path, format!("triangle {have}"), ReadErrorKind::Syntax(format!("{msg}: truncated"))))
            } else {
                Err(ReadError::at(path, format!("after triangle {}", n.saturating_sub(1)), ReadErrorKind::Syntax(format!("{msg}: trailing bytes"))))
            }
        }
    }
}

/// The triangle count of a binary header, when the file is long enough to have one.
fn binary_count(bytes: &[u8]) -> Option<usize> {
    let c: [u8; 4] = bytes.get(HEADER..PREFIX)?.try_into().ok()?;
    usize::try_from(u32::from_le_bytes(c)).ok().filter(|_| bytes.len() >= PREFIX)
}

fn trim_ascii_start(b: &[u8]) -> &[u8] {
    let start = b.iter().position(|c| !c.is_ascii_whitespace()).unwrap_or(b.len());
    &b[start..]
}

fn check_vertices(n: usize, path: &Path, limits: &ReadLimits) -> Result<(), ReadError> {
    if n > limits.max_vertices {
        return Err(ReadError::new(
            path,
            ReadErrorKind::TooLarge(format!("{n} facet vertices, over the limit of {} (raise it with --max-vertices)", limits.max_vertices)),
        ));
    }
    Ok(())
}

fn read_binary(bytes: &[u8], n: usize, path: &Path, limits: &ReadLimits) -> Result<RawMesh, ReadError> {
    if n == 0 {
        return Err(ReadError::new(path, ReadErrorKind::Syntax("binary STL with 0 triangles".into())));
    }
    check_vertices(n.saturating_mul(3), path, limits)?;
    let mut raw = RawMesh { triangles_only: true, ..RawMesh::default() };
    raw.positions.reserve(3 * n);
    raw.faces.reserve(n);
    for (t, rec) in bytes[PREFIX..].chunks_exact(RECORD).enumerate() {
        let base = raw.positions.len();
        for k in 0..3 {
            let at = 12 + 12 * k;
            let c = |j: usize| -> Result<f64, ReadError> {
                let w: [u8; 4] = rec
                    .get(at + 4 * j..at + 4 * j + 4)
                    .and_then(|s| s.try_into().ok())
                    .ok_or_else(|| ReadError::at(path, format!("triangle {t}"), ReadErrorKind::Syntax("record too short".into())))?;
                Ok(f64::from(f32::from_le_bytes(w)))
            };
            raw.positions.push(DVec3::new(c(0)?, c(1)?, c(2)?));
        }
        raw.faces.push(vec![base, base + 1, base + 2]);
    }
    Ok(raw)
}

fn read_ascii(bytes: &[u8], path: &Path, limits: &ReadLimits) -> Result<RawMesh, ReadError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = 1 + bytes[..e.valid_up_to()].iter().filter(|&&c| c == b'\n').count();
        ReadError::at(path, format!("line {line}"), ReadErrorKind::Syntax("not UTF-8 text (neither ASCII STL nor a binary STL of the right size)".into()))
    })?;
    let mut toks = Tokens::new(text);
    let mut raw = RawMesh { triangles_only: true, ..RawMesh::default() };
    let mut solids = 0usize;
    loop {
        match toks.next() {
            None => break,
            Some(("solid", line)) => {
                solids += 1;
                toks.skip_line(line);
            }
            Some((other, line)) => {
                return Err(ReadError::at(path, format!("line {line}"), ReadErrorKind::Syntax(format!("expected `solid`, found `{}`", clip(other)))));
            }
        }
        // Facets until `endsolid`.
        loop {
            let (tok, line) = toks.next().ok_or_else(|| ReadError::at(path, format!("line {}", toks.line), ReadErrorKind::Syntax("file ends inside a solid (no `endsolid`)".into())))?;
            match tok {
                "endsolid" => {
                    toks.skip_line(line);
                    break;
                }
                "facet" => {
                    toks.expect("normal", path)?;
                    for _ in 0..3 {
                        toks.number(path)?;
                    }
                    toks.expect("outer", path)?;
                    toks.expect("loop", path)?;
                    let base = raw.positions.len();
                    let mut count = 0usize;
                    loop {
                        let (t, l) = toks.next().ok_or_else(|| ReadError::at(path, format!("line {}", toks.line), ReadErrorKind::Syntax("file ends inside a facet".into())))?;
                        match t {
                            "vertex" => {
                                let p = DVec3::new(toks.number(path)?, toks.number(path)?, toks.number(path)?);
                                raw.positions.push(p);
                                count += 1;
                                check_vertices(raw.positions.len(), path, limits)?;
                            }
                            "endloop" => {
                                if count != 3 {
                                    return Err(ReadError::at(path, format!("line {l}"), ReadErrorKind::Syntax(format!("facet has {count} vertices, STL facets have 3"))));
                                }
                                break;
                            }
                            other => {
                                return Err(ReadError::at(path, format!("line {l}"), ReadErrorKind::Syntax(format!("expected `vertex` or `endloop`, found `{}`", clip(other)))));
                            }
                        }
                    }
                    toks.expect("endfacet", path)?;
                    raw.faces.push(vec![base, base + 1, base + 2]);
                }
                other => {
                    return Err(ReadError::at(path, format!("line {line}"), ReadErrorKind::Syntax(format!("expected `facet` or `endsolid`, found `{}`", clip(other)))));
                }
            }
        }
    }
    if solids == 0 || raw.faces.is_empty() {
        return Err(ReadError::new(path, ReadErrorKind::Syntax("no facets found".into())));
    }
    Ok(raw)
}

/// A token for a message, cut short if it is long.
fn clip(s: &str) -> String {
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s.to_string()
    }
}

/// Whitespace-separated tokens with their 1-based line numbers.
struct Tokens<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    current: std::str::SplitWhitespace<'a>,
    line: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Tokens<'a> {
        Tokens { lines: text.lines().enumerate(), current: "".split_whitespace(), line: 0 }
    }

    fn next(&mut self) -> Option<(&'a str, usize)> {
        loop {
            if let Some(t) = self.current.next() {
                return Some((t, self.line));
            }
            let (no, l) = self.lines.next()?;
            self.line = no + 1;
            self.current = l.split_whitespace();
        }
    }

    /// Drops the rest of line `line` (a solid's name).
    fn skip_line(&mut self, line: usize) {
        if self.line == line {
            self.current = "".split_whitespace();
        }
    }

    fn expect(&mut self, word: &str, path: &Path) -> Result<(), ReadError> {
        match self.next() {
            Some((t, _)) if t == word => Ok(()),
            Some((t, l)) => Err(ReadError::at(path, format!("line {l}"), ReadErrorKind::Syntax(format!("expected `{word}`, found `{}`", clip(t))))),
            None => Err(ReadError::at(path, format!("line {}", self.line), ReadErrorKind::Syntax(format!("file ends where `{word}` was expected")))),
        }
    }

    fn number(&mut self, path: &Path) -> Result<f64, ReadError> {
        match self.next() {
            Some((t, l)) => t.parse::<f64>().map_err(|_| ReadError::at(path, format!("line {l}"), ReadErrorKind::Syntax(format!("`{}` is not a number", clip(t))))),
            None => Err(ReadError::at(path, format!("line {}", self.line), ReadErrorKind::Syntax("file ends where a number was expected".into()))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ASCII: &str = "solid t\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 1 0\n  endloop\n endfacet\n facet normal 0 0 1\n  outer loop\n   vertex 1 0 0\n   vertex 1 1 0\n   vertex 0 1 0\n  endloop\n endfacet\nendsolid t\n";

    fn binary(tris: &[[[f32; 3]; 3]], header: &[u8]) -> Vec<u8> {
        let mut b = vec![0u8; 80];
        b[..header.len()].copy_from_slice(header);
        b.extend((tris.len() as u32).to_le_bytes());
        for t in tris {
            b.extend([0u8; 12]);
            for v in t {
                for c in v {
                    b.extend(c.to_le_bytes());
                }
            }
            b.extend([0u8; 2]);
        }
        b
    }

    fn lim() -> ReadLimits {
        ReadLimits::default()
    }

    #[test]
    fn ascii_two_facets() {
        let raw = read_stl(ASCII.as_bytes(), Path::new("t.stl"), &lim()).unwrap();
        assert_eq!(raw.faces.len(), 2);
        assert_eq!(raw.positions.len(), 6);
        assert_eq!(raw.positions[4], DVec3::new(1.0, 1.0, 0.0));
        assert!(raw.triangles_only);
    }

    #[test]
    fn binary_starting_with_solid_is_binary() {
        let b = binary(&[[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.5]]], b"solid exported by a binary writer");
        let raw = read_stl(&b, Path::new("b.stl"), &lim()).unwrap();
        assert_eq!(raw.faces, vec![vec![0, 1, 2]]);
        assert_eq!(raw.positions[2], DVec3::new(0.0, 1.0, 0.5));
    }

    #[test]
    fn truncated_binary_names_the_triangle() {
        let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let mut b = binary(&[tri, tri, tri], b"bin");
        b.truncate(84 + 50 + 20);
        let e = read_stl(&b, Path::new("cut.stl"), &lim()).unwrap_err().to_string();
        assert!(e.contains("cut.stl") && e.contains("triangle 1") && e.contains("truncated"), "{e}");
    }

    #[test]
    fn bad_ascii_number_names_the_line() {
        let text = ASCII.replace("vertex 1 1 0", "vertex 1 1.0.0 0");
        let e = read_stl(text.as_bytes(), Path::new("a.stl"), &lim()).unwrap_err().to_string();
        assert!(e.contains("a.stl, line 12") && e.contains("`1.0.0` is not a number"), "{e}");
    }

    #[test]
    fn nan_passes_through_without_panic() {
        let b = binary(&[[[f32::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]], b"");
        let raw = read_stl(&b, Path::new("n.stl"), &lim()).unwrap();
        assert!(raw.positions[0].x.is_nan());
        assert!(crate::mesh::WireMesh::try_new(raw).is_err());
    }

    #[test]
    fn short_garbage_and_empty_are_errors() {
        for bytes in [&b""[..], b"\x01\x02\x03", b"solid x\n", b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nendloop\nendfacet\nendsolid\n"] {
            assert!(read_stl(bytes, Path::new("g.stl"), &lim()).is_err());
        }
    }

    #[test]
    fn vertex_limit() {
        let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let b = binary(&[tri, tri], b"");
        let l = ReadLimits { max_vertices: 5, ..ReadLimits::default() };
        assert!(matches!(read_stl(&b, Path::new("l.stl"), &l).unwrap_err().kind, ReadErrorKind::TooLarge(_)));
        assert!(matches!(read_stl(ASCII.as_bytes(), Path::new("l.stl"), &l).unwrap_err().kind, ReadErrorKind::TooLarge(_)));
    }
}
