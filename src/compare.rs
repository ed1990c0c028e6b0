//! Assembles the comparison table of `wireplan compare`: wireplan's plan (and the same with
//! the paper's strips), the breadth-first,
//! ascending-height and fixed-order baselines, WirePrint-style slicing for a vertical
//! nozzle, and optionally real WirePrint G-code read by `io::gcode_read`, each judged by
//! `check` where it is a schedule and measured by `depict` against the same surface. Also
//! formats the table as text and CSV. Reads and writes no files and runs no slicer.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::baseline::{self, wireprint};
use crate::check::check_schedule;
use crate::collide::{collide, CollideError, CollideOptions, GraphCache};
use crate::depict::{self, DepictOptions, Depiction};
use crate::io::gcode_read::GcodeWires;
use crate::mesh::WireMesh;
use crate::plan::{plan, PlanOptions};
use crate::printer::Printer;
use crate::schedule::Schedule;

/// How the WirePrint-style layer height is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WireprintLayer {
    /// This many millimetres (segments as long as a layer).
    Fixed(f64),
    /// The height whose wireframe has about as much wire as wireplan's plan
    /// ([`wireprint::matching_length`]), so that depiction is compared at equal material.
    MatchWireplan,
}

/// Options for [`compare`].
#[derive(Debug, Clone)]
pub struct CompareOptions<'a> {
    /// WirePrint-style layer height.
    pub wireprint_layer: WireprintLayer,
    /// Band height of the fixed-order baseline (`None`: its default).
    pub fixed_band_mm: Option<f64>,
    /// Samples for the depiction measures.
    pub depict: DepictOptions,
    /// Options of wireplan's planner.
    pub plan: PlanOptions,
    /// Where the collision graphs (the mesh's and the WirePrint-style wireframe's) are read
    /// from and kept ([`crate::collide::GraphCache`]).
    pub graph_cache: Option<&'a GraphCache>,
}

impl Default for CompareOptions<'_> {
    fn default() -> Self {
        CompareOptions { wireprint_layer: WireprintLayer::MatchWireplan, fixed_band_mm: None, depict: DepictOptions::default(), plan: PlanOptions::default(), graph_cache: None }
    }
}

/// Why the comparison was not made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CompareError {
    /// A collision graph could not be built.
    #[error("collision graph: {0}")]
    Collide(#[from] CollideError),
    /// The WirePrint-style wireframe could not be built.
    #[error("wireprint-style slicing: {0}")]
    Wireprint(#[from] wireprint::WireprintError),
    /// Recovery after an incomplete plan failed.
    #[error("recovery: {0}")]
    Recover(#[source] crate::recover::RecoverError),
}

/// `check`'s verdict on a row's schedule.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckSummary {
    /// No violation.
    pub valid: bool,
    /// Valid and every edge printed.
    pub complete: bool,
    /// Number of violations.
    pub violations: usize,
}

/// One line of the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// `wireplan`, `paper`, `paper-strips`, `bfs`, `height`, `fixed`, `wireprint-style` or
    /// `cura-wireprint`.
    pub method: String,
    /// What the method is, for a person.
    pub description: String,
    /// Edges in the structure the method prints (its own for the WirePrint rows).
    pub edges: usize,
    /// Edges printed (strands, for G-code).
    pub printed: usize,
    /// Edges left unprinted; `None` for G-code (nothing to compare against).
    pub unprinted: Option<usize>,
    /// Unprinted edges by reason group ([`crate::schedule::Reason::group`]).
    pub unprinted_reasons: BTreeMap<String, usize>,
    /// `check`'s verdict; `None` for G-code (a 3-axis program, not a schedule).
    pub check: Option<CheckSummary>,
    /// Strips (runs of strands joined end to start).
    pub strips: usize,
    /// Sum of angles between consecutive orientations, degrees; `None` for G-code.
    pub total_rotation_deg: Option<f64>,
    /// Depiction measures of the printed strands against the input surface.
    pub depiction: Depiction,
    /// Filament fed according to the G-code's E axis (skirt included), mm; `None` for
    /// schedules (their material is the wire length in `depiction`).
    pub gcode_filament_mm: Option<f64>,
    /// Estimated print time, seconds: schedules with their safe moves between strands
    /// ([`crate::motion`], at the profile's feeds, rotary feed and dwell; where no safe
    /// motion exists, [`depict::estimate_time_s`]'s plain lift and travel); G-code from its
    /// own feeds and dwells.
    pub time_s: f64,
    /// p95 of the schedule's touch compliances (issue 16: `stiffness::analyse` with the
    /// profile's material), mm/N; `None` for G-code, or when the analysis has no touch or
    /// fails.
    pub p95_touch_compliance_mm_per_n: Option<f64>,
    /// The schedule, for schedule rows.
    #[serde(skip)]
    pub schedule: Option<Schedule>,
}

