//! The planner's output type, `Schedule`, and its JSON contract
//! (`schema/schedule.v1.json`; ARCHITECTURE.md, "The schedule contract"): the steps, the
//! unprinted edges with typed reasons, the typed `stats` and the provenance fields.
//! Holds and validates data; plans and checks nothing.

use std::fmt;

use serde::{Deserialize, Serialize, Serializer};
use serde_json::{Map, Value};

use crate::mesh::{EdgeId, Warning};
use crate::place::Placement;
use crate::prep::PrepReport;
use crate::printer::Printer;
use crate::recover::Attempt;

/// The `format` value of every schedule document.
pub const FORMAT: &str = "wireplan-schedule";
/// The contract version this crate writes and reads.
pub const VERSION: u32 = 1;

/// How planning ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Every edge is scheduled, supported and collision-free.
    Complete,
    /// Peeling left a set R that no order can print (the paper's class (a)).
    Infeasible,
    /// The traversal cannot cross a cut (class (b) or (c)).
    Stuck,
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Status::Complete => "complete",
            Status::Infeasible => "infeasible",
            Status::Stuck => "stuck",
        })
    }
}

/// A step's platform pose (machine B and C before the profile's signs), degrees: exactly the
/// pose the G-code drives for the step (`machine::poses`: within the B limits, C unwrapped,
/// the least turn from the step before), with `R_B(b)·R_C(c)·orientation = +Z`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PlatformAngles {
    /// Tilt about machine Y.
    pub b_deg: f64,
    /// Rotation about the platform normal.
    pub c_deg: f64,
}

/// One strand: draw `edge` from vertex `from` to vertex `to` with the nozzle along
/// `orientation`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// Edge index into `edges`.
    pub edge: usize,
    /// Start vertex (supported when the step is printed).
    pub from: usize,
    /// End vertex.
    pub to: usize,
    /// Unit vector from the tip up the nozzle axis, printing frame.
    pub orientation: [f64; 3],
    /// Strip number: consecutive steps of one strip join end to start.
    pub strip: usize,
    /// The platform pose the G-code drives for this step.
    pub platform: PlatformAngles,
}

/// An edge the plan does not print, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Unprinted {
    /// Edge index.
    pub edge: usize,
    /// Why; written as its sentence for a person.
    pub reason: Reason,
}

/// Why an edge is not printed. Serialised as the sentence [`fmt::Display`] gives, and read
/// back from it; a sentence this crate does not write (another tool's) is kept as
/// [`Reason::Other`].
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Reason {
    /// Its connected component does not touch the platform.
    OffPlatform,
    /// In the cyclic core of R (Figure 7).
    CyclicCore,
    /// In R, outside its cyclic core.
    InR,
    /// On the blocking cut, waiting for another edge that must be printed first.
    CutNeedsFirst {
        /// The edge its collision constraint needs printed before it.
        edge: EdgeId,
    },
    /// On the blocking cut, with no collision-free orientation from a supported end.
    CutNoOrientation,
    /// Beyond the blocking cut.
    BeyondCut,
    /// A baseline found no collision-free orientation at its turn.
    NoFreeOrientation,
    /// A baseline found it unsupported at its turn and again when retried.
    Unsupported,
    /// A reason written by another tool, kept as read.
    Other(String),
}

const CUT_NEEDS_PREFIX: &str = "on the blocking cut: collision constraint needs edge ";
const CUT_NEEDS_SUFFIX: &str = " printed first";

