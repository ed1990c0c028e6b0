//! 3MF reader (zip package, streaming XML): core mesh objects, components and build
//! items with their transforms, the model `unit`, and Beam Lattice beams as free edges.
//! Materials, colours, slices, the production extension's external model parts and
//! wireplan's own beam annotations are not read; unknown namespaces, elements and
//! attributes are skipped.

use std::collections::HashMap;
use std::io::{Cursor, Read};
use std::path::Path;

use glam::{DMat4, DVec3};
use quick_xml::events::{BytesStart, Event};
use quick_xml::name::ResolveResult;
use quick_xml::NsReader;
use zip::ZipArchive;

use super::frame::unit_to_mm;
use super::{ReadError, ReadErrorKind, ReadLimits};
use crate::mesh::RawMesh;

const CORE_NS: &[u8] = b"http://schemas.microsoft.com/3dmanufacturing/core/2015/02";
const BEAM_NS: &[u8] = b"http://schemas.microsoft.com/3dmanufacturing/beamlattice/2017/02";
const PROD_NS: &[u8] = b"http://schemas.microsoft.com/3dmanufacturing/production/2015/06";
const START_PART_REL: &str = "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel";
/// The model part when `_rels/.rels` names none.
pub const DEFAULT_MODEL_PART: &str = "3D/3dmodel.model";
/// Deepest chain of components followed; deeper means a cycle.
const MAX_COMPONENT_DEPTH: usize = 32;
/// Most object instances one build may make (shared components can multiply).
const MAX_INSTANCES: usize = 1_000_000;

/// Reads a 3MF package from memory.
///
/// # Errors
/// Not a zip; no model part; an entry over `limits.max_entry_bytes` (declared or
/// actual); malformed XML (with the byte position), any DTD, nesting deeper than
/// `limits.max_xml_depth`; bad numbers, triangle or beam indices past the object's
/// vertices, missing or cyclic objects; external model parts; an empty build.
pub fn read_3mf(bytes: &[u8], path: &Path, limits: &ReadLimits) -> Result<RawMesh, ReadError> {
    if bytes.is_empty() {
        return Err(ReadError::new(path, ReadErrorKind::Syntax("empty file".into())));
    }
    let mut zip = ZipArchive::new(Cursor::new(bytes))
        .map_err(|e| ReadError::new(path, ReadErrorKind::Syntax(format!("not a zip archive (a 3MF file is a zip package): {e}"))))?;
    let part = start_part(&mut zip, path, limits)?;
    let xml = read_entry(&mut zip, &part, path, limits)?
        .ok_or_else(|| ReadError::new(path, ReadErrorKind::Syntax(format!("the package has no model part `{part}`"))))?;
    let model = parse_model(&xml, &part, path, limits)?;
    build(&model, &part, path, limits)
}

/// Reads one zip entry (matching the name case-insensitively if there is no exact
/// match), bounded by `limits.max_entry_bytes` whatever its header says. `None` when
/// the package has no such entry.
pub(super) fn read_entry<R: Read + std::io::Seek>(zip: &mut ZipArchive<R>, name: &str, path: &Path, limits: &ReadLimits) -> Result<Option<Vec<u8>>, ReadError> {
    let index = match zip.index_for_name(name) {
        Some(i) => i,
        None => match zip.file_names().position(|n| n.eq_ignore_ascii_case(name)) {
            Some(i) => i,
            None => return Ok(None),
        },
    };
    let loc = format!("zip entry {name}");
    let zip_err = |e: zip::result::ZipError| match e {
        zip::result::ZipError::UnsupportedArchive(m) => ReadError::at(path, loc.clone(), ReadErrorKind::Unsupported(m.to_string())),
        other => ReadError::at(path, loc.clone(), ReadErrorKind::Syntax(format!("bad zip entry: {other}"))),
    };
    let file = zip.by_index(index).map_err(zip_err)?;
    let max = limits.max_entry_bytes;
    let declared = file.size();
    if declared > max {
        return Err(ReadError::at(path, loc, ReadErrorKind::TooLarge(format!("declares {declared} bytes decompressed, over the limit of {max}"))));
    }
    let mut buf = Vec::new();
    file.take(max.saturating_add(1))
        .read_to_end(&mut buf)
        .map_err(|e| ReadError::at(path, loc.clone(), ReadErrorKind::Syntax(format!("cannot decompress: {e}"))))?;
    if buf.len() as u64 > max {
        return Err(ReadError::at(path, loc, ReadErrorKind::TooLarge(format!("decompresses to more than {max} bytes (its header said {declared})"))));
    }
    Ok(Some(buf))
}

