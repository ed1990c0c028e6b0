//! Everything that touches the filesystem: one reader per mesh format, the schedule
//! readers (JSON and the annotated 3MF), the printer-profile reader, the G-code reader
//! used by `compare`, the G-code writer (until it moves to `output`), and atomic file
//! output of the bytes `output` builds. Plans nothing.
//!
//! **Invariant:** readers never panic on any input; every error names the file and,
//! where there is one, the line or XML element.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::mesh::RawMesh;

mod annotated3mf;
mod frame;
pub mod gcode_read;
mod gltf;
mod obj;
mod stl;
mod threemf;

pub use self::gltf::read_gltf;
pub use frame::{read_frame, read_frame_material};
pub use obj::{obj_text, read_obj, read_obj_limited};
pub use stl::read_stl;
pub use crate::output::{SCHEDULE_PART, SCHEDULE_REL, WP_NS};
pub use annotated3mf::read_annotated_3mf;
pub use threemf::{read_3mf, DEFAULT_MODEL_PART};

/// A mesh file format wireplan reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Wavefront OBJ.
    Obj,
    /// glTF 2.0, JSON or binary GLB.
    Gltf,
    /// 3D Manufacturing Format, core and beam lattice.
    ThreeMf,
    /// STL, ASCII or binary.
    Stl,
    /// The spatial-extrusion frame JSON of Choreo and pb-construction.
    Frame,
    /// A wireplan schedule (JSON).
    Schedule,
}

impl Format {
    /// The default up axis of a format (ARCHITECTURE.md, "Printing frame and nozzle").
    pub fn default_up(self) -> crate::place::UpAxis {
        match self {
            Format::Obj | Format::Gltf => crate::place::UpAxis::PosY,
            _ => crate::place::UpAxis::PosZ,
        }
    }
    /// Lower-case name for messages and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Format::Obj => "obj",
            Format::Gltf => "gltf",
            Format::ThreeMf => "3mf",
            Format::Stl => "stl",
            Format::Frame => "frame-json",
            Format::Schedule => "schedule-json",
        }
    }
}

/// Limits that keep a hostile file from exhausting the machine.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadLimits {
    /// Largest input file, bytes.
    pub max_file_bytes: u64,
    /// Largest decompressed size of one 3MF zip entry, bytes.
    pub max_entry_bytes: u64,
    /// Most vertices a mesh may have.
    pub max_vertices: usize,
    /// Most edges a mesh may have after welding (each is a node of the collision graph).
    pub max_edges: usize,
    /// Deepest XML nesting accepted.
    pub max_xml_depth: usize,
}

impl ReadLimits {
    /// Most faces plus free edges a mesh may have: 8 per allowed vertex (a closed
    /// triangle mesh has about 2). Stops instancing (glTF nodes, 3MF components) from
    /// multiplying a small mesh without bound.
    pub fn max_elements(&self) -> usize {
        self.max_vertices.saturating_mul(8)
    }

    /// Refuses a welded mesh of `edges` edges over `max_edges`, naming `path`.
    ///
    /// # Errors
    /// [`ReadErrorKind::TooLarge`] over the limit.
    pub fn check_edges(&self, edges: usize, path: &Path) -> Result<(), ReadError> {
        if edges > self.max_edges {
            return Err(ReadError::new(path, ReadErrorKind::TooLarge(format!("{edges} edges, over the limit of {} (raise it with --max-edges)", self.max_edges))));
        }
        Ok(())
    }
}

impl Default for ReadLimits {
    fn default() -> ReadLimits {
        ReadLimits { max_file_bytes: 512 << 20, max_entry_bytes: 1 << 30, max_vertices: 5_000_000, max_edges: 15_000_000, max_xml_depth: 64 }
    }
}

/// What went wrong reading a file.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ReadErrorKind {
    /// The operating system refused (missing file, permissions); the OS error is the
    /// [`ReadError`]'s source.
    Io(IoFailure),
    /// The content is not valid for its format.
    Syntax(String),
    /// Valid but uses something wireplan does not read.
    Unsupported(String),
    /// Over one of the [`ReadLimits`].
    TooLarge(String),
    /// The format could not be told from the name or the content.
    UnknownFormat,
}

/// What the operating system refused: what was being done (a file name, `cannot
/// write`; may be empty) and the OS error, when there is one.
#[derive(Debug, Clone)]
pub struct IoFailure {
    context: String,
    source: Option<std::sync::Arc<std::io::Error>>,
}

impl IoFailure {
    /// `context` failed with `error`.
    pub fn new(context: impl Into<String>, error: std::io::Error) -> IoFailure {
        IoFailure { context: context.into(), source: Some(std::sync::Arc::new(error)) }
    }
    /// A refusal without an OS error (for example `is a directory`).
    pub fn message(context: impl Into<String>) -> IoFailure {
        IoFailure { context: context.into(), source: None }
    }
    /// The OS error.
    pub fn io_error(&self) -> Option<&std::io::Error> {
        self.source.as_deref()
    }
}

