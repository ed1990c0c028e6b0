//! glTF 2.0 reader, JSON `.gltf` and binary `.glb`: triangle primitives (also strips and
//! fans) become faces and line primitives (also strips and loops) free edges, with the
//! node hierarchy's transforms applied, in metres. Buffers come from the GLB BIN chunk,
//! base64 `data:` URIs, or files beside the glTF (never `..`, absolute paths or other
//! schemes). Points, materials, skins, morph targets, animations and compressed meshes
//! (Draco, meshopt) are not read.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use glam::{DMat4, DQuat, DVec3};
use gltf::json::{
    self,
    accessor::{ComponentType, Type},
    mesh::{Mode, Semantic},
    validation::Checked,
};

use super::{IoFailure, ReadError, ReadErrorKind, ReadLimits};
use crate::mesh::RawMesh;

/// Deepest node hierarchy followed; deeper means a cycle or a hostile file.
const MAX_NODE_DEPTH: usize = 256;
/// Most node visits in one scene walk (a node listed as the child of many parents can
/// make the walk exponential).
const MAX_NODE_VISITS: usize = 1_000_000;

/// Reads a glTF or GLB document from memory; `path` locates external buffers.
///
/// The document is parsed with `gltf::Gltf::from_slice_without_validation`: the crate's
/// validation indexes the POSITION accessor unchecked and can panic on a hostile file,
/// so every index this reader follows is checked here instead.
///
/// # Errors
/// Malformed or truncated GLB and JSON, buffers that are missing, too short or refused
/// (naming the URI), accessors that reach past their data, indices past the vertex
/// count, compressed meshes, and a scene with no triangle or line primitive.
pub fn read_gltf(bytes: &[u8], path: &Path, limits: &ReadLimits) -> Result<RawMesh, ReadError> {
    if bytes.is_empty() {
        return Err(ReadError::new(path, ReadErrorKind::Syntax("empty file".into())));
    }
    let is_glb_name = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    if is_glb_name && !bytes.starts_with(b"glTF") {
        return Err(ReadError::new(path, syntax("not a GLB file (it does not start with `glTF`)")));
    }
    let doc_bytes = if bytes.starts_with(b"glTF") { check_glb(bytes, path)? } else { bytes };
    let gltf = gltf::Gltf::from_slice_without_validation(doc_bytes)
        .map_err(|e| ReadError::new(path, ReadErrorKind::Syntax(format!("not valid glTF: {e}"))))?;
    let blob = gltf.blob.clone();
    let root = gltf.document.as_json();
    for ext in &root.extensions_required {
        if matches!(ext.as_str(), "KHR_draco_mesh_compression" | "EXT_meshopt_compression" | "KHR_meshopt_compression") {
            return Err(ReadError::new(path, ReadErrorKind::Unsupported(format!("compressed meshes (required extension {ext})"))));
        }
    }
    let instances = instances(root, path)?;

    // Load every buffer the instanced primitives use, once.
    let mut needed = BTreeSet::new();
    for &(mi, _) in &instances {
        for prim in root.meshes.get(mi).map(|m| m.primitives.as_slice()).unwrap_or(&[]) {
            let accessors = prim.attributes.get(&Checked::Valid(Semantic::Positions)).into_iter().chain(prim.indices.as_ref());
            for a in accessors {
                accessor_buffers(root, a.value(), &mut needed);
            }
        }
    }
    let mut buffers: Vec<Option<Vec<u8>>> = vec![None; root.buffers.len()];
    for b in needed {
        if let Some(slot) = buffers.get_mut(b) {
            *slot = Some(load_buffer(root, b, blob.as_deref(), path, limits)?);
        }
    }
    let data = Data { root, buffers: &buffers, path, limits };

    let mut raw = RawMesh { unit_mm: Some(1000.0), triangles_only: true, ..RawMesh::default() };
    for (mi, world) in &instances {
        let mesh = root.meshes.get(*mi).ok_or_else(|| ReadError::at(path, format!("mesh {mi}"), syntax("a node refers to a mesh that does not exist")))?;
        for (pi, prim) in mesh.primitives.iter().enumerate() {
            read_primitive(&data, prim, &format!("mesh {mi} primitive {pi}"), world, &mut raw)?;
        }
    }
    if raw.faces.is_empty() && raw.lines.is_empty() {
        return Err(ReadError::new(path, syntax("no triangle or line primitives in the scene")));
    }
    Ok(raw)
}