/// The model part named by `_rels/.rels`, else [`DEFAULT_MODEL_PART`].
pub(super) fn start_part<R: Read + std::io::Seek>(zip: &mut ZipArchive<R>, path: &Path, limits: &ReadLimits) -> Result<String, ReadError> {
    let entry = "_rels/.rels";
    let Some(xml) = read_entry(zip, entry, path, limits)? else {
        return Ok(DEFAULT_MODEL_PART.to_string());
    };
    let mut x = Xml::new(&xml, entry, path, limits);
    while let Some((_, e, _)) = x.next_start()? {
        if e.local_name().as_ref() != b"Relationship" {
            continue;
        }
        let (mut ty, mut target) = (None, None);
        for a in e.attributes() {
            let a = a.map_err(|err| x.malformed(&err.to_string()))?;
            match a.key.as_ref() {
                b"Type" => ty = Some(x.value(&a)?),
                b"Target" => target = Some(x.value(&a)?),
                _ => {}
            }
        }
        if let (Some(t), Some(target)) = (ty, target) {
            if t.trim() == START_PART_REL {
                return Ok(target.trim().trim_start_matches('/').to_string());
            }
        }
    }
    Ok(DEFAULT_MODEL_PART.to_string())
}

/// Which namespace an element is in, as far as this reader cares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ns {
    /// The 3MF core namespace, or no namespace at all (lenient).
    Core,
    Beam,
    Other,
}

/// A streaming XML reader that refuses DTDs, bounds the nesting and reports positions.
struct Xml<'a> {
    r: NsReader<&'a [u8]>,
    depth: usize,
    open: Vec<String>,
    entry: &'a str,
    path: &'a Path,
    limits: &'a ReadLimits,
    pos: u64,
}