impl PartialEq for IoFailure {
    fn eq(&self, other: &IoFailure) -> bool {
        let key = |f: &IoFailure| f.source.as_ref().map(|e| (e.kind(), e.to_string()));
        self.context == other.context && key(self) == key(other)
    }
}

impl fmt::Display for IoFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.source, self.context.is_empty()) {
            (Some(e), true) => write!(f, "{e}"),
            (Some(e), false) => write!(f, "{}: {e}", self.context),
            (None, _) => f.write_str(&self.context),
        }
    }
}

/// An error reading `path`, with the location inside it when there is one.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadError {
    /// The file.
    pub path: PathBuf,
    /// Where in the file: `line 12`, `element <beam>`, `zip entry 3D/3dmodel.model`.
    pub location: Option<String>,
    /// What.
    pub kind: ReadErrorKind,
}

impl ReadError {
    /// An error about the whole file.
    pub fn new(path: &Path, kind: ReadErrorKind) -> ReadError {
        ReadError { path: path.to_path_buf(), location: None, kind }
    }
    /// An error at a place in the file.
    pub fn at(path: &Path, location: impl Into<String>, kind: ReadErrorKind) -> ReadError {
        ReadError { path: path.to_path_buf(), location: Some(location.into()), kind }
    }
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(l) = &self.location {
            write!(f, ", {l}")?;
        }
        match &self.kind {
            ReadErrorKind::Io(m) => write!(f, ": cannot read: {m}"),
            ReadErrorKind::Syntax(m) => write!(f, ": {m}"),
            ReadErrorKind::Unsupported(m) => write!(f, ": unsupported: {m}"),
            ReadErrorKind::TooLarge(m) => write!(f, ": too large: {m}"),
            ReadErrorKind::UnknownFormat => write!(f, ": unknown format (expected .obj, .gltf, .glb, .3mf, .stl or a frame .json)"),
        }
    }
}

impl std::error::Error for ReadError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            ReadErrorKind::Io(f) => f.source.as_deref().map(|e| e as &(dyn std::error::Error + 'static)),
            _ => None,
        }
    }
}

/// Tells the format from the extension, then from the first bytes.
pub fn detect_format(path: &Path, bytes: &[u8]) -> Option<Format> {
    let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("obj") => return Some(Format::Obj),
        Some("gltf") | Some("glb") => return Some(Format::Gltf),
        Some("3mf") => return Some(Format::ThreeMf),
        Some("stl") => return Some(Format::Stl),
        _ => {}
    }
    if bytes.starts_with(b"glTF") {
        return Some(Format::Gltf);
    }
    if bytes.starts_with(b"PK\x03\x04") {
        return Some(Format::ThreeMf);
    }
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(4096)]);
    if head.contains("\"wireplan-schedule\"") {
        return Some(Format::Schedule);
    }
    if head.contains("\"node_list\"") || head.contains("\"element_list\"") || ext.as_deref() == Some("json") && head.contains("\"assembly_type\"") {
        return Some(Format::Frame);
    }
    // A frame's `node_list` can come after a long header (materials, base frame).
    if ext.as_deref() == Some("json") && bytes.windows(11).any(|w| w == b"\"node_list\"") {
        return Some(Format::Frame);
    }
    if head.contains("\"asset\"") {
        return Some(Format::Gltf);
    }
    if head.trim_start().starts_with("solid") {
        return Some(Format::Stl);
    }
    if head.lines().any(|l| l.starts_with("v ")) {
        return Some(Format::Obj);
    }
    None
}

/// Reads the whole file, within the size limit.
///
/// # Errors
/// I/O errors and files over `limits.max_file_bytes`.
pub fn read_bytes(path: &Path, limits: &ReadLimits) -> Result<Vec<u8>, ReadError> {
    let meta = std::fs::metadata(path).map_err(|e| ReadError::new(path, ReadErrorKind::Io(IoFailure::new("", e))))?;
    if meta.is_dir() {
        return Err(ReadError::new(path, ReadErrorKind::Io(IoFailure::message("is a directory"))));
    }
    if meta.len() > limits.max_file_bytes {
        return Err(ReadError::new(
            path,
            ReadErrorKind::TooLarge(format!("{} bytes, over the limit of {} (raise it with --max-file-mb)", meta.len(), limits.max_file_bytes)),
        ));
    }
    std::fs::read(path).map_err(|e| ReadError::new(path, ReadErrorKind::Io(IoFailure::new("", e))))
}

/// Reads a mesh file of any supported format.
///
/// # Errors
/// Whatever the format's reader refuses; a file whose format cannot be told.
pub fn read_mesh(path: &Path, limits: &ReadLimits) -> Result<(RawMesh, Format), ReadError> {
    let bytes = read_bytes(path, limits)?;
    read_mesh_bytes(&bytes, path, limits)
}

