//! What the fuzz targets share: small read limits (so every execution stays fast), the
//! stages run after a successful read, the invariants checked on their results, and the
//! packaging of raw XML and JSON into 3MF zips.

use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};

use wireplan::io::{self, ReadLimits};
use wireplan::pipeline::{self, Input, LoadError, LoadOptions};
use wireplan::output::render::{self, View};
use wireplan::{check_schedule, Printer, Schedule, Status, ViolationKind, WireMesh};

/// Limits well below the defaults: a 4 KiB input cannot reach them honestly, and a
/// hostile one cannot make an execution slow.
pub fn limits() -> ReadLimits {
    ReadLimits { max_file_bytes: 1 << 20, max_entry_bytes: 16 << 20, max_vertices: 100_000, max_edges: 300_000, ..ReadLimits::default() }
}

/// A path in a directory that does not exist: glTF buffer URIs resolve against it and so
/// never read the machine's files.
fn path(name: &str) -> PathBuf {
    Path::new("/nonexistent-wireplan-fuzz").join(name)
}

/// Meshes with at most this many edges are also planned and checked.
const PLAN_EDGES: usize = 6;

/// Reads `data` as the mesh file `name` through the CLI's pipeline (validation,
/// placement at 40 mm, or in the file's units when the model is flat); on success checks
/// the mesh invariants before and after placement, and plans and checks tiny meshes.
pub fn mesh(data: &[u8], name: &str) {
    let path = path(name);
    let input = || Input::Bytes { bytes: data, path: &path };
    let opts = LoadOptions { limits: limits(), height_mm: Some(40.0), ..LoadOptions::default() };
    let loaded = match pipeline::load(input(), &opts) {
        Err(LoadError::Place { .. }) => pipeline::load(input(), &LoadOptions { height_mm: None, ..opts }),
        other => other,
    };
    let Ok(l) = loaded else { return };
    mesh_invariants(&l.unplaced);
    let placed = l.mesh;
    mesh_invariants(&placed);
    if placed.edges().len() <= PLAN_EDGES && placed.vertices().iter().all(|v| v.is_finite()) {
        let printer = Printer::default();
        let dirs = printer.orientations();
        let Ok(graph) = wireplan::collide::collide(&placed, &printer, &dirs, &Default::default()) else { return };
        let s = wireplan::plan::plan(&placed, &printer, &dirs, &graph, &Default::default());
        let report = check_schedule(&s);
        assert!(!report.violations.iter().any(|v| v.kind == ViolationKind::InvalidSchedule), "the planner wrote an invalid schedule: {:?}", report.violations);
        if s.status == Status::Complete {
            assert!(report.valid, "a complete plan fails check: {:?}", report.violations);
        }
    }
}

fn mesh_invariants(m: &WireMesh) {
    let nv = m.vertices().len();
    let edges = m.edges();
    assert!(!edges.is_empty(), "a mesh without edges was accepted");
    for w in edges.windows(2) {
        assert!(w[0] < w[1], "edges not sorted and unique");
    }
    for &[a, b] in edges {
        assert!(a < b && b < nv, "edge [{a}, {b}] of {nv} vertices");
    }
    for (f, face) in m.faces().iter().enumerate() {
        assert!(face.len() >= 3, "face {f} has {} vertices", face.len());
        assert_eq!(m.face_edges(f).len(), face.len());
    }
    let _ = (m.components(), m.boundary_edges(), m.non_manifold_edges(), m.free_edges(), m.face_arity(), m.bbox());
}

/// Reads `data` as a schedule (JSON or annotated 3MF) and exercises what it accepts.
pub fn schedule(data: &[u8]) {
    let Ok(s) = io::read_schedule_bytes(data, &path("fuzz.plan"), &limits()) else { return };
    exercise_schedule(&s);
}