impl<'a> Xml<'a> {
    fn new(xml: &'a [u8], entry: &'a str, path: &'a Path, limits: &'a ReadLimits) -> Xml<'a> {
        Xml { r: NsReader::from_reader(xml), depth: 0, open: Vec::new(), entry, path, limits, pos: 0 }
    }

    fn at(&self, what: &str) -> String {
        format!("zip entry {}, {what} at byte {}", self.entry, self.pos)
    }

    fn malformed(&self, msg: &str) -> ReadError {
        ReadError::at(self.path, format!("zip entry {}, byte {}", self.entry, self.r.error_position().max(self.pos)), ReadErrorKind::Syntax(format!("malformed XML: {msg}")))
    }

    /// An error about the element being read.
    fn err(&self, what: &str, msg: String) -> ReadError {
        ReadError::at(self.path, self.at(what), ReadErrorKind::Syntax(msg))
    }

    /// An attribute's value, unescaped.
    fn value(&self, a: &quick_xml::events::attributes::Attribute<'_>) -> Result<String, ReadError> {
        a.unescape_value().map(|v| v.into_owned()).map_err(|e| self.malformed(&e.to_string()))
    }

    /// The next event that matters: `Some((ns, element, is_empty))` for a start or empty
    /// element, `Some` never for ends (they only adjust the depth, reported through
    /// `self.depth`), `None` at the end of the document.
    fn next_start(&mut self) -> Result<Option<(Ns, BytesStart<'a>, bool)>, ReadError> {
        loop {
            match self.next()? {
                Item::Start(ns, e, empty) => return Ok(Some((ns, e, empty))),
                Item::End => {}
                Item::Eof => return Ok(None),
            }
        }
    }

    fn next(&mut self) -> Result<Item<'a>, ReadError> {
        loop {
            self.pos = self.r.buffer_position();
            let (res, ev) = match self.r.read_resolved_event() {
                Ok(x) => x,
                Err(e) => return Err(self.malformed(&e.to_string())),
            };
            let ns = match res {
                ResolveResult::Unbound => Ns::Core,
                ResolveResult::Bound(n) if n.as_ref() == CORE_NS => Ns::Core,
                ResolveResult::Bound(n) if n.as_ref() == BEAM_NS => Ns::Beam,
                ResolveResult::Bound(_) => Ns::Other,
                ResolveResult::Unknown(p) => {
                    return Err(self.malformed(&format!("namespace prefix `{}` is not declared", String::from_utf8_lossy(&p))));
                }
            };
            match ev {
                Event::Start(e) => {
                    self.enter(&e)?;
                    self.open.push(String::from_utf8_lossy(e.name().as_ref()).into_owned());
                    return Ok(Item::Start(ns, e, false));
                }
                Event::Empty(e) => {
                    self.enter(&e)?;
                    self.depth -= 1;
                    return Ok(Item::Start(ns, e, true));
                }
                Event::End(_) => {
                    self.depth = self.depth.saturating_sub(1);
                    self.open.pop();
                    return Ok(Item::End);
                }
                Event::DocType(_) => {
                    return Err(ReadError::at(
                        self.path,
                        format!("zip entry {}, byte {}", self.entry, self.pos),
                        ReadErrorKind::Unsupported("a DTD (<!DOCTYPE>); 3MF documents may not have one".into()),
                    ));
                }
                Event::Eof => {
                    if let Some(open) = self.open.last() {
                        return Err(self.malformed(&format!("the document ends inside <{open}>")));
                    }
                    return Ok(Item::Eof);
                }
                _ => {}
            }
        }
    }

    fn enter(&mut self, e: &BytesStart<'_>) -> Result<(), ReadError> {
        self.depth += 1;
        if self.depth > self.limits.max_xml_depth {
            return Err(ReadError::at(
                self.path,
                self.at(&format!("element <{}>", String::from_utf8_lossy(e.name().as_ref()))),
                ReadErrorKind::TooLarge(format!("XML nested deeper than {} elements", self.limits.max_xml_depth)),
            ));
        }
        Ok(())
    }
}

enum Item<'a> {
    Start(Ns, BytesStart<'a>, bool),
    End,
    Eof,
}

/// One `<object>` of the model.
#[derive(Default)]
struct Object {
    vertices: Vec<DVec3>,
    triangles: Vec<[usize; 3]>,
    beams: Vec<[usize; 2]>,
    /// Referenced object id, transform, and where the reference is (for messages).
    components: Vec<(u64, DMat4, String)>,
}

struct Model {
    unit_mm: f64,
    objects: HashMap<u64, Object>,
    items: Vec<(u64, DMat4, String)>,
    saw_build: bool,
}

/// Where the parser is in the document.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Tag {
    Model,
    Resources,
    Object,
    Mesh,
    Vertices,
    Triangles,
    BeamLattice,
    Beams,
    Components,
    Build,
    /// Anything else: its content is skipped.
    Skip,
}