impl Reason {
    /// The sentences of the reasons without data, in one place for writing and reading.
    const FIXED: [(Reason, &'static str); 7] = [
        (Reason::OffPlatform, "its component does not touch the platform"),
        (Reason::CyclicCore, "cyclic collision set R: each edge of this cycle collides in every orientation unless printed before the next"),
        (Reason::InR, "in R: closed unless an edge of the cyclic set is printed after it"),
        (Reason::CutNoOrientation, "on the blocking cut: no collision-free orientation from a supported end"),
        (Reason::BeyondCut, "beyond the blocking cut (unsupported until the cut is crossed)"),
        (
            Reason::NoFreeOrientation,
            "no collision-free orientation at its turn: the platform, the edge itself and the edges printed before it block every orientation in D",
        ),
        (Reason::Unsupported, "unsupported at its turn and again when retried at the end of the order"),
    ];

    /// The group the reason belongs to in summaries (`compare`'s `unprinted_reasons`): its
    /// sentence up to the first colon, so both blocking-cut reasons count together.
    pub fn group(&self) -> String {
        self.to_string().split(':').next().unwrap_or("").trim().to_string()
    }

    /// Reads a sentence back; never fails.
    pub fn parse(text: &str) -> Reason {
        if let Some((r, _)) = Reason::FIXED.iter().find(|(_, t)| *t == text) {
            return r.clone();
        }
        let needs = text.strip_prefix(CUT_NEEDS_PREFIX).and_then(|t| t.strip_suffix(CUT_NEEDS_SUFFIX)).and_then(|n| n.parse().ok());
        match needs {
            Some(edge) => Reason::CutNeedsFirst { edge },
            None => Reason::Other(text.to_string()),
        }
    }
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Reason::CutNeedsFirst { edge } => write!(f, "{CUT_NEEDS_PREFIX}{edge}{CUT_NEEDS_SUFFIX}"),
            Reason::Other(text) => f.write_str(text),
            fixed => f.write_str(Reason::FIXED.iter().find(|(r, _)| r == fixed).map_or("", |(_, t)| t)),
        }
    }
}

impl Serialize for Reason {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Reason {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Reason, D::Error> {
        Ok(Reason::parse(&String::deserialize(d)?))
    }
}

/// Per-stage counts of a schedule, serialised under `stats` with its keys in sorted order
/// (the field order below). Every field is optional: the planner, the baselines and
/// recovery each fill their own, and a schedule read from another tool may have none.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Stats {
    /// Steps where the contour order fell back to Algorithm 2 alone (planner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub algorithm2_fallbacks: Option<usize>,
    /// Arcs of the collision graph (planner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arcs: Option<usize>,
    /// Arcs left after peeling (planner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arcs_after_peeling: Option<usize>,
    /// Arcs left after pruning (planner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arcs_after_pruning: Option<usize>,
    /// Height band of the fixed-order baseline, mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub band_mm: Option<f64>,
    /// Which baseline wrote the schedule.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline: Option<String>,
    /// The cut the traversal could not cross (planner, `stuck`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub blocking_cut: Option<Vec<EdgeId>>,
    /// `exact` or `sampled-N` (planner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub collision_method: Option<String>,
    /// The constraint choice planned with (planner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub constraints: Option<String>,
    /// Contour iterations (planner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contour_iterations: Option<usize>,
    /// The cyclic core of R (planner, `infeasible`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cyclic_core: Option<Vec<EdgeId>>,
    /// Edges a baseline deferred once.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub deferred: Option<usize>,
    /// Edges of the mesh planned.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edges: Option<usize>,
    /// The contour field's name (planner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// Layer height of the WirePrint-style slicing, mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layer_mm: Option<f64>,
    /// Layers of the WirePrint-style slicing.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layers: Option<usize>,
    /// Peeling levels (planner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub levels: Option<usize>,
    /// Longest strand whose far end joins nothing yet, mm (planner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_cantilever_mm: Option<f64>,
    /// Steps placed by the minimum cut (planner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_cut_steps: Option<usize>,
    /// Edges a baseline found no free orientation for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub no_free_orientation: Option<usize>,
    /// Orientations in D.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub orientations: Option<usize>,
    /// Edges printed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub printed: Option<usize>,
    /// Every planning attempt of recovery, in order.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recovery: Option<Vec<Attempt>>,
    /// The set R left by peeling (planner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub remaining_r: Option<Vec<EdgeId>>,
    /// Zigzag segment length of the WirePrint-style slicing, mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub segment_mm: Option<f64>,
    /// Steps whose strand is longer than the profile's `max_strand_mm` (planner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strands_over_max_strand: Option<Vec<usize>>,
    /// Orientation changes inside a strip (planner, long strip rule; each one lifts the
    /// nozzle and turns the platform).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strip_pose_breaks: Option<usize>,
    /// Strips that ended because every printable next edge needed another orientation
    /// (planner, long strip rule).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strip_pose_ends: Option<usize>,
    /// Runs of steps moved after the orientations were chosen to go on from, or into,
    /// another run, each saving starts (planner, long strip rule).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strip_joins: Option<usize>,
    /// The strip rule planned with (planner, long rule): `long (…)` naming the way of long
    /// strips kept, or `paper (…)` when none was complete within the rotation budget;
    /// absent with `--strips paper`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strip_rule: Option<String>,
    /// Strips.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strips: Option<usize>,
    /// Per-stage wall times (planner, with `--timings`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timings_ms: Option<Timings>,
    /// Sum of angles between consecutive orientations, degrees.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub total_rotation_deg: Option<f64>,
    /// Edges not printed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unprinted: Option<usize>,
    /// Edges a baseline found unsupported.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unsupported: Option<usize>,
    /// Keys this crate does not write, kept as read from another tool's file.
    #[serde(flatten)]
    pub other: Map<String, Value>,
}

