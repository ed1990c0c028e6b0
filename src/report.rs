//! The reports the commands print, each one type with `Display` (the text for a person)
//! and, where a command has `--json`, `Serialize` (maps with sorted keys): `info`'s
//! [`InfoReport`], `collide`'s [`CollideReport`], `check`'s [`CheckText`], the summary
//! `plan` prints on stderr ([`PlanSummary`]) and the warnings of a G-code output. Builds text only; prints, reads and writes nothing.

use std::fmt;
use std::path::Path;

use serde::{Serialize, Serializer};

use crate::check::CheckReport;
use crate::collide::CollideStats;
use crate::mesh::Warning;
use crate::pipeline::Loaded;
use crate::place::{self, Placement};
use crate::prep::PrepReport;
use crate::schedule::{Schedule, Status};

/// Serialises through a JSON value, so nested maps come out with sorted keys.
fn sorted<T: Serialize, S: Serializer>(value: &T, s: S) -> Result<S::Ok, S::Error> {
    serde_json::to_value(value).map_err(serde::ser::Error::custom)?.serialize(s)
}

/// Faces by number of sides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct FacesByArity {
    /// Faces of five or more sides.
    pub larger: usize,
    /// Quads.
    pub quads: usize,
    /// Triangles.
    pub triangles: usize,
}

/// An axis-aligned box, mm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bbox {
    /// Largest corner.
    pub max: [f64; 3],
    /// Smallest corner.
    pub min: [f64; 3],
}

/// What `wireplan info` reports: the mesh as read and placed (fields in sorted order, as
/// the JSON has them).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InfoReport {
    /// Bounding box of the placed mesh.
    pub bbox_mm: Bbox,
    /// Edges on one face only.
    pub boundary_edges: usize,
    /// Connected components.
    pub components: usize,
    /// Edges.
    pub edges: usize,
    /// Faces.
    pub faces: usize,
    /// Faces by number of sides.
    pub faces_by_arity: FacesByArity,
    /// The file's name.
    pub file: String,
    /// The format read (`obj`, `gltf`, …).
    pub format: &'static str,
    /// Edges on no face.
    pub free_edges: usize,
    /// Edges on more than two faces.
    pub non_manifold_edges: usize,
    /// How the mesh was placed.
    #[serde(serialize_with = "sorted")]
    pub placement: Placement,
    /// Vertices on the platform (within the profile's tolerance).
    pub platform_vertices: usize,
    /// What preparation did.
    #[serde(serialize_with = "sorted")]
    pub prep: PrepReport,
    /// Vertices.
    pub vertices: usize,
    /// Warnings, then the preparation notes.
    pub warnings: Vec<Warning>,
}

impl InfoReport {
    /// The report of a loaded mesh.
    pub fn new(l: &Loaded) -> InfoReport {
        let m = &l.mesh;
        let (triangles, quads, larger) = m.face_arity();
        let (lo, hi) = m.bbox();
        InfoReport {
            bbox_mm: Bbox { max: hi.to_array(), min: lo.to_array() },
            boundary_edges: m.boundary_edges().len(),
            components: m.components().len(),
            edges: m.edges().len(),
            faces: m.faces().len(),
            faces_by_arity: FacesByArity { larger, quads, triangles },
            file: l.name.clone(),
            format: l.format.name(),
            free_edges: m.free_edges().len(),
            non_manifold_edges: m.non_manifold_edges().len(),
            placement: l.placement.clone(),
            platform_vertices: place::platform_vertices(m, l.printer.platform_tolerance_mm).iter().filter(|p| **p).count(),
            prep: l.prep.clone(),
            vertices: m.vertices().len(),
            warnings: l.warnings.clone(),
        }
    }
}

/// `warning: …` for a warning, `note: …` for a preparation summary.
fn label(w: &Warning) -> &'static str {
    if w.kind.is_note() {
        "note"
    } else {
        "warning"
    }
}

impl fmt::Display for InfoReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = &self.faces_by_arity;
        let size = |i: usize| self.bbox_mm.max[i] - self.bbox_mm.min[i];
        writeln!(f, "{} ({})", self.file, self.format)?;
        writeln!(f, "  vertices            {}", self.vertices)?;
        writeln!(f, "  edges               {}", self.edges)?;
        writeln!(f, "  faces               {} ({} triangles, {} quads, {} larger)", self.faces, a.triangles, a.quads, a.larger)?;
        writeln!(f, "  components          {}", self.components)?;
        writeln!(f, "  boundary edges      {}", self.boundary_edges)?;
        writeln!(f, "  non-manifold edges  {}", self.non_manifold_edges)?;
        writeln!(f, "  free edges          {}", self.free_edges)?;
        writeln!(f, "  platform vertices   {}", self.platform_vertices)?;
        writeln!(f, "  size (mm)           {:.2} x {:.2} x {:.2}", size(0), size(1), size(2))?;
        for w in &self.warnings {
            writeln!(f, "  {}: {}", label(w), w.message)?;
        }
        Ok(())
    }
}

/// One line per warning and note of a loaded mesh, as `plan` prints them on stderr:
/// `wireplan: warning: FILE: …` or `wireplan: note: FILE: …`.
pub fn load_messages(l: &Loaded) -> String {
    l.warnings.iter().map(|w| format!("wireplan: {}: {}: {}\n", label(w), l.name, w.message)).collect()
}