fn syntax(msg: impl Into<String>) -> ReadErrorKind {
    ReadErrorKind::Syntax(msg.into())
}

/// Checks the GLB header against the file and returns the bytes it covers.
fn check_glb<'a>(bytes: &'a [u8], path: &Path) -> Result<&'a [u8], ReadError> {
    let word = |at: usize| bytes.get(at..at + 4).and_then(|w| <[u8; 4]>::try_from(w).ok()).map(u32::from_le_bytes);
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(ReadError::new(path, syntax(format!("truncated GLB: {} bytes, the header needs 12", bytes.len()))));
    };
    if version != 2 {
        return Err(ReadError::new(path, ReadErrorKind::Unsupported(format!("GLB version {version} (only glTF 2.0 is read)"))));
    }
    let length = usize::try_from(length).unwrap_or(usize::MAX);
    if length > bytes.len() {
        return Err(ReadError::new(path, syntax(format!("truncated GLB: the header says {length} bytes, the file has {}", bytes.len()))));
    }
    if length < 20 {
        return Err(ReadError::new(path, syntax(format!("GLB header says {length} bytes, too short for a JSON chunk"))));
    }
    Ok(&bytes[..length])
}

/// The meshes to read, each with its world matrix: the default scene, else every scene,
/// else every root node, else (no nodes at all) every mesh untransformed.
fn instances(root: &json::Root, path: &Path) -> Result<Vec<(usize, DMat4)>, ReadError> {
    let starts: Vec<usize> = if let Some(s) = root.scene {
        let scene = root.scenes.get(s.value()).ok_or_else(|| ReadError::new(path, syntax(format!("default scene {} does not exist", s.value()))))?;
        scene.nodes.iter().map(|n| n.value()).collect()
    } else if !root.scenes.is_empty() {
        root.scenes.iter().flat_map(|s| s.nodes.iter().map(|n| n.value())).collect()
    } else {
        let mut is_child = vec![false; root.nodes.len()];
        for n in &root.nodes {
            for c in n.children.iter().flatten() {
                if let Some(f) = is_child.get_mut(c.value()) {
                    *f = true;
                }
            }
        }
        (0..root.nodes.len()).filter(|&i| !is_child[i]).collect()
    };
    if root.nodes.is_empty() && root.scenes.is_empty() {
        return Ok((0..root.meshes.len()).map(|m| (m, DMat4::IDENTITY)).collect());
    }
    let mut out = Vec::new();
    let mut stack: Vec<(usize, DMat4, usize)> = starts.into_iter().rev().map(|n| (n, DMat4::IDENTITY, 0)).collect();
    let mut visits = 0usize;
    while let Some((ni, parent, depth)) = stack.pop() {
        visits += 1;
        if visits > MAX_NODE_VISITS {
            return Err(ReadError::new(path, ReadErrorKind::TooLarge(format!("more than {MAX_NODE_VISITS} node visits (nodes shared by many parents?)"))));
        }
        if depth >= MAX_NODE_DEPTH {
            return Err(ReadError::at(path, format!("node {ni}"), syntax(format!("node hierarchy deeper than {MAX_NODE_DEPTH} (a cycle?)"))));
        }
        let node = root.nodes.get(ni).ok_or_else(|| ReadError::at(path, format!("node {ni}"), syntax("node does not exist")))?;
        let world = parent * local_matrix(node);
        if let Some(m) = node.mesh {
            out.push((m.value(), world));
        }
        for c in node.children.iter().flatten().rev() {
            stack.push((c.value(), world, depth + 1));
        }
    }
    Ok(out)
}

fn local_matrix(node: &json::Node) -> DMat4 {
    if let Some(m) = node.matrix {
        return DMat4::from_cols_array(&m.map(f64::from));
    }
    let t = node.translation.unwrap_or([0.0; 3]).map(f64::from);
    let s = node.scale.unwrap_or([1.0; 3]).map(f64::from);
    let r = node.rotation.as_ref().map_or([0.0, 0.0, 0.0, 1.0], |q| q.0).map(f64::from);
    let q = DQuat::from_xyzw(r[0], r[1], r[2], r[3]);
    let q = if q.length_squared() > 0.0 { q.normalize() } else { DQuat::IDENTITY };
    DMat4::from_scale_rotation_translation(DVec3::from(s), q, DVec3::from(t))
}