/// The whole comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Edges of the input mesh.
    pub edges: usize,
    /// Faces of the input mesh.
    pub faces: usize,
    /// Orientations in D.
    pub orientations: usize,
    /// The WirePrint-style layer height used, mm.
    pub wireprint_layer_mm: f64,
    /// How it was chosen.
    pub wireprint_layer_rule: String,
    /// The rows, wireplan first.
    pub rows: Vec<Row>,
}

impl Comparison {
    /// The row of a method.
    pub fn row(&self, method: &str) -> Option<&Row> {
        self.rows.iter().find(|r| r.method == method)
    }
}

/// A schedule's print time with the G-code's own moves, or the plain estimate where its
/// motion cannot be planned.
fn schedule_time_s(s: &Schedule, wires: &[[glam::DVec3; 2]]) -> f64 {
    match crate::motion::plan_motion(s) {
        Ok(m) => crate::motion::totals(s, &m).total_s(),
        Err(_) => depict::estimate_time_s(wires, &s.printer.gcode),
    }
}

/// Compares wireplan with the baselines on `mesh` (placed) for `printer`, adding a row
/// for `cura` (real WirePrint G-code of the same placed mesh) when given.
///
/// # Errors
/// A collision graph that could not be built, or a WirePrint-style slicing that failed
/// (for example a mesh without faces).
pub fn compare(mesh: &WireMesh, printer: &Printer, cura: Option<&GcodeWires>, opts: &CompareOptions<'_>) -> Result<Comparison, CompareError> {
    let dirs = printer.orientations();
    let copts = CollideOptions { cache: opts.graph_cache, ..CollideOptions::default() };
    let graph = collide(mesh, printer, &dirs, &copts)?;
    let surface: Vec<glam::DVec3> = mesh.vertices().to_vec();
    let faces = mesh.faces();
    let row = |method: &str, description: &str, s: Schedule| -> Row {
        let report = check_schedule(&s);
        let wires = depict::schedule_wires(&s);
        let mut unprinted_reasons = BTreeMap::new();
        for u in &s.unprinted {
            *unprinted_reasons.entry(u.reason.group()).or_insert(0) += 1;
        }
        Row {
            method: method.to_string(),
            description: description.to_string(),
            edges: s.edges.len(),
            printed: s.steps.len(),
            unprinted: Some(s.edges.len().saturating_sub(report.printed)),
            unprinted_reasons,
            check: Some(CheckSummary { valid: report.valid, complete: report.complete, violations: report.violations.len() }),
            strips: report.strips,
            total_rotation_deg: Some(report.total_rotation_deg),
            depiction: depict::depict(&surface, faces, &wires, &opts.depict),
            gcode_filament_mm: None,
            time_s: schedule_time_s(&s, &wires),
            p95_touch_compliance_mm_per_n: crate::stiffness::analyse(&s, &crate::stiffness::material_from_profile(&s.printer)).ok().and_then(|r| r.p95_touch_compliance_mm_per_n),
            schedule: Some(s),
        }
    };
    let planned = plan(mesh, printer, &dirs, &graph, &opts.plan);
    let mut rows = Vec::new();
    if planned.status == crate::schedule::Status::Complete {
        rows.push(row("wireplan", "peeling, pruning, contour order (the paper), long strips across E0, E1, E2 (the default), min-rotation orientations", planned));
    } else {
        // The paper's method did not finish: wireplan recovers (alternative constraints,
        // edge splitting) on the mesh as placed, and the paper's row stays for reference.
        let place = crate::place::PlaceOptions { up: crate::place::UpAxis::PosZ, extra_rotation: glam::DMat3::IDENTITY, unit_mm: 1.0, height_mm: None };
        let rec = crate::recover::plan_recovering(mesh, &place, printer, &opts.plan, &crate::recover::RecoverOptions::default(), &CollideOptions::default())
            .map_err(|e| match e {
                crate::recover::RecoverError::Collide(c) => CompareError::from(c),
                other => CompareError::Recover(other),
            })?;
        rows.push(row("wireplan", "the paper's method, then recovery: alternative constraints and edge splitting", rec.schedule));
        rows.push(row("paper", "peeling, pruning, contour order, min-rotation orientations (no recovery)", planned));
    }
    // The same planner with the paper's strips (section 5.3), to compare with the long
    // strips of the row above; without recovery, as the paper's method.
    if opts.plan.strips != crate::plan::StripRule::Paper {
        let paper_strips = plan(mesh, printer, &dirs, &graph, &PlanOptions { strips: crate::plan::StripRule::Paper, ..opts.plan.clone() });
        rows.push(row("paper-strips", "wireplan's plan with the paper's strips: inside each of E0, E1, E2 (no recovery)", paper_strips));
    }
    rows.push(row("bfs", "breadth-first order from the platform, best free orientation per edge (Fig. 4 top)", baseline::bfs::bfs(mesh, printer, &dirs, &graph)));
    rows.push(row("height", "ascending-height order, best free orientation per edge (Fig. 4 bottom)", baseline::height::height(mesh, printer, &dirs, &graph)));
    rows.push(row("fixed", "On-the-Fly-Print-style fixed order: per height band, rising sticks then rings", baseline::fixed::fixed(mesh, printer, &dirs, &graph, opts.fixed_band_mm)));

    let wire_target = rows[0].depiction.wire_length_mm;
    let tol = printer.platform_tolerance_mm;
    let bridge_mm = printer.gcode.max_strand_mm;
    let with_layer = |mm: f64| wireprint::WireprintOptions { bridge_mm, ..wireprint::WireprintOptions::with_layer(mm) };
    let (wf, rule) = match opts.wireprint_layer {
        WireprintLayer::Fixed(mm) => (wireprint::wireframe(mesh, tol, &with_layer(mm))?, "given".to_string()),
        WireprintLayer::MatchWireplan if wire_target > 0.0 => (
            wireprint::matching_length(mesh, tol, wire_target, 0.5, 80.0, bridge_mm)?,
            format!("bisection to wireplan's wire length ({wire_target:.0} mm)"),
        ),
        WireprintLayer::MatchWireplan => (wireprint::wireframe(mesh, tol, &with_layer(5.0))?, "5 mm (wireplan printed nothing to match)".to_string()),
    };
    let vertical = wireprint::vertical_printer(printer);
    let vdirs = vertical.orientations();
    let vgraph = collide(&wf.mesh, &vertical, &vdirs, &copts)?;
    let layer = wf.options.layer_mm;
    // Its own vertices and edges; depicted against the input surface like every row.
    rows.push(row(
        "wireprint-style",
        &format!("horizontal slices every {layer:.2} mm with zigzags, vertical nozzle only (Fig. 12)"),
        wireprint::schedule(&wf, &vertical, &vdirs, &vgraph),
    ));

    if let Some(g) = cura {
        let model = g.model_segments();
        rows.push(Row {
            method: "cura-wireprint".to_string(),
            description: format!("CuraEngine WirePrint G-code: extruding moves as strands ({} before the first layer, Cura's skirt, not measured)", g.preamble),
            edges: model.len(),
            printed: model.len(),
            unprinted: None,
            unprinted_reasons: BTreeMap::new(),
            check: None,
            strips: (0..model.len()).filter(|&i| i == 0 || model[i][0] != model[i - 1][1]).count(),
            total_rotation_deg: None,
            depiction: depict::depict(&surface, faces, model, &opts.depict),
            gcode_filament_mm: Some(g.filament_mm),
            time_s: g.time_s,
            p95_touch_compliance_mm_per_n: None,
            schedule: None,
        });
    }
    Ok(Comparison {
        edges: mesh.edges().len(),
        faces: faces.len(),
        orientations: dirs.len(),
        wireprint_layer_mm: layer,
        wireprint_layer_rule: rule,
        rows,
    })
}