/// What `wireplan collide` reports: the graph's statistics, the file and the peak memory.
#[derive(Debug, Clone, PartialEq)]
pub struct CollideReport<'a> {
    /// The file's name.
    pub file: &'a str,
    /// The graph's statistics.
    pub stats: &'a CollideStats,
    /// Peak resident memory of the process, bytes, when known.
    pub peak_memory_bytes: Option<u64>,
}

impl Serialize for CollideReport<'_> {
    /// The statistics with `file` and `peak_memory_bytes` added, keys sorted.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut v = serde_json::to_value(self.stats).map_err(serde::ser::Error::custom)?;
        v["file"] = self.file.into();
        v["peak_memory_bytes"] = self.peak_memory_bytes.into();
        v.serialize(s)
    }
}

impl fmt::Display for CollideReport<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let st = self.stats;
        writeln!(f, "{}: collision graph ({})", self.file, st.method)?;
        writeln!(f, "  nodes                     {}", st.nodes)?;
        writeln!(f, "  orientations              {}", st.orientations)?;
        writeln!(f, "  pairs considered          {}", st.pairs_considered)?;
        writeln!(f, "  orientation tests         {}", st.orientation_tests)?;
        writeln!(f, "  arcs                      {}", st.arcs)?;
        writeln!(f, "  mean orientations / arc   {:.1}", st.mean_orientations_per_arc)?;
        writeln!(f, "  closed in empty graph     {}", st.closed_in_empty_graph)?;
        writeln!(f, "  time                      {:.1} ms{}", st.millis, if st.from_cache { " (read from the graph cache)" } else { "" })?;
        if let Some(p) = self.peak_memory_bytes {
            writeln!(f, "  peak memory               {:.1} MiB", p as f64 / (1 << 20) as f64)?;
        }
        Ok(())
    }
}

/// `wireplan check`'s text: every violation, then the verdict line naming the file.
#[derive(Debug, Clone, Copy)]
pub struct CheckText<'a> {
    /// The schedule's file.
    pub file: &'a Path,
    /// The report.
    pub report: &'a CheckReport,
}

impl fmt::Display for CheckText<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = self.report;
        for v in &r.violations {
            writeln!(f, "{} [{}]", v.message, v.kind)?;
        }
        let verdict = match (r.valid, r.complete) {
            (true, true) => "valid".to_string(),
            (true, false) => format!("valid but incomplete (status {})", r.status),
            (false, _) => format!("invalid, {} violation(s)", r.violations.len()),
        };
        writeln!(
            f,
            "{}: {verdict}: {} edges, {} steps, {} missing, {} colliding steps, {} unsupported, {} bad orientations, {} strips, total rotation {:.1}°",
            self.file.display(),
            r.edges,
            r.steps,
            r.missing,
            r.collisions,
            r.unsupported,
            r.bad_orientations,
            r.strips,
            r.total_rotation_deg
        )
    }
}

/// What `plan` prints on stderr once the schedule is written: the outcome and counts,
/// the strands over the profile's `max_strand_mm`, and the first ten unprinted edges.
#[derive(Debug, Clone, Copy)]
pub struct PlanSummary<'a> {
    /// The input's name.
    pub name: &'a str,
    /// The schedule.
    pub schedule: &'a Schedule,
    /// Where it was written.
    pub written: &'a Path,
}

impl fmt::Display for PlanSummary<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = self.schedule;
        let st = &s.stats;
        let n = |x: Option<usize>| x.unwrap_or(0);
        writeln!(
            f,
            "wireplan: {}: {} — {} of {} edges in {} strips, {} peeling levels, arcs {} → {} after pruning; wrote {}",
            self.name,
            s.status,
            s.steps.len(),
            s.edges.len(),
            n(st.strips),
            n(st.levels),
            n(st.arcs),
            n(st.arcs_after_pruning),
            self.written.display()
        )?;
        if let Some(long) = st.strands_over_max_strand.as_ref().filter(|l| !l.is_empty()) {
            writeln!(
                f,
                "wireplan: warning: {} strands are longer than the profile's max_strand_mm ({} mm), e.g. step {}",
                long.len(),
                s.printer.gcode.max_strand_mm,
                long[0]
            )?;
        }
        for u in s.unprinted.iter().take(10) {
            writeln!(f, "  unprinted edge {}: {}", u.edge, u.reason)?;
        }
        if s.unprinted.len() > 10 {
            writeln!(f, "  ... and {} more unprinted edges (see the JSON)", s.unprinted.len() - 10)?;
        }
        Ok(())
    }
}

/// The warning about strands longer than the profile's `max_strand_mm`, for a G-code
/// output (`plan` says it once, in its [`PlanSummary`]).
pub fn long_strand_warning(s: &Schedule) -> Option<String> {
    let long = crate::output::long_strands(s);
    let (i, len) = long.first()?;
    Some(format!("wireplan: warning: {} strand(s) longer than max_strand_mm = {} mm, the first at step {i} ({len:.1} mm)", long.len(), s.printer.gcode.max_strand_mm))
}

/// The warning that the G-code of an incomplete plan prints only its scheduled steps.
pub fn incomplete_gcode_warning(s: &Schedule) -> Option<String> {
    (s.status != Status::Complete).then(|| format!("wireplan: warning: the plan is {}: the G-code prints only its {} scheduled steps", s.status, s.steps.len()))
}