fn parse_model(xml: &[u8], entry: &str, path: &Path, limits: &ReadLimits) -> Result<Model, ReadError> {
    let mut x = Xml::new(xml, entry, path, limits);
    let mut model = Model { unit_mm: 1.0, objects: HashMap::new(), items: Vec::new(), saw_build: false };
    let mut stack: Vec<Tag> = Vec::new();
    let mut current: Option<(u64, Object)> = None;
    let mut total_vertices = 0usize;
    let mut saw_root = false;
    loop {
        let (ns, e, empty) = match x.next()? {
            Item::Eof => break,
            Item::End => {
                if stack.pop() == Some(Tag::Object) {
                    if let Some((id, obj)) = current.take() {
                        model.objects.insert(id, obj);
                    }
                }
                continue;
            }
            Item::Start(ns, e, empty) => (ns, e, empty),
        };
        let local = e.local_name();
        let name = local.as_ref();
        let parent = stack.last().copied();
        let tag = match (parent, ns, name) {
            (None, _, _) if saw_root => return Err(x.malformed("more than one root element")),
            (None, Ns::Core, b"model") => {
                saw_root = true;
                if let Some(u) = attr(&x, &e, b"unit")? {
                    model.unit_mm = unit_to_mm(&u)
                        .filter(|_| ["micron", "millimeter", "centimeter", "inch", "foot", "meter"].contains(&u.as_str()))
                        .ok_or_else(|| x.err("element <model>", format!("unknown unit `{u}` (3MF units: micron, millimeter, centimeter, inch, foot, meter)")))?;
                }
                Tag::Model
            }
            (None, _, _) => {
                return Err(x.err(
                    &format!("element <{}>", String::from_utf8_lossy(e.name().as_ref())),
                    "the root element is not a 3MF core <model>".into(),
                ))
            }
            (Some(Tag::Model), Ns::Core, b"resources") => Tag::Resources,
            (Some(Tag::Model), Ns::Core, b"build") => {
                model.saw_build = true;
                Tag::Build
            }
            (Some(Tag::Resources), Ns::Core, b"object") => {
                let what = "element <object>";
                let id = attr(&x, &e, b"id")?.ok_or_else(|| x.err(what, "object has no `id`".into()))?;
                let id = parse_id(&x, what, "id", &id)?;
                if model.objects.contains_key(&id) {
                    return Err(x.err(what, format!("object id {id} is used twice")));
                }
                current = Some((id, Object::default()));
                Tag::Object
            }
            (Some(Tag::Object), Ns::Core, b"mesh") => Tag::Mesh,
            (Some(Tag::Object), Ns::Core, b"components") => Tag::Components,
            (Some(Tag::Mesh), Ns::Core, b"vertices") => Tag::Vertices,
            (Some(Tag::Mesh), Ns::Core, b"triangles") => Tag::Triangles,
            (Some(Tag::Mesh), Ns::Beam, b"beamlattice") => Tag::BeamLattice,
            (Some(Tag::BeamLattice), Ns::Beam, b"beams") => Tag::Beams,
            (Some(Tag::Vertices), Ns::Core, b"vertex") => {
                if let Some((id, obj)) = current.as_mut() {
                    let what = format!("<vertex> {} of object {id}", obj.vertices.len());
                    let mut c = [0.0f64; 3];
                    for (slot, key) in c.iter_mut().zip(["x", "y", "z"]) {
                        let v = attr(&x, &e, key.as_bytes())?.ok_or_else(|| x.err(&what, format!("no `{key}` attribute")))?;
                        *slot = v.trim().parse().map_err(|_| x.err(&what, format!("`{key}` value `{}` is not a number", clip(&v))))?;
                    }
                    obj.vertices.push(DVec3::from(c));
                    total_vertices += 1;
                    if total_vertices > limits.max_vertices {
                        return Err(ReadError::at(path, x.at(&what), ReadErrorKind::TooLarge(format!("more than {} vertices (raise it with --max-vertices)", limits.max_vertices))));
                    }
                }
                Tag::Skip
            }
            (Some(Tag::Triangles), Ns::Core, b"triangle") => {
                if let Some((id, obj)) = current.as_mut() {
                    let what = format!("<triangle> {} of object {id}", obj.triangles.len());
                    let t = indices::<3>(&x, &e, &what, ["v1", "v2", "v3"], obj.vertices.len())?;
                    obj.triangles.push(t);
                }
                Tag::Skip
            }
            (Some(Tag::Beams), Ns::Beam, b"beam") => {
                if let Some((id, obj)) = current.as_mut() {
                    let what = format!("<beam> {} of object {id}", obj.beams.len());
                    let b = indices::<2>(&x, &e, &what, ["v1", "v2"], obj.vertices.len())?;
                    obj.beams.push(b);
                }
                Tag::Skip
            }
            (Some(Tag::Components), Ns::Core, b"component") => {
                if let Some((id, obj)) = current.as_mut() {
                    let what = format!("<component> {} of object {id}", obj.components.len());
                    let (target, m) = reference(&x, &e, &what)?;
                    obj.components.push((target, m, x.at(&what)));
                }
                Tag::Skip
            }
            (Some(Tag::Build), Ns::Core, b"item") => {
                let what = format!("<item> {} of <build>", model.items.len());
                let (target, m) = reference(&x, &e, &what)?;
                model.items.push((target, m, x.at(&what)));
                Tag::Skip
            }
            _ => Tag::Skip,
        };
        if empty {
            if tag == Tag::Object {
                if let Some((id, obj)) = current.take() {
                    model.objects.insert(id, obj);
                }
            }
        } else {
            stack.push(tag);
        }
    }
    if !saw_root {
        return Err(ReadError::at(path, format!("zip entry {entry}"), ReadErrorKind::Syntax("no <model> element".into())));
    }
    Ok(model)
}

