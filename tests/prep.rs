//! Mesh preparation (`wireplan::prep`) on the shared data: quad recovery on the
//! triangulated quad bunny (GLB through `wireplan info --quads`, STL and the OBJ's own
//! split through the library) and on pure triangle meshes; face recovery on the frame
//! samples and a generated grid lattice; base flattening and cutting of the fandisk, and
//! plans of prepared meshes judged by `wireplan::check`.

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{DMat3, DVec3};
use serde_json::Value;
use wireplan::collide::{collide, CollideOptions};
use wireplan::io::{self, ReadLimits};
use wireplan::plan::{plan, PlanOptions};
use wireplan::prep::{self, FaceOptions, QuadOptions};
use wireplan::{place, PlaceOptions, Printer, RawMesh, Status, UpAxis, WireMesh};

use crate::readers::{bunny, bunny_glb, stl_binary, unshared};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wireplan-prep-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn read(path: &Path) -> WireMesh {
    let (raw, _) = io::read_mesh(path, &ReadLimits::default()).unwrap_or_else(|e| panic!("{e}"));
    WireMesh::try_new(raw).unwrap().0
}

fn placed(mesh: &WireMesh, up: UpAxis, height: Option<f64>) -> WireMesh {
    let opts = PlaceOptions { up, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: height };
    place(mesh, &opts).unwrap().0
}

/// Plans a placed mesh and checks the plan independently: complete, no violation.
fn assert_plans_clean(mesh: &WireMesh, name: &str) {
    let p = Printer::default();
    let dirs = p.orientations();
    let g = collide(mesh, &p, &dirs, &CollideOptions::default()).unwrap();
    let s = plan(mesh, &p, &dirs, &g, &PlanOptions::default());
    assert_eq!(s.status, Status::Complete, "{name}: {:?}", s.unprinted.first());
    assert_eq!(s.steps.len(), mesh.edges().len());
    let report = wireplan::check::check_schedule(&s);
    assert!(report.valid && report.violations.is_empty(), "{name}: {:?}", report.violations.iter().take(5).collect::<Vec<_>>());
    crate::schema::assert_valid(&s.to_json());
}

fn sorted(f: &[usize]) -> Vec<usize> {
    let mut s = f.to_vec();
    s.sort_unstable();
    s
}

// ---------------------------------------------------------------------------------
// Quads.

