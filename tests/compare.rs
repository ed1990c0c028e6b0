//! The comparison with baselines end to end: the acceptance figures on the shared meshes
//! (a baseline leaves edges unprinted where wireplan prints them all; the quad fandisk
//! depicts its surface better than WirePrint slicing at a similar wire length), real
//! CuraEngine 4.13 WirePrint G-code of generated STL files, and `wireplan compare`'s
//! table, JSON and CSV. CuraEngine and its `fdmprinter.def.json` are required unless
//! WIREPLAN_SKIP_CURA=1 (see `cura()`).

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{DMat3, DVec3};
use wireplan::compare::{compare, CompareOptions, Comparison, WireprintLayer};
use wireplan::depict::DepictOptions;
use wireplan::io::gcode_read::{read_gcode, GcodeWires};
use wireplan::{place, PlaceOptions, Printer, RawMesh, UpAxis, WireMesh};

fn mesh_path(name: &str) -> PathBuf {
    PathBuf::from(format!("{}/tests/data/meshes/{name}.obj", env!("CARGO_MANIFEST_DIR")))
}

fn placed(raw: RawMesh, up: UpAxis, height: Option<f64>) -> WireMesh {
    let (m, _) = WireMesh::try_new(raw).unwrap();
    let opts = PlaceOptions { up, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: height };
    place(&m, &opts).unwrap().0
}

fn shared(name: &str) -> WireMesh {
    let (raw, _) = wireplan::io::read_mesh(&mesh_path(name), &Default::default()).unwrap();
    placed(raw, UpAxis::PosY, Some(80.0))
}

fn options() -> CompareOptions<'static> {
    CompareOptions { depict: DepictOptions { surface_samples: 4000, wire_samples: 4000 }, ..CompareOptions::default() }
}

/// Every row of a comparison is consistent, and every schedule passes `check` (baselines
/// print only what they can print collision-free and list the rest).
fn assert_consistent(c: &Comparison, name: &str) {
    for r in &c.rows {
        if let Some(u) = r.unprinted {
            assert_eq!(r.printed + u, r.edges, "{name} {}: printed + unprinted ≠ edges", r.method);
            assert_eq!(r.unprinted_reasons.values().sum::<usize>(), u, "{name} {}", r.method);
        }
        if let Some(ch) = &r.check {
            assert!(ch.valid, "{name} {}: check finds {} violations: {:?}", r.method, ch.violations, r.schedule.as_ref().map(|s| wireplan::check_schedule(s).violations.into_iter().take(3).collect::<Vec<_>>()));
        }
        assert!(r.depiction.surface_to_wire.is_some(), "{name} {}", r.method);
        assert!(r.time_s > 0.0 && r.depiction.wire_length_mm > 0.0, "{name} {}", r.method);
    }
}

#[test]
fn baselines_leave_edges_unprinted_where_wireplan_prints_all() {
    for name in ["bunny_tri_200f", "fandisk_quad_im100", "spot_control_mesh"] {
        let mesh = shared(name);
        let c = compare(&mesh, &Printer::default(), None, &options()).unwrap();
        eprintln!("{name}:\n{}", wireplan::compare::table(&c));
        assert_consistent(&c, name);
        let wp = c.row("wireplan").unwrap();
        assert!(wp.check.as_ref().unwrap().complete, "{name}: wireplan is not complete");
        assert_eq!(wp.unprinted, Some(0));
        let baselines: Vec<_> = ["bfs", "height", "fixed"].iter().map(|m| c.row(m).unwrap()).collect();
        assert!(baselines.iter().any(|r| r.unprinted.unwrap() > 0), "{name}: every baseline prints every edge");
        for r in &baselines {
            for reason in r.unprinted_reasons.keys() {
                assert!(reason.starts_with("no collision-free orientation") || reason.starts_with("unsupported"), "{name} {}: {reason}", r.method);
            }
        }
        if name == "bunny_tri_200f" {
            // The paper's Figure 4: both naive orders strand edges on this bunny.
            assert!(c.row("bfs").unwrap().unprinted.unwrap() > 0 && c.row("height").unwrap().unprinted.unwrap() > 0);
        }
        // WirePrint-style slicing prints only with +z.
        let ws = c.row("wireprint-style").unwrap();
        assert!(ws.schedule.as_ref().unwrap().steps.iter().all(|s| s.orientation == [0.0, 0.0, 1.0]));
        assert_eq!(ws.total_rotation_deg, Some(0.0));
        if name == "fandisk_quad_im100" {
            // Figure 12: at a similar wire length, the quad mesh is closer to the surface.
            let ratio = ws.depiction.wire_length_mm / wp.depiction.wire_length_mm;
            assert!((0.7..=1.3).contains(&ratio), "wire length ratio {ratio}");
            let (a, b) = (wp.depiction.surface_to_wire.unwrap(), ws.depiction.surface_to_wire.unwrap());
            assert!(a.mean_mm < b.mean_mm && a.p95_mm < b.p95_mm && a.max_mm < b.max_mm, "wireplan {a:?} vs wireprint-style {b:?}");
        }
    }
}

