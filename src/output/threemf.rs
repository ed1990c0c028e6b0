//! The annotated 3MF of a schedule: a 3MF package (zip, deflate) with the model's faces
//! fan-triangulated, a Beam Lattice with one beam per edge, the print order as beamsets
//! (one per strip, in step order) and as attributes in the wireplan namespace on each
//! beam, planner metadata, and the whole schedule JSON as the extra part
//! [`SCHEDULE_PART`] so that reading it back (`io::read_annotated_3mf`) is lossless. Also
//! the plain core 3MF (triangles only) for slicers. Builds bytes; reads nothing, and
//! writing the bytes to disk is the caller's (`io::write_atomic`).

use std::io::{Cursor, Write};

use glam::DVec3;
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, BytesText, Event};
use quick_xml::Writer;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

use crate::schedule::{Schedule, ScheduleError};

/// The wireplan XML namespace of the per-beam attributes and the metadata.
pub const WP_NS: &str = "https://wireplan.dev/3mf/2026";
/// The relationship type from the model part to the embedded schedule JSON.
pub const SCHEDULE_REL: &str = "https://wireplan.dev/3mf/2026/schedule";
/// Where the embedded schedule JSON lives in the package.
pub const SCHEDULE_PART: &str = "Metadata/wireplan-schedule.json";

const CORE_NS: &str = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02";
const BEAM_NS: &str = "http://schemas.microsoft.com/3dmanufacturing/beamlattice/2017/02";
const MODEL_PART: &str = "3D/3dmodel.model";
const MODEL_RELS: &str = "3D/_rels/3dmodel.model.rels";
const START_PART_REL: &str = "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel";
const RELS_NS: &str = "http://schemas.openxmlformats.org/package/2006/relationships";
/// Longest beam lattice `minlength`, mm: beams shorter than it would be ignored.
const MIN_LENGTH_MM: f64 = 1e-4;

/// Why a schedule cannot become a 3MF package.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
#[allow(missing_docs)] // variant fields are described by the messages
pub enum ThreeMfWriteError {
    /// The schedule's indices or numbers are invalid.
    #[error("{0}")]
    Schedule(#[from] ScheduleError),
    /// The schedule's printer profile is invalid (the beam radius comes from it).
    #[error("printer profile: {0}")]
    Profile(#[from] crate::printer::PrinterError),
    /// A core 3MF needs triangles.
    #[error("the schedule has no faces, and a core 3MF needs triangles (use the annotated 3MF with its beam lattice)")]
    NoFaces,
    /// A beam must join two distinct vertices at a positive distance.
    #[error("edge {edge} joins vertex {a} to vertex {b} at zero length; a beam lattice cannot hold it")]
    ZeroLength { edge: usize, a: usize, b: usize },
    /// The XML or zip writer failed (out of memory, in practice).
    #[error("cannot build the package: {0}")]
    Package(String),
}

/// A 3MF number: the shortest text that reads back to the same f64, never `-0`.
fn num(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else {
        format!("{x}")
    }
}

type Xml = Writer<Vec<u8>>;

fn emit(w: &mut Xml, e: Event<'_>) -> Result<(), ThreeMfWriteError> {
    w.write_event(e).map_err(|e| ThreeMfWriteError::Package(e.to_string()))
}

fn empty(w: &mut Xml, name: &str, attrs: &[(&str, &str)]) -> Result<(), ThreeMfWriteError> {
    emit(w, Event::Empty(BytesStart::new(name).with_attributes(attrs.iter().copied())))
}

fn start(w: &mut Xml, name: &str, attrs: &[(&str, &str)]) -> Result<(), ThreeMfWriteError> {
    emit(w, Event::Start(BytesStart::new(name).with_attributes(attrs.iter().copied())))
}

fn end(w: &mut Xml, name: &str) -> Result<(), ThreeMfWriteError> {
    emit(w, Event::End(BytesEnd::new(name)))
}

fn text_element(w: &mut Xml, name: &str, attrs: &[(&str, &str)], text: &str) -> Result<(), ThreeMfWriteError> {
    start(w, name, attrs)?;
    emit(w, Event::Text(BytesText::new(text)))?;
    end(w, name)
}

fn xml_writer() -> Result<Xml, ThreeMfWriteError> {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 1);
    emit(&mut w, Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    Ok(w)
}

/// The faces as a triangle fan each, without triangles that repeat a vertex. Each fan
/// starts at the first corner whose diagonals are neither edges nor diagonals used
/// before (two quads meeting at opposite corners would otherwise share a diagonal and
/// make the surface non-manifold); the first corner when there is none.
fn fan_triangles(s: &Schedule) -> Vec<[usize; 3]> {
    let key = |a: usize, b: usize| (a.min(b), a.max(b));
    let mut used: std::collections::HashSet<(usize, usize)> = s.edges.iter().map(|&[a, b]| key(a, b)).collect();
    for f in &s.faces {
        used.extend((0..f.len()).map(|i| key(f[i], f[(i + 1) % f.len()])));
    }
    let mut out = Vec::new();
    for f in &s.faces {
        let n = f.len();
        let diagonals = |k: usize| (2..n.saturating_sub(1)).map(move |i| key(f[k], f[(k + i) % n]));
        let start = (0..n).find(|&k| diagonals(k).all(|d| !used.contains(&d))).unwrap_or(0);
        used.extend(diagonals(start));
        let f: Vec<usize> = (0..n).map(|i| f[(start + i) % n]).collect();
        for i in 1..n.saturating_sub(1) {
            let t = [f[0], f[i], f[i + 1]];
            if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                out.push(t);
            }
        }
    }
    out
}

/// Which parts of the annotated package to write.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Annotated,
    Core,
}