/// The `wireplan compare --json` document: the comparison with the input's name, the
/// WirePrint-style wireframe itself (vertices, edges and steps, printing frame) for tools
/// that show it beside the plan (the Blender add-on), and the WirePrint G-code's wires
/// when a row was made from one. Serialised with every map's keys sorted.
#[derive(Debug, Clone, Copy)]
pub struct Document<'a> {
    /// The comparison.
    pub comparison: &'a Comparison,
    /// The input's name, written as `file`.
    pub file: &'a str,
    /// The G-code of the `cura-wireprint` row, written as `wireprint_gcode`.
    pub cura: Option<&'a GcodeWires>,
}

impl Serialize for Document<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::Error;
        let mut v = serde_json::to_value(self.comparison).map_err(S::Error::custom)?;
        v["file"] = self.file.into();
        if let Some(w) = self.comparison.row("wireprint-style").and_then(|r| r.schedule.as_ref()) {
            v["wireprint_wireframe"] = serde_json::json!({ "vertices": w.vertices, "edges": w.edges, "steps": w.steps });
        }
        if let Some(g) = self.cura {
            v["wireprint_gcode"] = serde_json::to_value(g).map_err(S::Error::custom)?;
        }
        v.serialize(s)
    }
}

impl Document<'_> {
    /// The document as pretty JSON (no trailing newline).
    ///
    /// # Errors
    /// None in practice: every map of the comparison has string keys.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        serde_json::to_string_pretty(self)
    }
}