#[test]
fn fixed_wireprint_layer_and_meshes_without_faces() {
    // A given layer height is used as is; a lattice without faces cannot be sliced.
    let mesh = shared("bunny_tri_200f");
    let opts = CompareOptions { wireprint_layer: WireprintLayer::Fixed(10.0), ..options() };
    let c = compare(&mesh, &Printer::default(), None, &opts).unwrap();
    assert_eq!(c.wireprint_layer_mm, 10.0);
    let raw = RawMesh { positions: vec![DVec3::ZERO, DVec3::new(0.0, 0.0, 10.0)], lines: vec![[0, 1]], ..RawMesh::default() };
    let stick = placed(raw, UpAxis::PosZ, None);
    let e = compare(&stick, &Printer::default(), None, &options()).unwrap_err().to_string();
    assert_eq!(e, "wireprint-style slicing: the mesh has no faces to slice");
}

/// CuraEngine and the path of `fdmprinter.def.json`; `None` when `WIREPLAN_SKIP_CURA=1`
/// (said on stderr), a clear failure when either is missing.
fn cura() -> Option<PathBuf> {
    if crate::common::skip("WIREPLAN_SKIP_CURA", "slicing with CuraEngine's WirePrint") {
        return None;
    }
    let engine = Command::new("CuraEngine").arg("help").output().is_ok();
    let defs = std::env::var("WIREPLAN_CURA_DEFINITIONS")
        .ok()
        .map(PathBuf::from)
        .into_iter()
        .chain(["/usr/share/cura/resources/definitions/fdmprinter.def.json", "/usr/local/share/cura/resources/definitions/fdmprinter.def.json"].map(PathBuf::from))
        .find(|p| p.is_file());
    match (engine, defs) {
        (true, Some(d)) => Some(d),
        (engine, defs) => panic!(
            "CuraEngine (Debian cura-engine) and fdmprinter.def.json are needed (CuraEngine found: {engine}, definitions: {defs:?}; \
             set WIREPLAN_CURA_DEFINITIONS, see .ci/run, or WIREPLAN_SKIP_CURA=1 to skip)"
        ),
    }
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wireplan-compare-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Slices `stl` with CuraEngine's WirePrint at `height_mm` per layer and reads the G-code.
fn cura_wireprint(defs: &Path, stl: &Path, height_mm: f64) -> GcodeWires {
    let out = stl.with_extension(format!("h{height_mm}.gcode"));
    let status = Command::new("CuraEngine")
        .args(["slice", "-j"])
        .arg(defs)
        .args(["-s", "wireframe_enabled=true", "-s", "machine_center_is_zero=true", "-s", "adhesion_type=none"])
        .args(["-s", "machine_width=300", "-s", "machine_depth=300", "-s", "machine_height=300"])
        .args(["-s", &format!("wireframe_height={height_mm}")])
        .arg("-l")
        .arg(stl)
        .arg("-o")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "CuraEngine failed on {}", stl.display());
    let text = std::fs::read_to_string(&out).unwrap();
    read_gcode(&text, 10_000_000).unwrap()
}