/// Everything that takes a schedule, on `s`: `check`, G-code, pictures, both 3MF writers;
/// the JSON and the annotated 3MF must read back to `s` itself.
pub fn exercise_schedule(s: &Schedule) {
    let report = check_schedule(s);
    if s.validate().is_ok() {
        assert!(!report.violations.iter().any(|v| v.kind == ViolationKind::InvalidSchedule), "{:?}", report.violations);
    }
    let _ = wireplan::output::gcode_text(s);
    let _ = wireplan::output::long_strands(s);
    let view = View { width: 32, height: 32, ..View::default() };
    let _ = render::render_svg(s, &view);
    let _ = render::render_png(s, &View { colouring: render::Colouring::Levels, ..view });
    let _ = render::render_html(s);
    let text = s.to_json();
    let back = Schedule::from_json(&text).unwrap_or_else(|e| panic!("a schedule's own JSON does not read back: {e}"));
    assert_eq!(&back, s, "the JSON round trip changed the schedule");
    let p = path("fuzz.plan.3mf");
    if let Ok(bytes) = wireplan::output::annotated_3mf_bytes(s) {
        let back = io::read_schedule_bytes(&bytes, &p, &limits()).unwrap_or_else(|e| panic!("wireplan's own annotated 3MF does not read back: {e}"));
        assert_eq!(&back, s, "the annotated 3MF round trip changed the schedule");
    }
    if let Ok(bytes) = wireplan::output::core_3mf_bytes(s) {
        if let Err(e) = io::read_mesh_bytes(&bytes, &path("fuzz.core.3mf"), &limits()) {
            panic!("wireplan's own core 3MF does not read back: {e}");
        }
    }
}

const CONTENT_TYPES: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types"><Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/><Default Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/><Default Extension="json" ContentType="application/json"/></Types>"#;
const RELS: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships"><Relationship Target="/3D/3dmodel.model" Id="rel0" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/></Relationships>"#;

fn zip(entries: &[(&str, &[u8])]) -> Vec<u8> {
    let mut w = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, bytes) in entries {
        if w.start_file(*name, opts).is_err() || w.write_all(bytes).is_err() {
            return Vec::new();
        }
    }
    w.finish().map(|c| c.into_inner()).unwrap_or_default()
}

/// A 3MF package holding `model` as its model part.
pub fn package_model(model: &[u8]) -> Vec<u8> {
    zip(&[("[Content_Types].xml", CONTENT_TYPES.as_bytes()), ("_rels/.rels", RELS.as_bytes()), ("3D/3dmodel.model", model)])
}

/// An annotated 3MF package: `model` as the model part and `schedule` as the embedded
/// schedule, with the relationship wireplan writes between them.
pub fn package_annotated(model: &[u8], schedule: &[u8]) -> Vec<u8> {
    let rels = format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships"><Relationship Target="/{}" Id="rel1" Type="{}"/></Relationships>"#,
        io::SCHEDULE_PART,
        io::SCHEDULE_REL
    );
    zip(&[
        ("[Content_Types].xml", CONTENT_TYPES.as_bytes()),
        ("_rels/.rels", RELS.as_bytes()),
        ("3D/3dmodel.model", model),
        ("3D/_rels/3dmodel.model.rels", rels.as_bytes()),
        (io::SCHEDULE_PART, schedule),
    ])
}

/// The plan the `simulate` target replays G-code against: the seed tetrahedron of
/// tests/data/seeds/ (its G-code, written by `wireplan gcode`, is the target's seed).
fn simulate_plan() -> &'static Schedule {
    static PLAN: std::sync::OnceLock<Schedule> = std::sync::OnceLock::new();
    PLAN.get_or_init(|| Schedule::from_json(include_str!("../../tests/data/seeds/tetra.plan.json")).expect("the seed plan reads"))
}

/// Replays `data` (as text, invalid UTF-8 replaced) as G-code against the seed plan: it
/// may be refused, never panic, and a report it gives must add up.
pub fn simulate(data: &[u8]) {
    let plan = simulate_plan();
    let text = String::from_utf8_lossy(data);
    let Ok(r) = wireplan::simulate::simulate_text(&text, plan) else { return };
    let k = r.by_kind;
    assert_eq!(k.extrude + k.turn + k.lift + k.approach + k.travel, r.moves);
    assert_eq!(r.extrusions, plan.steps.len());
    assert_eq!(k.extrude, r.extrusions);
    assert_eq!(r.collisions.len(), r.colliding_moves);
    assert!(r.platform_collisions <= r.colliding_moves && r.extrusion_starts <= r.extrusions);
    let c = r.colliding_by_kind;
    assert!(c.extrude <= k.extrude && c.turn <= k.turn && c.lift <= k.lift && c.approach <= k.approach && c.travel <= k.travel);
    for v in [r.print_time_s, r.dwell_s, r.lift_mm, r.travel_mm, r.rotation_deg] {
        assert!(v.is_finite() && v >= 0.0, "{v}");
    }
    assert!(r.collisions.windows(2).all(|w| w[0].line < w[1].line));
}