fn model_xml(s: &Schedule, kind: Kind) -> Result<Vec<u8>, ThreeMfWriteError> {
    let version = env!("CARGO_PKG_VERSION");
    let mut w = xml_writer()?;
    let mut root: Vec<(&str, &str)> = vec![("unit", "millimeter"), ("xml:lang", "en-US"), ("xmlns", CORE_NS)];
    if kind == Kind::Annotated {
        root.extend([("xmlns:b", BEAM_NS), ("xmlns:wp", WP_NS), ("requiredextensions", "b")]);
    }
    start(&mut w, "model", &root)?;
    let app = format!("wireplan {version}");
    text_element(&mut w, "metadata", &[("name", "Application")], &app)?;
    if let Some(src) = s.source.as_deref() {
        text_element(&mut w, "metadata", &[("name", "Title")], src)?;
    }
    if kind == Kind::Annotated {
        let status = s.status.to_string();
        let steps = s.steps.len().to_string();
        let schedule = format!("/{SCHEDULE_PART}");
        for (name, value) in [
            ("wp:version", version),
            ("wp:printer", s.printer.name.as_str()),
            ("wp:status", status.as_str()),
            ("wp:steps", steps.as_str()),
            ("wp:schedule", schedule.as_str()),
        ] {
            text_element(&mut w, "metadata", &[("name", name)], value)?;
        }
    }
    start(&mut w, "resources", &[])?;
    start(&mut w, "object", &[("id", "1"), ("type", "model"), ("name", "wireplan wireframe")])?;
    start(&mut w, "mesh", &[])?;
    start(&mut w, "vertices", &[])?;
    for v in &s.vertices {
        let (x, y, z) = (num(v[0]), num(v[1]), num(v[2]));
        empty(&mut w, "vertex", &[("x", &x), ("y", &y), ("z", &z)])?;
    }
    end(&mut w, "vertices")?;
    // lib3mf writes an empty <triangles> for a lattice-only object; so does wireplan.
    start(&mut w, "triangles", &[])?;
    for t in fan_triangles(s) {
        let (a, b, c) = (t[0].to_string(), t[1].to_string(), t[2].to_string());
        empty(&mut w, "triangle", &[("v1", &a), ("v2", &b), ("v3", &c)])?;
    }
    end(&mut w, "triangles")?;
    if kind == Kind::Annotated {
        beam_lattice(&mut w, s)?;
    }
    end(&mut w, "mesh")?;
    end(&mut w, "object")?;
    end(&mut w, "resources")?;
    start(&mut w, "build", &[])?;
    empty(&mut w, "item", &[("objectid", "1")])?;
    end(&mut w, "build")?;
    end(&mut w, "model")?;
    let mut bytes = w.into_inner();
    bytes.push(b'\n');
    Ok(bytes)
}