fn clip(s: &str) -> String {
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s.to_string()
    }
}

/// An unprefixed attribute's value (core attributes carry no namespace prefix).
fn attr(x: &Xml<'_>, e: &BytesStart<'_>, key: &[u8]) -> Result<Option<String>, ReadError> {
    for a in e.attributes() {
        let a = a.map_err(|err| x.malformed(&err.to_string()))?;
        if a.key.as_ref() == key {
            return x.value(&a).map(Some);
        }
    }
    Ok(None)
}

/// Whether the element has a `path` attribute in the production namespace.
fn production_path(x: &Xml<'_>, e: &BytesStart<'_>) -> Result<Option<String>, ReadError> {
    for a in e.attributes() {
        let a = a.map_err(|err| x.malformed(&err.to_string()))?;
        if a.key.prefix().is_none() {
            continue;
        }
        let (res, local) = x.r.resolve_attribute(a.key);
        if local.as_ref() == b"path" && matches!(res, ResolveResult::Bound(n) if n.as_ref() == PROD_NS) {
            return x.value(&a).map(Some);
        }
    }
    Ok(None)
}

fn parse_id(x: &Xml<'_>, what: &str, key: &str, v: &str) -> Result<u64, ReadError> {
    v.trim().parse::<u64>().map_err(|_| x.err(what, format!("`{key}` value `{}` is not a non-negative integer", clip(v))))
}

/// `N` vertex indices, each checked against the object's vertex count.
fn indices<const N: usize>(x: &Xml<'_>, e: &BytesStart<'_>, what: &str, keys: [&str; N], count: usize) -> Result<[usize; N], ReadError> {
    let mut out = [0usize; N];
    for (slot, key) in out.iter_mut().zip(keys) {
        let v = attr(x, e, key.as_bytes())?.ok_or_else(|| x.err(what, format!("no `{key}` attribute")))?;
        let i = parse_id(x, what, key, &v)?;
        *slot = usize::try_from(i).ok().filter(|&i| i < count).ok_or_else(|| x.err(what, format!("`{key}` refers to vertex {i}, but the object has {count} vertices")))?;
    }
    Ok(out)
}

/// The `objectid` and `transform` of a `<component>` or `<item>`.
fn reference(x: &Xml<'_>, e: &BytesStart<'_>, what: &str) -> Result<(u64, DMat4), ReadError> {
    if let Some(p) = production_path(x, e)? {
        return Err(ReadError::at(x.path, x.at(what), ReadErrorKind::Unsupported(format!("a reference to another model part (`p:path` {})", clip(&p)))));
    }
    let id = attr(x, e, b"objectid")?.ok_or_else(|| x.err(what, "no `objectid` attribute".into()))?;
    let id = parse_id(x, what, "objectid", &id)?;
    let m = match attr(x, e, b"transform")? {
        None => DMat4::IDENTITY,
        Some(t) => parse_transform(&t).map_err(|msg| x.err(what, msg))?,
    };
    Ok((id, m))
}