/// Per-stage wall times of the planner, milliseconds (keys sorted).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)] // one per stage, named as in `plan`
pub struct Timings {
    pub collide: f64,
    pub order: f64,
    pub orient: f64,
    pub peel: f64,
    pub plan_total: f64,
    pub prune: f64,
}

/// Serialises `value` through a JSON value, so its maps come out with sorted keys like
/// every other part of the document (the struct's field order does not show).
fn sorted<T: Serialize, S: Serializer>(value: &T, s: S) -> Result<S::Ok, S::Error> {
    serde_json::to_value(value).map_err(serde::ser::Error::custom)?.serialize(s)
}

/// A print schedule as `schema/schedule.v1.json` defines it.
///
/// The provenance fields after `stats` are serialised in sorted order, then any field
/// this crate does not know, kept as read in `extra`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "ScheduleDoc")]
pub struct Schedule {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// Always `mm`.
    pub units: String,
    /// Outcome.
    pub status: Status,
    /// The whole profile used.
    pub printer: Printer,
    /// Vertex positions, printing frame, mm, platform at z = 0.
    pub vertices: Vec<[f64; 3]>,
    /// Edges as vertex index pairs.
    pub edges: Vec<[usize; 2]>,
    /// Polygon faces, when the input had faces.
    #[serde(default)]
    pub faces: Vec<Vec<usize>>,
    /// The print order.
    pub steps: Vec<Step>,
    /// Edges not printed, with the reason.
    #[serde(default)]
    pub unprinted: Vec<Unprinted>,
    /// Per-stage counts (and timings with `--timings`).
    pub stats: Stats,
    /// The stiffness of every partial print (`--stiffness report|order`); absent with
    /// `--stiffness off`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<StiffnessReport>,
    /// Peeling level of every edge (`None` in R or inactive), planner only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peel_levels: Option<Vec<Option<usize>>>,
    /// How the model was placed into the printing frame.
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "sorted_option")]
    pub placement: Option<Placement>,
    /// What mesh preparation did, when a step ran.
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "sorted_option")]
    pub prep: Option<PrepReport>,
    /// The input file's name.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// Vertices recovery added by splitting edges.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub split_vertices: Option<Vec<usize>>,
    /// Per step: [cantilever span mm, angle to gravity deg], planner only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_physics: Option<Vec<[f64; 2]>>,
    /// What reading, placement and preparation reported.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warnings: Option<Vec<Warning>>,
    /// Fields this crate does not write, kept as read from another tool's file (and the
    /// crate's own fields when they do not have its shape).
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

