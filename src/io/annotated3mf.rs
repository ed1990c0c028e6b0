//! Reading a schedule back from the annotated 3MF that `output::threemf` writes: the
//! embedded schedule JSON (found through its relationship, else at [`SCHEDULE_PART`]) is
//! the source of truth, and the beam lattice is checked against it (same vertices and
//! edges) so that an edited geometry is refused rather than silently paired with a stale
//! plan. Writes nothing.

use std::io::Cursor;
use std::path::Path;

use glam::DVec3;
use quick_xml::events::Event;
use zip::ZipArchive;

use super::threemf::{read_3mf, read_entry, start_part};
use super::{ReadError, ReadErrorKind, ReadLimits};
use crate::output::{SCHEDULE_PART, SCHEDULE_REL};
use crate::schedule::Schedule;

/// The relationships part of a package part: `3D/x.model` → `3D/_rels/x.model.rels`.
fn rels_of(part: &str) -> String {
    match part.rsplit_once('/') {
        Some((dir, name)) => format!("{dir}/_rels/{name}.rels"),
        None => format!("_rels/{part}.rels"),
    }
}

/// The target of the schedule relationship in a `.rels` part, if any.
fn schedule_target(rels: &[u8]) -> Option<String> {
    let mut r = quick_xml::Reader::from_reader(rels);
    let mut buf = Vec::new();
    loop {
        match r.read_event_into(&mut buf) {
            Ok(Event::Start(e)) | Ok(Event::Empty(e)) if e.local_name().as_ref() == b"Relationship" => {
                let get = |key: &[u8]| {
                    e.attributes().flatten().find(|a| a.key.as_ref() == key).and_then(|a| a.unescape_value().ok().map(|v| v.trim().to_string()))
                };
                if get(b"Type").as_deref() == Some(SCHEDULE_REL) {
                    return get(b"Target").map(|t| t.trim_start_matches('/').to_string());
                }
            }
            Ok(Event::Eof) | Err(_) => return None,
            _ => {}
        }
        buf.clear();
    }
}

/// Reads a schedule back from an annotated 3MF in memory.
///
/// # Errors
/// Whatever the 3MF reader refuses; a package without an embedded schedule; an embedded
/// schedule that is not a valid one; a beam lattice whose vertices or beams disagree
/// with it.
pub fn read_annotated_3mf(bytes: &[u8], path: &Path, limits: &ReadLimits) -> Result<Schedule, ReadError> {
    let raw = read_3mf(bytes, path, limits)?;
    let mut zip = ZipArchive::new(Cursor::new(bytes)).map_err(|e| ReadError::new(path, ReadErrorKind::Syntax(format!("not a zip archive: {e}"))))?;
    let part = start_part(&mut zip, path, limits)?;
    let target = match read_entry(&mut zip, &rels_of(&part), path, limits)? {
        Some(rels) => schedule_target(&rels),
        None => None,
    };
    let target = target.unwrap_or_else(|| SCHEDULE_PART.to_string());
    let loc = format!("zip entry {target}");
    let json = read_entry(&mut zip, &target, path, limits)?.ok_or_else(|| {
        ReadError::new(
            path,
            ReadErrorKind::Unsupported("a 3MF without an embedded wireplan schedule (write one with `wireplan plan --3mf` or `wireplan export --3mf`)".into()),
        )
    })?;
    let text = String::from_utf8(json).map_err(|_| ReadError::at(path, loc.clone(), ReadErrorKind::Syntax("the schedule is not UTF-8".into())))?;
    let s = Schedule::from_json(&text).map_err(|e| ReadError::at(path, loc.clone(), ReadErrorKind::Syntax(e.to_string())))?;
    let disagree = |what: String| ReadError::at(path, format!("zip entry {part}"), ReadErrorKind::Syntax(format!("the beam lattice disagrees with the embedded schedule: {what}")));
    if raw.positions.len() != s.vertices.len() {
        return Err(disagree(format!("{} vertices, the schedule has {}", raw.positions.len(), s.vertices.len())));
    }
    let scale = raw.unit_mm.unwrap_or(1.0);
    for (i, (p, v)) in raw.positions.iter().zip(&s.vertices).enumerate() {
        let v = DVec3::from(*v);
        if (*p * scale - v).length() > 1e-9 * (1.0 + v.length()) {
            return Err(disagree(format!("vertex {i} is at {:?}, the schedule has {:?}", (*p * scale).to_array(), v.to_array())));
        }
    }
    if raw.lines != s.edges {
        let n = raw.lines.iter().zip(&s.edges).position(|(a, b)| a != b).unwrap_or(raw.lines.len().min(s.edges.len()));
        return Err(disagree(format!("{} beams, the schedule has {} edges, first difference at beam {n}", raw.lines.len(), s.edges.len())));
    }
    Ok(s)
}