fn beam_lattice(w: &mut Xml, s: &Schedule) -> Result<(), ThreeMfWriteError> {
    let mut shortest = f64::INFINITY;
    for (k, &[a, b]) in s.edges.iter().enumerate() {
        let len = DVec3::from(s.vertices[a]).distance(DVec3::from(s.vertices[b]));
        if a == b || len <= 0.0 {
            return Err(ThreeMfWriteError::ZeroLength { edge: k, a, b });
        }
        shortest = shortest.min(len);
    }
    let min_length = num(MIN_LENGTH_MM.min(shortest / 2.0));
    let radius = num(s.printer.gcode.wire_diameter_mm / 2.0);
    start(w, "b:beamlattice", &[("radius", &radius), ("minlength", &min_length), ("clippingmode", "none")])?;
    start(w, "b:beams", &[])?;
    // Beam k is edge k; the step printing it, if any.
    let mut step_of: Vec<Option<usize>> = vec![None; s.edges.len()];
    for (i, st) in s.steps.iter().enumerate() {
        step_of[st.edge].get_or_insert(i);
    }
    let mut reason: Vec<Option<&crate::schedule::Reason>> = vec![None; s.edges.len()];
    for u in &s.unprinted {
        reason[u.edge].get_or_insert(&u.reason);
    }
    for (k, &[a, b]) in s.edges.iter().enumerate() {
        let (v1, v2) = (a.to_string(), b.to_string());
        let mut attrs: Vec<(String, String)> = vec![("v1".into(), v1), ("v2".into(), v2)];
        if let Some(i) = step_of[k] {
            let st = &s.steps[i];
            attrs.push(("wp:order".into(), i.to_string()));
            attrs.push(("wp:strip".into(), st.strip.to_string()));
            attrs.push(("wp:from".into(), st.from.to_string()));
            for (name, c) in ["wp:ox", "wp:oy", "wp:oz"].into_iter().zip(st.orientation) {
                attrs.push((name.into(), num(c)));
            }
        } else {
            attrs.push(("wp:unprinted".into(), reason[k].map_or_else(|| "not scheduled".to_string(), |r| r.to_string())));
        }
        let refs: Vec<(&str, &str)> = attrs.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
        empty(w, "b:beam", &refs)?;
    }
    end(w, "b:beams")?;
    // One beamset per run of steps in one strip, in print order; then the unprinted edges.
    let mut sets: Vec<(String, String, Vec<usize>)> = Vec::new();
    for st in &s.steps {
        match sets.last_mut() {
            Some((_, id, refs)) if *id == format!("wireplan-strip-{}", st.strip) => refs.push(st.edge),
            _ => sets.push((format!("strip {}", st.strip), format!("wireplan-strip-{}", st.strip), vec![st.edge])),
        }
    }
    let unprinted: Vec<usize> = (0..s.edges.len()).filter(|&k| step_of[k].is_none()).collect();
    if !unprinted.is_empty() {
        sets.push(("unprinted".into(), "wireplan-unprinted".into(), unprinted));
    }
    if !sets.is_empty() {
        start(w, "b:beamsets", &[])?;
        for (name, id, refs) in &sets {
            start(w, "b:beamset", &[("name", name), ("identifier", id)])?;
            for r in refs {
                empty(w, "b:ref", &[("index", &r.to_string())])?;
            }
            end(w, "b:beamset")?;
        }
        end(w, "b:beamsets")?;
    }
    end(w, "b:beamlattice")
}