/// Adds the buffers accessor `a` reads (its view and its sparse views) to `out`.
fn accessor_buffers(root: &json::Root, a: usize, out: &mut BTreeSet<usize>) {
    let Some(acc) = root.accessors.get(a) else { return };
    let mut views: Vec<usize> = acc.buffer_view.iter().map(|v| v.value()).collect();
    if let Some(sp) = &acc.sparse {
        views.push(sp.indices.buffer_view.value());
        views.push(sp.values.buffer_view.value());
    }
    for v in views {
        if let Some(view) = root.buffer_views.get(v) {
            out.insert(view.buffer.value());
        }
    }
}

fn load_buffer(root: &json::Root, b: usize, blob: Option<&[u8]>, path: &Path, limits: &ReadLimits) -> Result<Vec<u8>, ReadError> {
    let loc = || format!("buffer {b}");
    let buffer = root.buffers.get(b).ok_or_else(|| ReadError::at(path, loc(), syntax("buffer does not exist")))?;
    let data = match &buffer.uri {
        None => match blob {
            Some(bin) if b == 0 => bin.to_vec(),
            Some(_) => return Err(ReadError::at(path, loc(), syntax("buffer has no uri (only buffer 0 of a GLB may use the BIN chunk)"))),
            None => return Err(ReadError::at(path, loc(), syntax("buffer has no uri and the file has no GLB BIN chunk"))),
        },
        Some(uri) => {
            let at = || format!("buffer {b} (uri \"{}\")", clip(uri));
            if let Some(rest) = strip_prefix_ignore_case(uri, "data:") {
                let (header, payload) = rest.split_once(',').ok_or_else(|| ReadError::at(path, at(), syntax("data URI without a comma")))?;
                if !header.to_ascii_lowercase().ends_with(";base64") {
                    return Err(ReadError::at(path, at(), ReadErrorKind::Unsupported("data URI that is not base64".into())));
                }
                base64::decode(payload.trim()).map_err(|e| ReadError::at(path, at(), syntax(format!("bad base64 in data URI: {e}"))))?
            } else {
                let file = beside(uri, path).map_err(|k| ReadError::at(path, at(), k))?;
                let meta = std::fs::metadata(&file).map_err(|e| ReadError::at(path, at(), ReadErrorKind::Io(IoFailure::new(file.display().to_string(), e))))?;
                if meta.len() > limits.max_file_bytes {
                    return Err(ReadError::at(path, at(), ReadErrorKind::TooLarge(format!("{} bytes, over the limit of {}", meta.len(), limits.max_file_bytes))));
                }
                std::fs::read(&file).map_err(|e| ReadError::at(path, at(), ReadErrorKind::Io(IoFailure::new(file.display().to_string(), e))))?
            }
        }
    };
    let declared = buffer.byte_length.0;
    if (data.len() as u64) < declared {
        return Err(ReadError::at(path, loc(), syntax(format!("buffer declares {declared} bytes but has {}", data.len()))));
    }
    Ok(data)
}

fn strip_prefix_ignore_case<'a>(s: &'a str, prefix: &str) -> Option<&'a str> {
    let head = s.get(..prefix.len())?;
    head.eq_ignore_ascii_case(prefix).then(|| &s[prefix.len()..])
}

fn clip(s: &str) -> String {
    if s.chars().count() > 80 {
        format!("{}…", s.chars().take(80).collect::<String>())
    } else {
        s.to_string()
    }
}