/// A 3MF transform, "m00 m01 m02 m10 m11 m12 m20 m21 m22 m30 m31 m32", applied as
/// p' = [x y z 1] · M (row vectors), as a column-vector matrix.
fn parse_transform(t: &str) -> Result<DMat4, String> {
    let mut m = [0.0f64; 12];
    let mut n = 0usize;
    for tok in t.split_whitespace() {
        let slot = m.get_mut(n).ok_or_else(|| "transform has more than 12 numbers".to_string())?;
        *slot = tok.parse().map_err(|_| format!("transform value `{}` is not a number", clip(tok)))?;
        n += 1;
    }
    if n != 12 {
        return Err(format!("transform has {n} numbers, needs 12"));
    }
    Ok(DMat4::from_cols_array(&[m[0], m[1], m[2], 0.0, m[3], m[4], m[5], 0.0, m[6], m[7], m[8], 0.0, m[9], m[10], m[11], 1.0]))
}

fn build(model: &Model, entry: &str, path: &Path, limits: &ReadLimits) -> Result<RawMesh, ReadError> {
    if !model.saw_build {
        return Err(ReadError::at(path, format!("zip entry {entry}"), ReadErrorKind::Syntax("no <build> element".into())));
    }
    if model.items.is_empty() {
        return Err(ReadError::at(path, format!("zip entry {entry}"), ReadErrorKind::Syntax("<build> has no <item>".into())));
    }
    let mut raw = RawMesh { unit_mm: Some(model.unit_mm), triangles_only: true, ..RawMesh::default() };
    let mut instances = 0usize;
    for (id, m, at) in &model.items {
        instantiate(model, *id, *m, 0, at, &mut raw, &mut instances, path, limits)?;
    }
    if raw.faces.is_empty() && raw.lines.is_empty() {
        return Err(ReadError::at(path, format!("zip entry {entry}"), ReadErrorKind::Syntax("the build has no triangles or beams".into())));
    }
    Ok(raw)
}