#[test]
fn cura_gcode_lands_in_the_printing_frame() {
    let Some(defs) = cura() else { return };
    // A right-triangle prism: any mirror of x or y about the box centre would put the
    // strands far from the surface.
    let base = [DVec3::new(0.0, 0.0, 0.0), DVec3::new(40.0, 0.0, 0.0), DVec3::new(0.0, 20.0, 0.0)];
    let mut positions: Vec<DVec3> = base.to_vec();
    positions.extend(base.iter().map(|p| *p + DVec3::new(0.0, 0.0, 20.0)));
    let faces = vec![vec![0, 2, 1], vec![3, 4, 5], vec![0, 1, 4, 3], vec![1, 2, 5, 4], vec![2, 0, 3, 5]];
    let mesh = placed(RawMesh { positions, faces, ..RawMesh::default() }, UpAxis::PosZ, None);
    let dir = temp_dir("frame");
    let stl = dir.join("wedge.stl");
    std::fs::write(&stl, wireplan::output::stl_bytes(&mesh)).unwrap();
    let g = cura_wireprint(&defs, &stl, 3.0);
    assert!(g.segments.len() > 50, "{} strands", g.segments.len());
    assert!(g.filament_mm > 0.0 && g.time_s > 0.0 && g.declared_time_s.is_some());
    // Cura's wireframe skirt (5 mm around the footprint) comes before the first layer.
    assert!(g.preamble > 0 && g.preamble < g.segments.len());
    let d = wireplan::depict::depict(mesh.vertices(), mesh.faces(), g.model_segments(), &DepictOptions::default());
    let w = d.wire_to_surface.unwrap();
    assert!(w.p95_mm < 2.0, "strands are not on the wedge: {w:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cura_wireprint_depicts_the_fandisk_worse_at_a_similar_wire_length() {
    let Some(defs) = cura() else { return };
    let mesh = shared("fandisk_quad_im100");
    let dir = temp_dir("fandisk");
    let stl = dir.join("fandisk.stl");
    std::fs::write(&stl, wireplan::output::stl_bytes(&mesh)).unwrap();
    // wireplan's wire length is fixed by the mesh: the sum of its edge lengths.
    let target: f64 = (0..mesh.edges().len()).map(|e| {
        let (p, q) = mesh.segment(e);
        p.distance(q)
    }).sum();
    // Choose Cura's wireframe_height whose wire length is nearest wireplan's.
    let (h, g) = [5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
        .into_iter()
        .map(|h| (h, cura_wireprint(&defs, &stl, h)))
        .min_by(|a, b| (a.1.wire_length_mm / target).ln().abs().total_cmp(&(b.1.wire_length_mm / target).ln().abs()))
        .unwrap();
    let c = compare(&mesh, &Printer::default(), Some(&g), &options()).unwrap();
    eprintln!("fandisk with Cura WirePrint at wireframe_height {h} mm:\n{}", wireplan::compare::table(&c));
    assert_consistent(&c, "fandisk+cura");
    let (wp, cu) = (c.row("wireplan").unwrap(), c.row("cura-wireprint").unwrap());
    let ratio = cu.depiction.wire_length_mm / wp.depiction.wire_length_mm;
    assert!((0.7..=1.3).contains(&ratio), "wire length ratio {ratio} at {h} mm");
    let (a, b) = (wp.depiction.surface_to_wire.unwrap(), cu.depiction.surface_to_wire.unwrap());
    assert!(a.mean_mm < b.mean_mm && a.p95_mm < b.p95_mm, "wireplan {a:?} vs Cura {b:?}");
    assert!(cu.check.is_none() && cu.gcode_filament_mm.unwrap() > 0.0);
    std::fs::remove_dir_all(&dir).ok();
}

fn wireplan_cli() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wireplan"))
}

#[test]
fn compare_command_prints_table_json_and_csv() {
    let bunny = mesh_path("bunny_tri_200f");
    let out = wireplan_cli().arg("compare").arg(&bunny).args(["--height", "80", "--samples", "1000"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    for m in ["wireplan", "paper-strips", "bfs", "height", "fixed", "wireprint-style"] {
        assert!(text.lines().any(|l| l.starts_with(m)), "{m} missing:\n{text}");
    }
    assert!(text.contains("valid"));

    let dir = temp_dir("cli");
    let stl = dir.join("bunny.stl");
    let gcode = dir.join("tiny.gcode");
    std::fs::write(&gcode, "G90\nM82\nG92 E0\nG0 X0 Y0 Z0.3\nG1 X10 Y0 Z0.3 E1 F600\nG1 X10 Y10 Z5 E2\n").unwrap();
    let out = wireplan_cli()
        .arg("compare")
        .arg(&bunny)
        .args(["--height", "80", "--samples", "1000", "--json", "--wireprint-layer", "9"])
        .arg("--wireprint-gcode")
        .arg(&gcode)
        .arg("--write-stl")
        .arg(&stl)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 7);
    assert_eq!(rows[0]["method"], "wireplan");
    assert_eq!(rows[1]["method"], "paper-strips");
    assert_eq!(rows[6]["method"], "cura-wireprint");
    assert_eq!(rows[6]["printed"], 2);
    assert_eq!(v["wireprint_gcode"]["preamble"], 0);
    assert_eq!(v["wireprint_layer_mm"], 9.0);
    assert_eq!(v["wireprint_gcode"]["runs"], 1);
    assert!(rows[0]["depiction"]["surface_to_wire"]["mean_mm"].as_f64().unwrap() > 0.0);
    // The STL is the placed mesh: it reads back 80 mm tall.
    let (raw, _) = wireplan::io::read_mesh(&stl, &Default::default()).unwrap();
    let (m, _) = WireMesh::try_new(raw).unwrap();
    let (lo, hi) = m.bbox();
    assert!((hi.z - lo.z - 80.0).abs() < 1e-3 && lo.z.abs() < 1e-4);

    let out = wireplan_cli().arg("compare").arg(&bunny).args(["--height", "80", "--samples", "500", "--csv"]).output().unwrap();
    assert!(out.status.success());
    let csv = String::from_utf8(out.stdout).unwrap();
    assert_eq!(csv.lines().count(), 7); // header, wireplan, paper-strips, bfs, height, fixed, wireprint-style
    assert!(csv.starts_with("method,edges,printed,unprinted,check_valid"));

    // Unreadable G-code: exit 2, the file and the line named, lowercase, no trailing period.
    std::fs::write(&gcode, "G1 X0 E0\nG1 X1.2.3 E1\n").unwrap();
    let out = wireplan_cli().arg("compare").arg(&bunny).args(["--height", "80", "--wireprint-gcode"]).arg(&gcode).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("tiny.gcode: not readable G-code") && err.contains("line 2: bad number"), "{err}");
    assert!(!err.trim_end().ends_with('.'), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