/// The file a relative buffer URI names, which must lie in the glTF's directory or
/// below it (after following symbolic links).
fn beside(uri: &str, gltf_path: &Path) -> Result<PathBuf, ReadErrorKind> {
    let refuse = |why: &str| Err(ReadErrorKind::Unsupported(format!("{why}; only data: URIs and files in the glTF's directory are read")));
    let scheme_len = uri.find(':').filter(|&k| {
        let s = &uri[..k];
        s.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) && s.chars().all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
    });
    if let Some(k) = scheme_len {
        return refuse(&format!("URI scheme `{}:`", &uri[..k]));
    }
    let decoded = match percent_decode(uri) {
        Some(d) => d,
        None => return Err(ReadErrorKind::Syntax("bad percent-encoding in buffer URI".into())),
    };
    if decoded.is_empty() || decoded.contains('\0') {
        return Err(ReadErrorKind::Syntax("empty buffer URI".into()));
    }
    if decoded.starts_with('/') || decoded.starts_with('\\') {
        return refuse("absolute path");
    }
    if decoded.contains('?') || decoded.contains('#') {
        return refuse("URI with a query or fragment");
    }
    if decoded.split(['/', '\\']).any(|c| c == "..") {
        return refuse("`..` leaves the glTF's directory");
    }
    let dir = gltf_path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let file = dir.join(&decoded);
    let io = |p: &Path, e: std::io::Error| ReadErrorKind::Io(IoFailure::new(p.display().to_string(), e));
    let dir_c = dir.canonicalize().map_err(|e| io(dir, e))?;
    let file_c = file.canonicalize().map_err(|e| io(&file, e))?;
    if !file_c.starts_with(&dir_c) {
        return refuse("a link that leaves the glTF's directory");
    }
    Ok(file_c)
}

fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while let Some(&c) = b.get(i) {
        if c == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(c);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// The parsed document and its loaded buffers.
struct Data<'a> {
    root: &'a json::Root,
    buffers: &'a [Option<Vec<u8>>],
    path: &'a Path,
    limits: &'a ReadLimits,
}