fn sorted_option<T: Serialize, S: Serializer>(value: &Option<T>, s: S) -> Result<S::Ok, S::Error> {
    match value {
        Some(v) => sorted(v, s),
        None => s.serialize_none(),
    }
}

/// A schedule document as read: the fixed fields, then everything else as JSON. Reading
/// stays lenient: a provenance field or `stats` of another shape is kept in `extra` (or
/// `stats.other`) rather than refused.
#[derive(Deserialize)]
struct ScheduleDoc {
    format: String,
    version: u32,
    units: String,
    status: Status,
    printer: Printer,
    vertices: Vec<[f64; 3]>,
    edges: Vec<[usize; 2]>,
    #[serde(default)]
    faces: Vec<Vec<usize>>,
    steps: Vec<Step>,
    #[serde(default)]
    unprinted: Vec<Unprinted>,
    #[serde(default)]
    stats: Map<String, Value>,
    #[serde(default)]
    stiffness: Option<StiffnessReport>,
    #[serde(flatten)]
    extra: Map<String, Value>,
}

impl From<ScheduleDoc> for Schedule {
    fn from(d: ScheduleDoc) -> Schedule {
        let mut extra = d.extra;
        fn take<T: serde::de::DeserializeOwned>(extra: &mut Map<String, Value>, key: &str) -> Option<T> {
            let v = extra.get(key)?;
            let typed = serde_json::from_value(v.clone()).ok()?;
            extra.remove(key);
            Some(typed)
        }
        let stats = serde_json::from_value(Value::Object(d.stats.clone())).unwrap_or_else(|_| Stats { other: d.stats, ..Stats::default() });
        Schedule {
            format: d.format,
            version: d.version,
            units: d.units,
            status: d.status,
            printer: d.printer,
            vertices: d.vertices,
            edges: d.edges,
            faces: d.faces,
            steps: d.steps,
            unprinted: d.unprinted,
            stats,
            stiffness: d.stiffness,
            peel_levels: take(&mut extra, "peel_levels"),
            placement: take(&mut extra, "placement"),
            prep: take(&mut extra, "prep"),
            source: take(&mut extra, "source"),
            split_vertices: take(&mut extra, "split_vertices"),
            step_physics: take(&mut extra, "step_physics"),
            warnings: take(&mut extra, "warnings"),
            extra,
        }
    }
}

/// The material and section of the stiffness analysis, in N and mm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StiffnessMaterial {
    /// Young's modulus E, MPa (N/mm²).
    pub youngs_modulus_mpa: f64,
    /// Shear modulus G, MPa.
    pub shear_modulus_mpa: f64,
    /// Weight per volume ρg, N/mm³.
    pub weight_n_mm3: f64,
    /// Diameter d of the circular section, mm.
    pub diameter_mm: f64,
}

/// The stiffness figures of one step (issue 16's Definitions).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepStiffness {
    /// Largest nodal translation of S_k under its self-weight, gravity tilted by the step's
    /// platform pose, mm.
    pub max_deflection_mm: f64,
    /// Translation of `from` under 1 N along −orientation in S_{k−1}, when the step starts
    /// a strand anew; null otherwise.
    pub start_compliance_mm_per_n: Option<f64>,
    /// Translation of `to` under 1 N along −orientation in S_{k−1}, when `to` is already
    /// printed (or on the platform); null otherwise.
    pub end_compliance_mm_per_n: Option<f64>,
}

/// The schedule's `stiffness` object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StiffnessReport {
    /// What the strands are made of.
    pub material: StiffnessMaterial,
    /// One entry per step, in step order.
    pub per_step: Vec<StepStiffness>,
    /// The largest `max_deflection_mm` of all steps, mm.
    pub max_deflection_mm: f64,
    /// The 95th percentile (nearest rank) of every non-null start and end compliance,
    /// mm/N; null when there is none.
    pub p95_touch_compliance_mm_per_n: Option<f64>,
    /// The step with the largest touch compliance (start or end), the first of equals; null
    /// when there is none.
    pub worst_step: Option<usize>,
}