fn opt(x: Option<f64>, prec: usize) -> String {
    x.map_or_else(|| "-".to_string(), |v| format!("{v:.prec$}"))
}

fn check_text(r: &Row) -> String {
    match &r.check {
        None => "n/a".to_string(),
        Some(c) if c.valid => "valid".to_string(),
        Some(c) => format!("{} violations", c.violations),
    }
}

/// The comparison as an aligned text table with a legend.
pub fn table(c: &Comparison) -> String {
    let head = ["method", "edges", "printed", "unprinted", "check", "strips", "rotation°", "s→w mean", "s→w p95", "s→w max", "w→s mean", "w→s p95", "wire mm", "time min", "touch p95"];
    let mut lines: Vec<Vec<String>> = vec![head.iter().map(|s| s.to_string()).collect()];
    for r in &c.rows {
        let s = r.depiction.surface_to_wire;
        let w = r.depiction.wire_to_surface;
        lines.push(vec![
            r.method.clone(),
            r.edges.to_string(),
            r.printed.to_string(),
            r.unprinted.map_or_else(|| "-".to_string(), |u| u.to_string()),
            check_text(r),
            r.strips.to_string(),
            opt(r.total_rotation_deg, 0),
            opt(s.map(|d| d.mean_mm), 2),
            opt(s.map(|d| d.p95_mm), 2),
            opt(s.map(|d| d.max_mm), 2),
            opt(w.map(|d| d.mean_mm), 2),
            opt(w.map(|d| d.p95_mm), 2),
            format!("{:.0}", r.depiction.wire_length_mm),
            format!("{:.1}", r.time_s / 60.0),
            opt(r.p95_touch_compliance_mm_per_n, 3),
        ]);
    }
    let widths: Vec<usize> = (0..head.len()).map(|k| lines.iter().map(|l| l[k].chars().count()).max().unwrap_or(0)).collect();
    let mut out = String::new();
    for l in &lines {
        let cells: Vec<String> = l.iter().zip(&widths).enumerate().map(|(k, (s, w))| if k == 0 { format!("{s:<w$}") } else { format!("{s:>w$}") }).collect();
        out.push_str(cells.join("  ").trim_end());
        out.push('\n');
    }
    out.push_str(&format!(
        "\ns→w: surface samples to the nearest printed strand, w→s: strand samples to the surface (mm).\ntouch p95: 95th percentile of the touch compliances (mm/N, issue 16).\nwireprint-style layer {:.2} mm ({}).\n",
        c.wireprint_layer_mm, c.wireprint_layer_rule
    ));
    for r in &c.rows {
        out.push_str(&format!("{}: {}\n", r.method, r.description));
    }
    out
}

/// The comparison as CSV, one row per method, with a header line.
pub fn csv(c: &Comparison) -> String {
    let mut out = String::from("method,edges,printed,unprinted,check_valid,violations,strips,total_rotation_deg,surface_to_wire_mean_mm,surface_to_wire_p95_mm,surface_to_wire_max_mm,wire_to_surface_mean_mm,wire_to_surface_p95_mm,wire_to_surface_max_mm,wire_length_mm,gcode_filament_mm,time_s,p95_touch_compliance_mm_per_n\n");
    let f = |x: Option<f64>| x.map_or_else(String::new, |v| format!("{v:.4}"));
    for r in &c.rows {
        let s = r.depiction.surface_to_wire;
        let w = r.depiction.wire_to_surface;
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.3},{},{:.1},{}\n",
            r.method,
            r.edges,
            r.printed,
            r.unprinted.map_or_else(String::new, |u| u.to_string()),
            r.check.as_ref().map_or_else(String::new, |c| c.valid.to_string()),
            r.check.as_ref().map_or_else(String::new, |c| c.violations.to_string()),
            r.strips,
            f(r.total_rotation_deg),
            f(s.map(|d| d.mean_mm)),
            f(s.map(|d| d.p95_mm)),
            f(s.map(|d| d.max_mm)),
            f(w.map(|d| d.mean_mm)),
            f(w.map(|d| d.p95_mm)),
            f(w.map(|d| d.max_mm)),
            r.depiction.wire_length_mm,
            f(r.gcode_filament_mm),
            r.time_s,
            f(r.p95_touch_compliance_mm_per_n)
        ));
    }
    out
}