#[allow(clippy::too_many_arguments)]
fn instantiate(
    model: &Model,
    id: u64,
    m: DMat4,
    depth: usize,
    at: &str,
    raw: &mut RawMesh,
    instances: &mut usize,
    path: &Path,
    limits: &ReadLimits,
) -> Result<(), ReadError> {
    if depth > MAX_COMPONENT_DEPTH {
        return Err(ReadError::at(path, at, ReadErrorKind::Syntax(format!("components nested deeper than {MAX_COMPONENT_DEPTH} (a cycle?)"))));
    }
    *instances += 1;
    if *instances > MAX_INSTANCES {
        return Err(ReadError::at(path, at, ReadErrorKind::TooLarge(format!("more than {MAX_INSTANCES} object instances"))));
    }
    let obj = model.objects.get(&id).ok_or_else(|| ReadError::at(path, at, ReadErrorKind::Syntax(format!("refers to object {id}, which does not exist"))))?;
    let base = raw.positions.len();
    if base + obj.vertices.len() > limits.max_vertices {
        return Err(ReadError::at(path, at, ReadErrorKind::TooLarge(format!("more than {} vertices (raise it with --max-vertices)", limits.max_vertices))));
    }
    if raw.faces.len() + raw.lines.len() + obj.triangles.len() + obj.beams.len() > limits.max_elements() {
        return Err(ReadError::at(path, at, ReadErrorKind::TooLarge(format!("more than {} faces and edges (raise --max-vertices)", limits.max_elements()))));
    }
    raw.positions.extend(obj.vertices.iter().map(|&p| m.transform_point3(p)));
    raw.faces.extend(obj.triangles.iter().map(|t| t.iter().map(|&v| base + v).collect()));
    raw.lines.extend(obj.beams.iter().map(|&[a, b]| [base + a, base + b]));
    for (cid, cm, cat) in &obj.components {
        instantiate(model, *cid, m * *cm, depth + 1, cat, raw, instances, path, limits)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    /// A 3MF package with these entries (stored, uncompressed).
    fn package(entries: &[(&str, &str)]) -> Vec<u8> {
        let mut w = zip::ZipWriter::new(Cursor::new(Vec::new()));
        let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
        for (name, text) in entries {
            w.start_file(*name, opts).unwrap();
            w.write_all(text.as_bytes()).unwrap();
        }
        w.finish().unwrap().into_inner()
    }

    const HEAD: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<model unit="centimeter" xml:lang="en-US" xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02"
       xmlns:b="http://schemas.microsoft.com/3dmanufacturing/beamlattice/2017/02"
       xmlns:wp="https://example.org/wireplan" xmlns:p="http://schemas.microsoft.com/3dmanufacturing/production/2015/06">"#;

    fn model(body: &str) -> String {
        format!("{HEAD}{body}</model>")
    }

    const TRI: &str = r#"<object id="1" type="model"><mesh><vertices>
        <vertex x="0" y="0" z="0"/><vertex x="1" y="0" z="0"/><vertex x="0" y="1" z="0"/><vertex x="0" y="0" z="1"/>
      </vertices><triangles><triangle v1="0" v2="1" v3="2"/><triangle v1="0" v2="1" v3="3" wp:note="x"/></triangles></mesh></object>"#;

    fn read(xml: &str) -> Result<RawMesh, ReadError> {
        read_3mf(&package(&[("3D/3dmodel.model", xml)]), Path::new("m.3mf"), &ReadLimits::default())
    }

    #[test]
    fn mesh_units_and_build_transform() {
        let xml = model(&format!(r#"<resources>{TRI}</resources><build><item objectid="1" transform="2 0 0 0 2 0 0 0 2 10 20 30"/></build>"#));
        let raw = read(&xml).unwrap();
        assert_eq!(raw.unit_mm, Some(10.0));
        assert_eq!(raw.faces, vec![vec![0, 1, 2], vec![0, 1, 3]]);
        assert_eq!(raw.positions[1], DVec3::new(12.0, 20.0, 30.0));
        assert!(raw.triangles_only);
    }

    #[test]
    fn row_vector_convention() {
        // A rotation by +90° about z in 3MF's row-vector form: x' = -y, y' = x.
        let m = parse_transform("0 1 0 -1 0 0 0 0 1 0 0 0").unwrap();
        assert!(m.transform_point3(DVec3::X).abs_diff_eq(DVec3::Y, 1e-12));
    }

    #[test]
    fn components_and_beams() {
        let xml = model(&format!(
            r#"<resources>{TRI}
              <object id="2"><mesh><vertices><vertex x="0" y="0" z="0"/><vertex x="0" y="0" z="5"/></vertices>
                <b:beamlattice radius="0.5" minlength="0.1"><b:beams><b:beam v1="0" v2="1" wp:order="3"/></b:beams>
                <b:beamsets><b:beamset><b:ref index="0"/></b:beamset></b:beamsets></b:beamlattice></mesh></object>
              <object id="3"><components><component objectid="1" transform="1 0 0 0 1 0 0 0 1 5 0 0"/><component objectid="2"/></components></object>
            </resources><build><item objectid="3" transform="1 0 0 0 1 0 0 0 1 0 0 1"/></build>"#
        ));
        let raw = read(&xml).unwrap();
        assert_eq!(raw.faces.len(), 2);
        assert_eq!(raw.lines, vec![[4, 5]]);
        assert_eq!(raw.positions[0], DVec3::new(5.0, 0.0, 1.0));
        assert_eq!(raw.positions[5], DVec3::new(0.0, 0.0, 6.0));
    }

    #[test]
    fn start_part_from_rels() {
        let rels = r#"<?xml version="1.0"?><Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">
          <Relationship Target="/3D/other.model" Id="rel0" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/></Relationships>"#;
        let xml = model(&format!(r#"<resources>{TRI}</resources><build><item objectid="1"/></build>"#));
        let bytes = package(&[("_rels/.rels", rels), ("3D/other.model", &xml)]);
        assert_eq!(read_3mf(&bytes, Path::new("r.3mf"), &ReadLimits::default()).unwrap().faces.len(), 2);
    }

    #[test]
    fn errors_name_file_and_element() {
        let cases: Vec<(String, &str)> = vec![
            (model(&format!(r#"<resources>{}</resources><build><item objectid="1"/></build>"#, TRI.replace(r#"v3="3""#, r#"v3="9""#))), "<triangle> 1 of object 1"),
            (model(r#"<resources><object id="1"><mesh><vertices><vertex x="0" y="0" z="0"/></vertices><b:beamlattice><b:beams><b:beam v1="0" v2="4"/></b:beams></b:beamlattice></mesh></object></resources><build><item objectid="1"/></build>"#), "<beam> 0 of object 1"),
            (model(r#"<resources><object id="1"><mesh><vertices><vertex x="0" y="zero" z="0"/></vertices></mesh></object></resources>"#), "<vertex> 0 of object 1"),
            (model(&format!(r#"<resources>{TRI}</resources><build><item objectid="7"/></build>"#)), "<item> 0 of <build>"),
            (format!("{HEAD}<resources><object id=\"1\"></resources></model>"), "byte"),
            (format!("<!DOCTYPE model [<!ENTITY a \"b\">]>{}", model("")), "DTD"),
            (model(&format!(r#"<resources>{TRI}<object id="5"><components><component objectid="5"/></components></object></resources><build><item objectid="5"/></build>"#)), "cycle"),
        ];
        for (xml, want) in cases {
            let e = read(&xml).unwrap_err().to_string();
            assert!(e.starts_with("m.3mf, zip entry 3D/3dmodel.model") && e.contains(want), "{want}: {e}");
        }
    }

    #[test]
    fn limits_depth_and_entry_size() {
        let deep = model(&format!("{}{}", "<metadatagroup>".repeat(100), "</metadatagroup>".repeat(100)));
        let e = read(&deep).unwrap_err();
        assert!(matches!(e.kind, ReadErrorKind::TooLarge(_)) && e.to_string().contains("nested deeper"), "{e}");
        let xml = model(&format!(r#"<resources>{TRI}</resources><build><item objectid="1"/></build>"#));
        let small = ReadLimits { max_entry_bytes: 100, ..ReadLimits::default() };
        let e = read_3mf(&package(&[("3D/3dmodel.model", &xml)]), Path::new("z.3mf"), &small).unwrap_err();
        assert!(matches!(e.kind, ReadErrorKind::TooLarge(_)), "{e}");
    }

    #[test]
    fn shared_components_cannot_multiply_without_bound() {
        // Object k+1 holds object k twice: 2^20 copies of one tetrahedron.
        let mut objects = TRI.to_string();
        for k in 1..=20 {
            objects += &format!(r#"<object id="{}"><components><component objectid="{k}"/><component objectid="{k}"/></components></object>"#, k + 1);
        }
        let xml = model(&format!(r#"<resources>{objects}</resources><build><item objectid="21"/></build>"#));
        let limits = ReadLimits { max_vertices: 10_000, ..ReadLimits::default() };
        let e = read_3mf(&package(&[("3D/3dmodel.model", &xml)]), Path::new("x.3mf"), &limits).unwrap_err();
        assert!(matches!(e.kind, ReadErrorKind::TooLarge(_)), "{e}");
    }

    #[test]
    fn not_a_zip_and_missing_part() {
        let e = read_3mf(b"hello, not a zip", Path::new("n.3mf"), &ReadLimits::default()).unwrap_err().to_string();
        assert!(e.contains("n.3mf") && e.contains("not a zip"), "{e}");
        let e = read_3mf(&package(&[("readme.txt", "hi")]), Path::new("n.3mf"), &ReadLimits::default()).unwrap_err().to_string();
        assert!(e.contains("3D/3dmodel.model"), "{e}");
    }
}