/// Why a schedule document was refused.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
#[allow(missing_docs)] // variant fields are described by the messages
pub enum ScheduleError {
    /// Not JSON, or not of the contract's shape.
    #[error("not a schedule: {0}")]
    Json(#[source] std::sync::Arc<serde_json::Error>),
    /// `format` or `version` is not this contract's.
    #[error("not a wireplan-schedule version {VERSION} document (format {format:?}, version {version})")]
    WrongFormat { format: String, version: u64 },
    /// An index points past the end of its array.
    #[error("{what} {index} refers to {target} {value}, but there are only {count}")]
    OutOfRange { what: &'static str, index: usize, target: &'static str, value: usize, count: usize },
    /// A coordinate or orientation is not a finite number.
    #[error("{what} {index} has a non-finite number")]
    NonFinite { what: &'static str, index: usize },
}

/// Equal when of the same kind with the same message (`serde_json`'s error has no
/// equality of its own).
impl PartialEq for ScheduleError {
    fn eq(&self, other: &ScheduleError) -> bool {
        use ScheduleError::*;
        match (self, other) {
            (Json(a), Json(b)) => a.to_string() == b.to_string(),
            (WrongFormat { .. }, WrongFormat { .. }) | (OutOfRange { .. }, OutOfRange { .. }) | (NonFinite { .. }, NonFinite { .. }) => self.to_string() == other.to_string(),
            _ => false,
        }
    }
}

impl ScheduleError {
    fn json(e: serde_json::Error) -> ScheduleError {
        ScheduleError::Json(std::sync::Arc::new(e))
    }
}

impl Schedule {
    /// An empty schedule for a mesh, to be filled by the planner or a baseline.
    pub fn new(status: Status, printer: Printer, vertices: Vec<[f64; 3]>, edges: Vec<[usize; 2]>, faces: Vec<Vec<usize>>) -> Schedule {
        Schedule {
            format: FORMAT.to_string(),
            version: VERSION,
            units: "mm".to_string(),
            status,
            printer,
            vertices,
            edges,
            faces,
            steps: Vec::new(),
            unprinted: Vec::new(),
            stats: Stats::default(),
            stiffness: None,
            peel_levels: None,
            placement: None,
            prep: None,
            source: None,
            split_vertices: None,
            step_physics: None,
            warnings: None,
            extra: Map::new(),
        }
    }

    /// Parses a schedule and checks that every index is in range. Geometry and order are
    /// judged by `check`, not here.
    ///
    /// # Errors
    /// Bad JSON, wrong format or version, out-of-range indices, non-finite numbers.
    pub fn from_json(text: &str) -> Result<Schedule, ScheduleError> {
        let head: Value = serde_json::from_str(text).map_err(ScheduleError::json)?;
        let format = head.get("format").and_then(Value::as_str).unwrap_or("").to_string();
        // Read as u64: a version past u32 must not wrap around to one this crate knows.
        let version = head.get("version").and_then(Value::as_u64).unwrap_or(0);
        if format != FORMAT || version != u64::from(VERSION) {
            return Err(ScheduleError::WrongFormat { format, version });
        }
        let s: Schedule = serde_json::from_value(head).map_err(ScheduleError::json)?;
        s.validate()?;
        Ok(s)
    }

    /// Index and finiteness checks.
    ///
    /// # Errors
    /// The first problem found.
    pub fn validate(&self) -> Result<(), ScheduleError> {
        let nv = self.vertices.len();
        let ne = self.edges.len();
        for (i, v) in self.vertices.iter().enumerate() {
            if !v.iter().all(|c| c.is_finite()) {
                return Err(ScheduleError::NonFinite { what: "vertex", index: i });
            }
        }
        for (i, e) in self.edges.iter().enumerate() {
            for &v in e {
                if v >= nv {
                    return Err(ScheduleError::OutOfRange { what: "edge", index: i, target: "vertex", value: v, count: nv });
                }
            }
        }
        for (i, f) in self.faces.iter().enumerate() {
            for &v in f {
                if v >= nv {
                    return Err(ScheduleError::OutOfRange { what: "face", index: i, target: "vertex", value: v, count: nv });
                }
            }
        }
        for (i, s) in self.steps.iter().enumerate() {
            if s.edge >= ne {
                return Err(ScheduleError::OutOfRange { what: "step", index: i, target: "edge", value: s.edge, count: ne });
            }
            for v in [s.from, s.to] {
                if v >= nv {
                    return Err(ScheduleError::OutOfRange { what: "step", index: i, target: "vertex", value: v, count: nv });
                }
            }
            if !s.orientation.iter().all(|c| c.is_finite()) {
                return Err(ScheduleError::NonFinite { what: "step orientation", index: i });
            }
        }
        for (i, u) in self.unprinted.iter().enumerate() {
            if u.edge >= ne {
                return Err(ScheduleError::OutOfRange { what: "unprinted entry", index: i, target: "edge", value: u.edge, count: ne });
            }
        }
        Ok(())
    }

    /// The schedule as pretty JSON with a trailing newline. Byte-stable: field order is
    /// fixed and maps are sorted.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("a schedule always serialises");
        s.push('\n');
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_read_back_and_group_at_the_colon() {
        for (r, _) in Reason::FIXED {
            assert_eq!(Reason::parse(&r.to_string()), r);
        }
        let needs = Reason::CutNeedsFirst { edge: 12 };
        assert_eq!(Reason::parse(&needs.to_string()), needs);
        assert_eq!(needs.group(), "on the blocking cut");
        assert_eq!(Reason::CutNoOrientation.group(), "on the blocking cut");
        assert_eq!(Reason::parse("behind cut"), Reason::Other("behind cut".into()));
    }

    #[test]
    fn foreign_fields_of_another_shape_stay_in_extra() {
        let s = Schedule::new(Status::Complete, Printer::default(), vec![[0.0; 3], [1.0, 0.0, 0.0]], vec![[0, 1]], vec![]);
        let mut v: Value = serde_json::from_str(&s.to_json()).unwrap();
        v["placement"] = Value::String("on the left".into());
        v["tool"] = Value::String("other".into());
        v["stats"] = serde_json::json!({ "edges": "many", "mine": 1 });
        let r = Schedule::from_json(&v.to_string()).unwrap();
        assert_eq!(r.placement, None);
        assert_eq!(r.extra["placement"], "on the left");
        assert_eq!(r.extra["tool"], "other");
        assert_eq!(r.stats.edges, None);
        assert_eq!(r.stats.other["mine"], 1);
    }

    #[test]
    fn json_round_trip_and_refusals() {
        let mut s = Schedule::new(Status::Complete, Printer::default(), vec![[0.0; 3], [1.0, 0.0, 0.0]], vec![[0, 1]], vec![]);
        s.steps.push(Step { edge: 0, from: 0, to: 1, orientation: [0.0, 0.0, 1.0], strip: 0, platform: PlatformAngles::default() });
        s.source = Some("x.obj".into());
        s.stats.edges = Some(1);
        s.unprinted.push(Unprinted { edge: 0, reason: Reason::CutNeedsFirst { edge: 7 } });
        let text = s.to_json();
        assert_eq!(Schedule::from_json(&text).unwrap(), s);
        assert!(matches!(Schedule::from_json(&text.replace("\"version\": 1", "\"version\": 2")), Err(ScheduleError::WrongFormat { .. })));
        let bad = text.replacen("\"edge\": 0", "\"edge\": 5", 1);
        assert!(matches!(Schedule::from_json(&bad), Err(ScheduleError::OutOfRange { what: "step", .. })));
        assert!(matches!(Schedule::from_json("{"), Err(ScheduleError::Json(_))));
    }
}