fn content_types(kind: Kind) -> Result<Vec<u8>, ThreeMfWriteError> {
    let mut w = xml_writer()?;
    start(&mut w, "Types", &[("xmlns", "http://schemas.openxmlformats.org/package/2006/content-types")])?;
    empty(&mut w, "Default", &[("Extension", "rels"), ("ContentType", "application/vnd.openxmlformats-package.relationships+xml")])?;
    empty(&mut w, "Default", &[("Extension", "model"), ("ContentType", "application/vnd.ms-package.3dmanufacturing-3dmodel+xml")])?;
    if kind == Kind::Annotated {
        empty(&mut w, "Default", &[("Extension", "json"), ("ContentType", "application/json")])?;
    }
    end(&mut w, "Types")?;
    Ok(w.into_inner())
}

fn relationships(target: &str, id: &str, ty: &str) -> Result<Vec<u8>, ThreeMfWriteError> {
    let mut w = xml_writer()?;
    start(&mut w, "Relationships", &[("xmlns", RELS_NS)])?;
    empty(&mut w, "Relationship", &[("Target", target), ("Id", id), ("Type", ty)])?;
    end(&mut w, "Relationships")?;
    Ok(w.into_inner())
}

fn package(entries: &[(&str, Vec<u8>)]) -> Result<Vec<u8>, ThreeMfWriteError> {
    // Deflate's fastest level: the bundled plan's package is a quarter larger than at the
    // default level (51 KB against 40 KB) and is written in half the time.
    let opts = SimpleFileOptions::default().compression_method(CompressionMethod::Deflated).compression_level(Some(1)).last_modified_time(DateTime::default());
    let mut zip = ZipWriter::new(Cursor::new(Vec::new()));
    let err = |e: &dyn std::fmt::Display| ThreeMfWriteError::Package(e.to_string());
    for (name, bytes) in entries {
        zip.start_file(*name, opts).map_err(|e| err(&e))?;
        zip.write_all(bytes).map_err(|e| err(&e))?;
    }
    Ok(zip.finish().map_err(|e| err(&e))?.into_inner())
}

/// The annotated 3MF package of a schedule, byte-stable.
///
/// # Errors
/// An invalid schedule or profile; an edge of zero length.
pub fn annotated_3mf_bytes(s: &Schedule) -> Result<Vec<u8>, ThreeMfWriteError> {
    s.validate()?;
    s.printer.validate()?;
    let model = model_xml(s, Kind::Annotated)?;
    package(&[
        ("[Content_Types].xml", content_types(Kind::Annotated)?),
        ("_rels/.rels", relationships(&format!("/{MODEL_PART}"), "rel0", START_PART_REL)?),
        (MODEL_PART, model),
        (MODEL_RELS, relationships(&format!("/{SCHEDULE_PART}"), "rel1", SCHEDULE_REL)?),
        (SCHEDULE_PART, s.to_json().into_bytes()),
    ])
}

/// A plain core 3MF of the schedule's faces (triangles only, no extension), byte-stable.
///
/// # Errors
/// An invalid schedule; a schedule without faces.
pub fn core_3mf_bytes(s: &Schedule) -> Result<Vec<u8>, ThreeMfWriteError> {
    s.validate()?;
    if fan_triangles(s).is_empty() {
        return Err(ThreeMfWriteError::NoFaces);
    }
    package(&[
        ("[Content_Types].xml", content_types(Kind::Core)?),
        ("_rels/.rels", relationships(&format!("/{MODEL_PART}"), "rel0", START_PART_REL)?),
        (MODEL_PART, model_xml(s, Kind::Core)?),
    ])
}