#[test]
fn cli_quads_recovers_the_234_quads_of_the_triangulated_bunny_glb() {
    let dir = temp_dir("glb");
    let path = dir.join("bunny.glb");
    std::fs::write(&path, bunny_glb()).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_wireplan")).args(["info", "--json", "--quads"]).arg(&path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["faces_by_arity"]["quads"], 234, "{}", v["prep"]);
    assert_eq!(v["faces_by_arity"]["triangles"], 0);
    assert_eq!(v["edges"], 468);
    assert_eq!(v["vertices"], 236);
    assert_eq!(v["boundary_edges"], 0);
    assert_eq!(v["non_manifold_edges"], 0);
    let q = &v["prep"]["quads"];
    assert_eq!(q["triangles_in"], 468);
    assert_eq!(q["completed"], true);
    assert!(v["warnings"].as_array().unwrap().iter().any(|w| w["kind"] == "prep-quads"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn quads_recovered_from_stl_and_from_the_obj_split_are_the_original_quads() {
    // STL (unshared f32 triangles, welded by the reader).
    let (p, t) = bunny();
    let (raw, _) = io::read_mesh_bytes(&stl_binary(&unshared(&p, &t)), Path::new("bunny.stl"), &ReadLimits::default()).unwrap();
    let (m, _) = WireMesh::try_new(raw).unwrap();
    let (q, r) = prep::recover_quads(&m, &QuadOptions::default()).unwrap();
    eprintln!("stl bunny: {r:?}");
    assert_eq!(q.face_arity(), (0, 234, 0));
    assert_eq!(q.edges().len(), 468);

    // The OBJ's own vertices split the same way: the quads are the OBJ's quads.
    let path = data("meshes/bunny_quad_im60.obj");
    let obj = io::read_obj(&std::fs::read(&path).unwrap(), &path).unwrap();
    let raw = RawMesh { positions: p, faces: t.iter().map(|f| f.to_vec()).collect(), ..RawMesh::default() };
    let (m, _) = WireMesh::try_new(raw).unwrap();
    assert_eq!(m.vertices().len(), obj.positions.len());
    let (q, r) = prep::recover_quads(&m, &QuadOptions::default()).unwrap();
    let mut want: Vec<Vec<usize>> = obj.faces.iter().map(|f| sorted(f)).collect();
    let mut got: Vec<Vec<usize>> = q.faces().iter().map(|f| sorted(f)).collect();
    want.sort();
    got.sort();
    assert_eq!(got, want, "{r:?}");
    // Most pairs are well shaped; the coarse remesh folds the rest by up to 109° across
    // their diagonal, and the completion of the matching finds them.
    assert!(r.well_shaped_fraction > 0.5 && r.completed, "{r:?}");
    assert_eq!(r.quads, 234);
}

#[test]
fn triangulated_fandisk_recovers_its_quads() {
    // The fandisk's sharp creases: a few quads fold by more than the completion allows.
    let path = data("meshes/fandisk_quad_im100.obj");
    let obj = io::read_obj(&std::fs::read(&path).unwrap(), &path).unwrap();
    let tris: Vec<Vec<usize>> = obj.faces.iter().flat_map(|f| [vec![f[0], f[1], f[2]], vec![f[0], f[2], f[3]]]).collect();
    let (m, _) = WireMesh::try_new(RawMesh { positions: obj.positions.clone(), faces: tris, ..RawMesh::default() }).unwrap();
    let (q, r) = prep::recover_quads(&m, &QuadOptions::default()).unwrap();
    eprintln!("fandisk: {r:?}");
    let want: std::collections::HashSet<Vec<usize>> = obj.faces.iter().map(|f| sorted(f)).collect();
    let original = q.faces().iter().filter(|f| f.len() == 4 && want.contains(&sorted(f))).count();
    eprintln!("fandisk: {original} of {} quads are the original ones", r.quads);
    assert!(r.completed && r.well_shaped_fraction > 0.7, "{r:?}");
    // Measured: 401 quads, 400 of them original; one wrong pair and two triangles left.
    assert_eq!((r.quads, original, r.triangles_left), (401, 400, 2), "{r:?}");
}

#[test]
fn triangle_meshes_keep_nearly_all_their_triangles() {
    // (name, triangles, most triangles that may be merged)
    for (name, tris, most_merged) in [("bunny_tri_200f", 200, 40), ("bunny_tri_iso", 854, 120), ("icosphere_642v", 1280, 0)] {
        let m = read(&data(&format!("meshes/{name}.obj")));
        let (q, r) = prep::recover_quads(&m, &QuadOptions::default()).unwrap();
        eprintln!("{name}: {r:?}");
        assert_eq!(r.triangles_in, tris);
        assert!(!r.completed, "{name}: {r:?}");
        assert!(2 * r.quads <= most_merged, "{name}: {r:?}");
        assert_eq!(q.face_arity().0, tris - 2 * r.quads);
        assert_eq!(q.edges().len(), m.edges().len() - r.quads);
    }
}

#[test]
fn recovered_bunny_plans_complete() {
    let (p, t) = bunny();
    let (raw, _) = io::read_mesh_bytes(&stl_binary(&unshared(&p, &t)), Path::new("bunny.stl"), &ReadLimits::default()).unwrap();
    let (m, _) = WireMesh::try_new(raw).unwrap();
    let (q, _) = prep::recover_quads(&m, &QuadOptions::default()).unwrap();
    // The STL frame is the OBJ's (+y up) as written.
    assert_plans_clean(&placed(&q, UpAxis::PosY, Some(80.0)), "bunny-quads-from-stl");
}

// ---------------------------------------------------------------------------------
// Faces.

#[test]
fn frames_recover_their_faces() {
    // Klein bottle: 120 quads on 120 vertices and 240 edges, χ = 0, each edge on two
    // faces; the 6 legs to the ground stay free. A Klein bottle has no orientation, so
    // some edges keep two faces running the same way.
    let (k, r) = prep::recover_faces(&read(&data("frames/klein_bottle.json")), &FaceOptions::default()).unwrap();
    eprintln!("klein_bottle: {r:?}");
    assert_eq!(k.face_arity(), (0, 120, 0));
    assert_eq!((r.free_edges_after, r.boundary_edges, r.edges_in_two_faces), (6, 0, 240));
    assert!(r.orientation_conflicts > 0, "{r:?}");
    for e in k.free_edges() {
        let [a, b] = k.edges()[e];
        assert!(k.is_grounded(a) || k.is_grounded(b), "free edge {e} is not a leg to a grounded node");
    }

    // Bunny frame: the edges of a closed triangle mesh (130 − 384 + 256 = 2). Every edge
    // ends on two faces; the two 3-cycles around its valence-3 vertices are not faces.
    let (b, r) = prep::recover_faces(&read(&data("frames/bunny_full_tri.json")), &FaceOptions::default()).unwrap();
    eprintln!("bunny_full_tri: {r:?}");
    assert_eq!(b.face_arity(), (256, 0, 0));
    assert_eq!((r.free_edges_after, r.boundary_edges, r.edges_in_two_faces, r.orientation_conflicts), (0, 0, 384, 0));
    assert_eq!(r.candidates_by_arity[0], 258);
    let faces: std::collections::HashSet<Vec<usize>> = b.faces().iter().map(|f| sorted(f)).collect();
    let mut valence3 = 0;
    for v in 0..b.vertices().len() {
        let ring: Vec<usize> = b.vertex_edges(v).iter().map(|&e| b.other_end(e, v)).collect();
        if ring.len() == 3 {
            valence3 += 1;
            assert!(!faces.contains(&sorted(&ring)), "the cycle around vertex {v} became a face");
            for i in 0..3 {
                assert!(faces.contains(&sorted(&[v, ring[i], ring[(i + 1) % 3]])), "a face at vertex {v} is missing");
            }
        }
    }
    assert_eq!(valence3, 2);

    // Semi-sphere: an open hemisphere of 48 triangles with 10 legs; its rim stays a border.
    let (_, r) = prep::recover_faces(&read(&data("frames/semi_sphere.json")), &FaceOptions::default()).unwrap();
    eprintln!("semi_sphere: {r:?}");
    assert_eq!((r.faces_added, r.free_edges_after, r.boundary_edges, r.orientation_conflicts), (48, 10, 10, 0));
}

#[test]
fn grid_lattice_recovers_its_quads() {
    let (n, m) = (8, 5);
    let mut positions = Vec::new();
    for j in 0..=m {
        for i in 0..=n {
            // A gentle saddle, so the quads are close to but not exactly planar.
            let (x, y) = (i as f64 * 4.0, j as f64 * 4.0);
            positions.push(DVec3::new(x, y, 0.01 * (x - 16.0) * (y - 10.0)));
        }
    }
    let id = |i: usize, j: usize| j * (n + 1) + i;
    let mut lines = Vec::new();
    for j in 0..=m {
        for i in 0..=n {
            if i < n {
                lines.push([id(i, j), id(i + 1, j)]);
            }
            if j < m {
                lines.push([id(i, j), id(i, j + 1)]);
            }
        }
    }
    let (mesh, _) = WireMesh::try_new(RawMesh { positions, lines, ..RawMesh::default() }).unwrap();
    let (g, r) = prep::recover_faces(&mesh, &FaceOptions::default()).unwrap();
    assert_eq!(g.face_arity(), (0, n * m, 0), "{r:?}");
    assert_eq!((r.free_edges_after, r.boundary_edges, r.orientation_conflicts), (0, 2 * (n + m), 0));
    // Each face is one cell of the grid.
    for f in g.faces() {
        let (lo, hi) = wireplan::mesh::bbox(&f.iter().map(|&v| g.vertices()[v]).collect::<Vec<_>>());
        assert!(((hi - lo).x - 4.0).abs() < 1e-9 && ((hi - lo).y - 4.0).abs() < 1e-9);
    }
}

// ---------------------------------------------------------------------------------
// Base.

/// Vertices within `mm` of the lowest point.
fn near_base(m: &WireMesh, mm: f64) -> usize {
    let z0 = m.bbox().0.z;
    m.vertices().iter().filter(|p| p.z - z0 <= mm).count()
}

#[test]
fn fandisk_base_counts_and_flattening() {
    let fandisk = read(&data("meshes/fandisk_quad_im100.obj"));
    // Up +y at 80 mm (as the planner tests place it): hardly anything near the base.
    let y = placed(&fandisk, UpAxis::PosY, Some(80.0));
    assert_eq!((near_base(&y, 0.1), near_base(&y, 2.0)), (1, 7));
    // Up +z at 80 mm the flat back is the base: 3 vertices within 0.1 mm, 102 within 2.
    let z = placed(&fandisk, UpAxis::PosZ, Some(80.0));
    assert_eq!((near_base(&z, 0.1), near_base(&z, 2.0)), (3, 102));

    let (f, r) = prep::flatten_base(&z, 2.0).unwrap();
    eprintln!("fandisk +z flatten 2: {r:?}");
    assert_eq!(r.vertices_on_base, 102);
    assert_eq!(f.vertices().iter().filter(|p| p.z == 0.0).count(), 102);
    assert_eq!((f.edges().len(), f.faces().len()), (z.edges().len(), z.faces().len()));
    assert!(r.max_move_mm <= 2.0);
    assert_plans_clean(&f, "fandisk-z-flatten-2");

    let (f, r) = prep::flatten_base(&y, 2.0).unwrap();
    assert_eq!((r.vertices_moved, r.vertices_on_base), (6, 7));
    assert_plans_clean(&f, "fandisk-y-flatten-2");
}

#[test]
fn fandisk_cut_closes_the_base_with_platform_loops() {
    let fandisk = read(&data("meshes/fandisk_quad_im100.obj"));
    let y = placed(&fandisk, UpAxis::PosY, Some(80.0));
    let (c, r) = prep::cut_base(&y, 2.0).unwrap();
    eprintln!("fandisk +y cut 2: {r:?}");
    let (lo, hi) = c.bbox();
    assert!(lo.z == 0.0 && (hi.z - 78.0).abs() < 1e-9);
    assert_eq!(r.vertices_removed, 7);
    assert!(r.edges_cut > 0 && r.loops >= 1 && r.loop_edges_added >= r.edges_cut / 2, "{r:?}");
    // The open base: every loop edge lies on the platform and on one face.
    let platform: Vec<usize> = (0..c.edges().len()).filter(|&e| {
        let (a, b) = c.segment(e);
        a.z == 0.0 && b.z == 0.0
    }).collect();
    assert_eq!(platform.len(), r.loop_edges_added);
    assert_eq!(c.boundary_edges(), platform);
    assert!(c.non_manifold_edges().is_empty() && c.free_edges().is_empty());
    assert_plans_clean(&c, "fandisk-y-cut-2");
}

#[test]
fn cli_plan_writes_the_prep_report() {
    let dir = temp_dir("plan");
    let out = dir.join("fandisk.plan.json");
    let run = Command::new(env!("CARGO_BIN_EXE_wireplan"))
        .args(["plan", "-q", "--up", "+z", "--height", "80", "--cut-base", "0.5", "--flatten-base", "2", "-o"])
        .arg(&out)
        .arg(data("meshes/fandisk_quad_im100.obj"))
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let v: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(v["status"], "complete");
    let p = &v["prep"];
    assert_eq!(p["cut"]["height_mm"], 0.5);
    assert_eq!(p["flatten"]["tolerance_mm"], 2.0);
    assert!(p["quads"].is_null() && p["faces"].is_null());
    // The placement follows the cut: the model rests on z = 0.
    assert!((v["placement"]["size_mm"][2].as_f64().unwrap() - 79.5).abs() < 1e-9, "{}", v["placement"]);
    let kinds: Vec<&str> = v["warnings"].as_array().unwrap().iter().filter_map(|w| w["kind"].as_str()).collect();
    assert!(kinds.contains(&"prep-cut-base") && kinds.contains(&"prep-flatten-base"), "{kinds:?}");
    crate::schema::assert_valid(&String::from_utf8(std::fs::read(&out).unwrap()).unwrap());

    // Bad distances are errors naming the flag's meaning, exit 2.
    let bad = Command::new(env!("CARGO_BIN_EXE_wireplan")).args(["info", "--cut-base=-1"]).arg(data("meshes/fandisk_quad_im100.obj")).output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("cut height -1 mm is not a non-negative number"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------
// Robustness.

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    fn raw_mesh() -> impl Strategy<Value = RawMesh> {
        let pos = prop::collection::vec((0i8..6, 0i8..6, 0i8..6), 3..24);
        pos.prop_flat_map(|p| {
            let n = p.len();
            let faces = prop::collection::vec(prop::collection::vec(0..n, 3..7), 0..24);
            let lines = prop::collection::vec((0..n, 0..n), 0..24);
            (Just(p), faces, lines)
        })
        .prop_map(|(p, faces, lines)| RawMesh {
            positions: p.iter().map(|&(x, y, z)| DVec3::new(f64::from(x), f64::from(y), f64::from(z) * 0.5)).collect(),
            faces,
            lines: lines.into_iter().map(|(a, b)| [a, b]).collect(),
            ..RawMesh::default()
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]
        /// Every preparation step on arbitrary (often degenerate, non-manifold) meshes:
        /// no panic, and an error only where one is documented.
        #[test]
        fn preparation_never_panics(raw in raw_mesh(), h in 0.0f64..3.5, quads in any::<bool>()) {
            let Ok((m, _)) = WireMesh::try_new(raw) else { return Ok(()) };
            let (m, _) = prep::recover_quads(&m, &QuadOptions::default()).unwrap();
            let (m, r) = prep::recover_faces(&m, &FaceOptions::default()).unwrap();
            prop_assert!(r.free_edges_after <= r.free_edges_before);
            let opts = prep::PrepOptions { quads: quads.then(Default::default), faces: None, cut_base_mm: Some(h), flatten_base_mm: Some(h / 2.0) };
            let (lo, hi) = m.bbox();
            let placement = wireplan::Placement { up: UpAxis::PosZ, rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], scale: 1.0, translation: [0.0; 3], size_mm: (hi - lo).to_array(), grounded_snapped: (0, 0.0) };
            match prep::prepare_base(&m, &placement, &opts, Default::default()) {
                Ok((c, p, _)) => {
                    prop_assert!(c.bbox().0.z.abs() < 1e-9);
                    prop_assert!((p.size_mm[2] - (c.bbox().1.z - c.bbox().0.z)).abs() < 1e-9);
                }
                Err(e) => prop_assert!(matches!(e, prep::PrepError::CutRemovesAll { .. } | prep::PrepError::Mesh(_)), "{e}"),
            }
        }
    }
}

/// A 120 × 120 grid as a lattice and split into triangles: everything recovered, without
/// the cycle search running out (times printed with --nocapture).
#[test]
fn large_grids_are_recovered() {
    let n = 120;
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            positions.push(DVec3::new(i as f64, j as f64, 0.02 * (i as f64 * 0.3).sin() * (j as f64 * 0.2).cos()));
        }
    }
    let id = |i: usize, j: usize| j * (n + 1) + i;
    let mut lines = Vec::new();
    let mut tris = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            if i < n {
                lines.push([id(i, j), id(i + 1, j)]);
            }
            if j < n {
                lines.push([id(i, j), id(i, j + 1)]);
            }
            if i < n && j < n {
                tris.push(vec![id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tris.push(vec![id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
    }
    let (lattice, _) = WireMesh::try_new(RawMesh { positions: positions.clone(), lines, ..RawMesh::default() }).unwrap();
    let t = std::time::Instant::now();
    let (_, r) = prep::recover_faces(&lattice, &FaceOptions::default()).unwrap();
    eprintln!("faces from {} edges in {:?}", lattice.edges().len(), t.elapsed());
    assert_eq!((r.added_by_arity, r.free_edges_after, r.truncated), ([0, n * n, 0], 0, false));
    let (triangles, _) = WireMesh::try_new(RawMesh { positions, faces: tris, ..RawMesh::default() }).unwrap();
    let t = std::time::Instant::now();
    let (q, r) = prep::recover_quads(&triangles, &QuadOptions::default()).unwrap();
    eprintln!("quads from {} triangles in {:?}", r.triangles_in, t.elapsed());
    assert_eq!((r.quads, q.edges().len()), (n * n, 2 * n * (n + 1)));
}