impl Data<'_> {
    fn err(&self, loc: &str, msg: impl Into<String>) -> ReadError {
        ReadError::at(self.path, loc, syntax(msg))
    }

    /// The bytes of buffer view `v`, checked against its buffer.
    fn view(&self, v: usize, loc: &str) -> Result<(&[u8], Option<usize>), ReadError> {
        let view = self.root.buffer_views.get(v).ok_or_else(|| self.err(loc, format!("buffer view {v} does not exist")))?;
        let b = view.buffer.value();
        let data = self.buffers.get(b).and_then(Option::as_deref).ok_or_else(|| self.err(loc, format!("buffer {b} does not exist")))?;
        let off = usize::try_from(view.byte_offset.map_or(0, |o| o.0)).unwrap_or(usize::MAX);
        let len = usize::try_from(view.byte_length.0).unwrap_or(usize::MAX);
        let bytes = off
            .checked_add(len)
            .and_then(|end| data.get(off..end))
            .ok_or_else(|| self.err(loc, format!("buffer view {v} (bytes {off}+{len}) reaches past buffer {b} ({} bytes)", data.len())))?;
        Ok((bytes, view.byte_stride.map(|s| s.0)))
    }

    /// Accessor `a` as `count × dims` numbers (normalised integers mapped to [0, 1] or
    /// [-1, 1]), with sparse substitution applied.
    fn accessor(&self, a: usize, loc: &str, want: Type) -> Result<(Vec<f64>, ComponentType), ReadError> {
        let loc = format!("{loc}, accessor {a}");
        let acc = self.root.accessors.get(a).ok_or_else(|| self.err(&loc, "accessor does not exist"))?;
        let ty = match acc.type_ {
            Checked::Valid(t) => t,
            Checked::Invalid => return Err(self.err(&loc, "unknown accessor type")),
        };
        if ty != want {
            return Err(self.err(&loc, format!("accessor type is {ty:?}, expected {want:?}")));
        }
        let ct = match acc.component_type {
            Checked::Valid(c) => c.0,
            Checked::Invalid => return Err(self.err(&loc, "unknown component type")),
        };
        let dims = ty.multiplicity();
        let csize = ct.size();
        let elem = dims * csize;
        let count = usize::try_from(acc.count.0).unwrap_or(usize::MAX);
        // Positions are vertices; indices make at most one face or edge each after the
        // first two (strips) and three per face (lists).
        let max_count = if want == Type::Vec3 { self.limits.max_vertices } else { self.limits.max_elements().saturating_mul(3).saturating_add(2) };
        if count > max_count {
            return Err(ReadError::at(self.path, loc, ReadErrorKind::TooLarge(format!("{count} elements, over the limit of {max_count} (raise it with --max-vertices)"))));
        }
        let norm = acc.normalized;
        let mut out: Vec<f64>;
        match acc.buffer_view {
            Some(v) => {
                let (bytes, stride) = self.view(v.value(), &loc)?;
                let stride = stride.unwrap_or(elem);
                if stride < elem {
                    return Err(self.err(&loc, format!("byte stride {stride} is smaller than the element size {elem}")));
                }
                let off = usize::try_from(acc.byte_offset.map_or(0, |o| o.0)).unwrap_or(usize::MAX);
                if count > 0 {
                    let need = count
                        .checked_sub(1)
                        .and_then(|c| c.checked_mul(stride))
                        .and_then(|x| x.checked_add(off))
                        .and_then(|x| x.checked_add(elem));
                    if !matches!(need, Some(n) if n <= bytes.len()) {
                        return Err(self.err(&loc, format!("{count} elements at offset {off} with stride {stride} reach past the buffer view ({} bytes)", bytes.len())));
                    }
                }
                out = Vec::with_capacity(count * dims);
                for i in 0..count {
                    let at = off + i * stride;
                    for k in 0..dims {
                        out.push(component(bytes, at + k * csize, ct, norm).ok_or_else(|| self.err(&loc, "element out of range"))?);
                    }
                }
            }
            None => {
                if acc.sparse.is_none() {
                    return Err(self.err(&loc, "accessor has neither a buffer view nor sparse data"));
                }
                if count > self.limits.max_vertices {
                    return Err(ReadError::at(self.path, loc, ReadErrorKind::TooLarge(format!("{count} elements"))));
                }
                out = vec![0.0; count * dims];
            }
        }
        if let Some(sp) = &acc.sparse {
            let n = usize::try_from(sp.count.0).unwrap_or(usize::MAX);
            let ict = match sp.indices.component_type {
                Checked::Valid(c) => c.0,
                Checked::Invalid => return Err(self.err(&loc, "unknown sparse index component type")),
            };
            if !matches!(ict, ComponentType::U8 | ComponentType::U16 | ComponentType::U32) {
                return Err(self.err(&loc, "sparse indices must be unsigned integers"));
            }
            let (ib, _) = self.view(sp.indices.buffer_view.value(), &loc)?;
            let (vb, _) = self.view(sp.values.buffer_view.value(), &loc)?;
            let ioff = usize::try_from(sp.indices.byte_offset.0).unwrap_or(usize::MAX);
            let voff = usize::try_from(sp.values.byte_offset.0).unwrap_or(usize::MAX);
            for j in 0..n {
                let idx = j.checked_mul(ict.size()).and_then(|x| x.checked_add(ioff)).and_then(|at| component(ib, at, ict, false));
                let idx = idx.ok_or_else(|| self.err(&loc, format!("sparse index {j} reaches past its buffer view")))? as usize;
                if idx >= count {
                    return Err(self.err(&loc, format!("sparse index {j} is element {idx}, but the accessor has {count}")));
                }
                for k in 0..dims {
                    let at = j.checked_mul(elem).and_then(|x| x.checked_add(voff)).and_then(|x| x.checked_add(k * csize));
                    let val = at.and_then(|at| component(vb, at, ct, norm)).ok_or_else(|| self.err(&loc, format!("sparse value {j} reaches past its buffer view")))?;
                    if let Some(slot) = out.get_mut(idx * dims + k) {
                        *slot = val;
                    }
                }
            }
        }
        Ok((out, ct))
    }
}