/// Reads a mesh from bytes already in memory; `path` names it in errors and locates
/// external glTF buffers.
///
/// # Errors
/// As [`read_mesh`].
pub fn read_mesh_bytes(bytes: &[u8], path: &Path, limits: &ReadLimits) -> Result<(RawMesh, Format), ReadError> {
    let format = detect_format(path, bytes).ok_or_else(|| ReadError::new(path, ReadErrorKind::UnknownFormat))?;
    let raw = match format {
        Format::Obj => read_obj_limited(bytes, path, limits)?,
        Format::Gltf => read_gltf(bytes, path, limits)?,
        Format::ThreeMf => read_3mf(bytes, path, limits)?,
        Format::Stl => read_stl(bytes, path, limits)?,
        Format::Frame => read_frame(bytes, path, limits)?,
        Format::Schedule => {
            return Err(ReadError::new(path, ReadErrorKind::Unsupported("this is a schedule, not a mesh; use `wireplan check` or `wireplan gcode` on it".into())))
        }
    };
    if raw.positions.len() > limits.max_vertices {
        return Err(ReadError::new(
            path,
            ReadErrorKind::TooLarge(format!("{} vertices, over the limit of {} (raise it with --max-vertices)", raw.positions.len(), limits.max_vertices)),
        ));
    }
    Ok((raw, format))
}

/// Reads a schedule from a file: the schedule JSON, or an annotated 3MF that wireplan
/// wrote (told apart by the zip signature).
///
/// # Errors
/// I/O errors; not a schedule (with the reason); a 3MF without an embedded schedule.
pub fn read_schedule(path: &Path) -> Result<crate::schedule::Schedule, ReadError> {
    let limits = ReadLimits::default();
    let bytes = read_bytes(path, &limits)?;
    read_schedule_bytes(&bytes, path, &limits)
}

/// Reads a schedule from bytes already in memory; `path` names it in errors.
///
/// # Errors
/// As [`read_schedule`].
pub fn read_schedule_bytes(bytes: &[u8], path: &Path, limits: &ReadLimits) -> Result<crate::schedule::Schedule, ReadError> {
    if bytes.starts_with(b"PK\x03\x04") {
        return read_annotated_3mf(bytes, path, limits);
    }
    let text = std::str::from_utf8(bytes).map_err(|_| ReadError::new(path, ReadErrorKind::Syntax("not a schedule: neither UTF-8 JSON nor a 3MF package".into())))?;
    crate::schedule::Schedule::from_json(text).map_err(|e| ReadError::new(path, ReadErrorKind::Syntax(e.to_string())))
}

/// Why a printer profile file could not be used. The OS or profile error is the source.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ProfileError {
    /// The file could not be read (and no preset has that name).
    #[error("cannot read printer profile {} (nor is it a preset: wireplan printer --list)", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a valid profile.
    #[error("printer profile {}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: crate::printer::PrinterError,
    },
}

/// Reads and validates a printer profile (TOML).
///
/// # Errors
/// An unreadable file, or a profile [`crate::Printer::from_toml`] refuses.
pub fn read_printer(path: &Path) -> Result<crate::printer::Printer, ProfileError> {
    // A bundled preset's name, unless a file of that name is there.
    if !path.exists() {
        if let Some(p) = path.to_str().and_then(crate::printer::Printer::preset) {
            return Ok(p);
        }
    }
    let text = std::fs::read_to_string(path).map_err(|source| ProfileError::Read { path: path.to_path_buf(), source })?;
    crate::printer::Printer::from_toml(&text).map_err(|source| ProfileError::Invalid { path: path.to_path_buf(), source })
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, then a rename, so a
/// failed or interrupted run never leaves a partial output.
///
/// # Errors
/// I/O errors, with the temporary file removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReadError> {
    use std::io::Write;
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        ReadError::new(path, ReadErrorKind::Io(IoFailure::new("cannot write", e)))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn io_errors_keep_the_os_error_as_source() {
        let e = read_bytes(Path::new("/nonexistent-wireplan/x.obj"), &ReadLimits::default()).unwrap_err();
        let source = std::error::Error::source(&e).expect("a source");
        assert_eq!(source.downcast_ref::<std::io::Error>().map(|e| e.kind()), Some(std::io::ErrorKind::NotFound));
        assert!(e.to_string().starts_with("/nonexistent-wireplan/x.obj: cannot read: "), "{e}");
        let p = read_printer(Path::new("/nonexistent-wireplan/p.toml")).unwrap_err();
        assert!(std::error::Error::source(&p).is_some());
        assert_eq!(p.to_string(), "cannot read printer profile /nonexistent-wireplan/p.toml (nor is it a preset: wireplan printer --list)");
        // A preset's name is a profile unless a file of that name exists.
        assert_eq!(read_printer(Path::new("open5x")).unwrap().name, "open5x");
    }
}
