//! The planner's output type, `Schedule`, and its JSON contract (design.md,
//! `schema/schedule.v1.json`). Holds and validates data; plans and checks nothing.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::printer::Printer;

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
    /// Reason, for a person (for example `cyclic collision set R` or `behind cut`).
    pub reason: String,
}

/// A print schedule as the contract in design.md defines it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// Per-stage counts (and timings with `--timings`); keys sorted.
    #[serde(default)]
    pub stats: Map<String, Value>,
    /// The stiffness of every partial print (`--stiffness report|order`); absent with
    /// `--stiffness off`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<StiffnessReport>,
    /// Extra fields (placement, source file, warnings, split vertices), kept as read.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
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
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
#[allow(missing_docs)] // variant fields are described by the messages
pub enum ScheduleError {
    /// Not JSON, or not of the contract's shape.
    #[error("not a schedule: {0}")]
    Json(String),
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
            stats: Map::new(),
            stiffness: None,
            extra: Map::new(),
        }
    }

    /// Parses a schedule and checks that every index is in range. Geometry and order are
    /// judged by `check`, not here.
    ///
    /// # Errors
    /// Bad JSON, wrong format or version, out-of-range indices, non-finite numbers.
    pub fn from_json(text: &str) -> Result<Schedule, ScheduleError> {
        let head: Value = serde_json::from_str(text).map_err(|e| ScheduleError::Json(e.to_string()))?;
        let format = head.get("format").and_then(Value::as_str).unwrap_or("").to_string();
        // Read as u64: a version past u32 must not wrap around to one this crate knows.
        let version = head.get("version").and_then(Value::as_u64).unwrap_or(0);
        if format != FORMAT || version != u64::from(VERSION) {
            return Err(ScheduleError::WrongFormat { format, version });
        }
        let s: Schedule = serde_json::from_value(head).map_err(|e| ScheduleError::Json(e.to_string()))?;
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
    fn json_round_trip_and_refusals() {
        let mut s = Schedule::new(Status::Complete, Printer::default(), vec![[0.0; 3], [1.0, 0.0, 0.0]], vec![[0, 1]], vec![]);
        s.steps.push(Step { edge: 0, from: 0, to: 1, orientation: [0.0, 0.0, 1.0], strip: 0, platform: PlatformAngles::default() });
        s.extra.insert("source".into(), Value::String("x.obj".into()));
        let text = s.to_json();
        assert_eq!(Schedule::from_json(&text).unwrap(), s);
        assert!(matches!(Schedule::from_json(&text.replace("\"version\": 1", "\"version\": 2")), Err(ScheduleError::WrongFormat { .. })));
        let bad = text.replacen("\"edge\": 0", "\"edge\": 5", 1);
        assert!(matches!(Schedule::from_json(&bad), Err(ScheduleError::OutOfRange { what: "step", .. })));
        assert!(matches!(Schedule::from_json("{"), Err(ScheduleError::Json(_))));
    }
}