/// One component at byte `at` of `bytes`, little-endian.
fn component(bytes: &[u8], at: usize, ct: ComponentType, normalized: bool) -> Option<f64> {
    let get = |n: usize| bytes.get(at..at.checked_add(n)?);
    Some(match ct {
        ComponentType::I8 => {
            let v = f64::from(i8::from_le_bytes(get(1)?.try_into().ok()?));
            if normalized { (v / 127.0).max(-1.0) } else { v }
        }
        ComponentType::U8 => {
            let v = f64::from(u8::from_le_bytes(get(1)?.try_into().ok()?));
            if normalized { v / 255.0 } else { v }
        }
        ComponentType::I16 => {
            let v = f64::from(i16::from_le_bytes(get(2)?.try_into().ok()?));
            if normalized { (v / 32767.0).max(-1.0) } else { v }
        }
        ComponentType::U16 => {
            let v = f64::from(u16::from_le_bytes(get(2)?.try_into().ok()?));
            if normalized { v / 65535.0 } else { v }
        }
        ComponentType::U32 => {
            let v = f64::from(u32::from_le_bytes(get(4)?.try_into().ok()?));
            if normalized { v / f64::from(u32::MAX) } else { v }
        }
        ComponentType::F32 => f64::from(f32::from_le_bytes(get(4)?.try_into().ok()?)),
    })
}

fn read_primitive(data: &Data<'_>, prim: &json::mesh::Primitive, loc: &str, world: &DMat4, raw: &mut RawMesh) -> Result<(), ReadError> {
    let mode = match prim.mode {
        Checked::Valid(m) => m,
        Checked::Invalid => return Err(data.err(loc, "unknown primitive mode")),
    };
    if mode == Mode::Points {
        return Ok(());
    }
    let Some(pos) = prim.attributes.get(&Checked::Valid(Semantic::Positions)) else {
        return Ok(());
    };
    let (coords, _) = data.accessor(pos.value(), &format!("{loc} POSITION"), Type::Vec3)?;
    let n = coords.len() / 3;
    let indices: Vec<usize> = match &prim.indices {
        Some(a) => {
            let (idx, ct) = data.accessor(a.value(), &format!("{loc} indices"), Type::Scalar)?;
            if !matches!(ct, ComponentType::U8 | ComponentType::U16 | ComponentType::U32) {
                return Err(data.err(loc, format!("indices have component type {ct:?}, expected an unsigned integer")));
            }
            let mut out = Vec::with_capacity(idx.len());
            for (k, &i) in idx.iter().enumerate() {
                let i = i as usize;
                if i >= n {
                    return Err(data.err(loc, format!("index {k} refers to vertex {i}, but the primitive has {n} vertices")));
                }
                out.push(i);
            }
            out
        }
        None => (0..n).collect(),
    };
    let base = raw.positions.len();
    if base + n > data.limits.max_vertices {
        return Err(ReadError::new(
            data.path,
            ReadErrorKind::TooLarge(format!("more than {} vertices (raise it with --max-vertices)", data.limits.max_vertices)),
        ));
    }
    if raw.faces.len() + raw.lines.len() + indices.len() > data.limits.max_elements() {
        return Err(ReadError::new(
            data.path,
            ReadErrorKind::TooLarge(format!("more than {} faces and edges (raise --max-vertices)", data.limits.max_elements())),
        ));
    }
    raw.positions.extend(coords.chunks_exact(3).map(|c| world.transform_point3(DVec3::new(c[0], c[1], c[2]))));
    let mut tri = |a: usize, b: usize, c: usize| {
        if a != b && b != c && a != c {
            raw.faces.push(vec![base + a, base + b, base + c]);
        }
    };
    match mode {
        Mode::Triangles => {
            for t in indices.chunks_exact(3) {
                tri(t[0], t[1], t[2]);
            }
        }
        Mode::TriangleStrip => {
            for (k, t) in indices.windows(3).enumerate() {
                if k % 2 == 0 {
                    tri(t[0], t[1], t[2]);
                } else {
                    tri(t[1], t[0], t[2]);
                }
            }
        }
        Mode::TriangleFan => {
            if let Some((&first, rest)) = indices.split_first() {
                for w in rest.windows(2) {
                    tri(first, w[0], w[1]);
                }
            }
        }
        Mode::Lines | Mode::LineStrip | Mode::LineLoop => {
            let mut seg = |a: usize, b: usize| {
                if a != b {
                    raw.lines.push([base + a, base + b]);
                }
            };
            if mode == Mode::Lines {
                for l in indices.chunks_exact(2) {
                    seg(l[0], l[1]);
                }
            } else {
                for l in indices.windows(2) {
                    seg(l[0], l[1]);
                }
                if mode == Mode::LineLoop && indices.len() > 2 {
                    if let (Some(&a), Some(&b)) = (indices.last(), indices.first()) {
                        seg(a, b);
                    }
                }
            }
        }
        Mode::Points => {}
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// A GLB with the given JSON and BIN chunk.
    fn glb(doc: &serde_json::Value, bin: Option<&[u8]>) -> Vec<u8> {
        let mut j = serde_json::to_vec(doc).unwrap();
        while j.len() % 4 != 0 {
            j.push(b' ');
        }
        let mut chunks = Vec::new();
        chunks.extend((j.len() as u32).to_le_bytes());
        chunks.extend(b"JSON");
        chunks.extend(&j);
        if let Some(bin) = bin {
            let mut b = bin.to_vec();
            while b.len() % 4 != 0 {
                b.push(0);
            }
            chunks.extend((b.len() as u32).to_le_bytes());
            chunks.extend(b"BIN\0");
            chunks.extend(&b);
        }
        let mut out = b"glTF".to_vec();
        out.extend(2u32.to_le_bytes());
        out.extend(((12 + chunks.len()) as u32).to_le_bytes());
        out.extend(chunks);
        out
    }

    /// A unit square (4 vertices, 2 triangles, u16 indices) and a line primitive.
    fn square_bin() -> Vec<u8> {
        let mut b = Vec::new();
        for p in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]] {
            for c in p {
                b.extend(c.to_le_bytes());
            }
        }
        for i in [0u16, 1, 2, 0, 2, 3] {
            b.extend(i.to_le_bytes());
        }
        b
    }

    fn square_doc(uri: Option<&str>, mode: u32) -> serde_json::Value {
        let mut buffer = json!({"byteLength": 60});
        if let Some(u) = uri {
            buffer["uri"] = json!(u);
        }
        json!({
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": [{"children": [1], "translation": [10.0, 0.0, 0.0]}, {"mesh": 0, "scale": [2.0, 2.0, 2.0]}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": mode}]}],
            "accessors": [
                {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]},
                {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}
            ],
            "bufferViews": [{"buffer": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 12}],
            "buffers": [buffer]
        })
    }

    fn lim() -> ReadLimits {
        ReadLimits::default()
    }

    #[test]
    fn glb_with_hierarchy_transform() {
        let raw = read_gltf(&glb(&square_doc(None, 4), Some(&square_bin())), Path::new("s.glb"), &lim()).unwrap();
        assert_eq!(raw.faces, vec![vec![0, 1, 2], vec![0, 2, 3]]);
        // Child scale 2, then parent translation 10.
        assert_eq!(raw.positions[2], DVec3::new(12.0, 2.0, 0.0));
        assert_eq!(raw.unit_mm, Some(1000.0));
        assert!(raw.triangles_only);
    }

    #[test]
    fn data_uri_and_line_modes() {
        let uri = format!("data:application/octet-stream;base64,{}", base64::encode(square_bin()));
        // LINES: pairs (0,1) (2,0) (2,3).
        let raw = read_gltf(&serde_json::to_vec(&square_doc(Some(&uri), 1)).unwrap(), Path::new("s.gltf"), &lim()).unwrap();
        assert_eq!(raw.lines, vec![[0, 1], [2, 0], [2, 3]]);
        assert!(raw.faces.is_empty());
        // LINE_LOOP over 0 1 2 0 2 3: five segments plus the closing 3-0 (0-0 dropped).
        let raw = read_gltf(&serde_json::to_vec(&square_doc(Some(&uri), 2)).unwrap(), Path::new("s.gltf"), &lim()).unwrap();
        assert_eq!(raw.lines, vec![[0, 1], [1, 2], [2, 0], [0, 2], [2, 3], [3, 0]]);
        // TRIANGLE_STRIP over 0 1 2 0 2 3: (0 1 2) (2 1 0)... degenerate ones skipped.
        let raw = read_gltf(&serde_json::to_vec(&square_doc(Some(&uri), 5)).unwrap(), Path::new("s.gltf"), &lim()).unwrap();
        assert_eq!(raw.faces[0], vec![0, 1, 2]);
        assert_eq!(raw.faces[1], vec![2, 1, 0]);
    }

    #[test]
    fn missing_buffer_and_bad_uris() {
        let e = read_gltf(&glb(&square_doc(None, 4), None), Path::new("m.glb"), &lim()).unwrap_err().to_string();
        assert!(e.contains("m.glb, buffer 0") && e.contains("no GLB BIN chunk"), "{e}");
        for (uri, what) in [("../secret.bin", "`..`"), ("http://example.com/a.bin", "scheme `http:`"), ("/etc/passwd", "absolute"), ("sub/%2e%2e/x.bin", "`..`")] {
            let doc = serde_json::to_vec(&square_doc(Some(uri), 4)).unwrap();
            let e = read_gltf(&doc, Path::new("/tmp/u.gltf"), &lim()).unwrap_err().to_string();
            assert!(e.contains("u.gltf") && e.contains(uri) && e.contains(what), "{e}");
        }
    }

    #[test]
    fn index_past_end_and_short_view() {
        let mut bin = square_bin();
        bin[48..50].copy_from_slice(&9u16.to_le_bytes());
        let e = read_gltf(&glb(&square_doc(None, 4), Some(&bin)), Path::new("i.glb"), &lim()).unwrap_err().to_string();
        assert!(e.contains("mesh 0 primitive 0") && e.contains("vertex 9"), "{e}");
        let mut doc = square_doc(None, 4);
        doc["accessors"][0]["count"] = json!(40);
        let e = read_gltf(&glb(&doc, Some(&square_bin())), Path::new("i.glb"), &lim()).unwrap_err().to_string();
        assert!(e.contains("accessor 0") && e.contains("reach past"), "{e}");
        // The crate's own validation would panic here (POSITION accessor 7 of 2).
        let mut doc = square_doc(None, 4);
        doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(7);
        assert!(read_gltf(&glb(&doc, Some(&square_bin())), Path::new("i.glb"), &lim()).is_err());
    }

    #[test]
    fn truncated_and_cyclic() {
        let g = glb(&square_doc(None, 4), Some(&square_bin()));
        for cut in [0, 5, 12, 20, g.len() - 1] {
            assert!(read_gltf(&g[..cut], Path::new("t.glb"), &lim()).is_err(), "cut {cut}");
        }
        let mut doc = square_doc(None, 4);
        doc["nodes"][1]["children"] = json!([0]);
        let e = read_gltf(&glb(&doc, Some(&square_bin())), Path::new("c.glb"), &lim()).unwrap_err().to_string();
        assert!(e.contains("cycle"), "{e}");
    }

    #[test]
    fn shared_nodes_cannot_multiply_without_bound() {
        // Node k has node k+1 as its child twice: 2^40 paths to the mesh.
        let mut doc = square_doc(None, 4);
        let nodes: Vec<serde_json::Value> = (0..40).map(|k| json!({"children": [k + 1, k + 1]})).chain([json!({"mesh": 0})]).collect();
        doc["nodes"] = json!(nodes);
        let e = read_gltf(&glb(&doc, Some(&square_bin())), Path::new("x.glb"), &lim()).unwrap_err();
        assert!(matches!(e.kind, ReadErrorKind::TooLarge(_)), "{e}");
    }

    #[test]
    fn sparse_positions() {
        let mut doc = square_doc(None, 4);
        // Replace vertex 3 with (0, 5, 0) through a sparse accessor stored after the indices.
        let mut bin = square_bin();
        bin.extend(3u16.to_le_bytes());
        bin.extend([0u8; 2]);
        for c in [0.0f32, 5.0, 0.0] {
            bin.extend(c.to_le_bytes());
        }
        doc["buffers"][0]["byteLength"] = json!(bin.len());
        doc["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": 0, "byteOffset": 60, "byteLength": 2}));
        doc["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": 0, "byteOffset": 64, "byteLength": 12}));
        doc["accessors"][0]["sparse"] = json!({"count": 1, "indices": {"bufferView": 2, "componentType": 5123}, "values": {"bufferView": 3}});
        let raw = read_gltf(&glb(&doc, Some(&bin)), Path::new("sp.glb"), &lim()).unwrap();
        assert_eq!(raw.positions[3], DVec3::new(10.0, 10.0, 0.0));
    }
}
