//! The mesh readers on files: the shared quad bunny re-exported as GLB, glTF with
//! external buffers, 3MF and STL by the writers in this file; the frame JSON samples;
//! and the bad inputs in tests/data/bad/, which `bad_files()` below generates.
//! Regenerate them with
//! `WIREPLAN_WRITE_BAD=1 cargo test --test integration readers::bad_files_match_generator`.
//! The fuzz seeds in tests/data/seeds/ come from `seed_files()` the same way
//! (`WIREPLAN_WRITE_SEEDS=1`, `readers::seed_files_match_generator`).

use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{DMat4, DQuat, DVec3};
use serde_json::{json, Value};
use wireplan::io::{self, Format, ReadErrorKind, ReadLimits};
use wireplan::{Printer, Schedule, Status, Step, WireMesh};

pub(crate) fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

/// A fresh directory for one test.
pub(crate) fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wireplan-readers-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub(crate) fn wireplan() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wireplan"))
}

// ---------------------------------------------------------------------------------
// Writers for the test files.

/// The quad bunny's vertices and its quads split into triangles (0 1 2, 0 2 3).
pub(crate) fn bunny() -> (Vec<DVec3>, Vec<[usize; 3]>) {
    let path = data("meshes/bunny_quad_im60.obj");
    let raw = io::read_obj(&std::fs::read(&path).unwrap(), &path).unwrap();
    let mut tris = Vec::new();
    for f in &raw.faces {
        for k in 1..f.len() - 1 {
            tris.push([f[0], f[k], f[k + 1]]);
        }
    }
    (raw.positions, tris)
}

/// Triangles with their own three vertices each, as an exporter splitting at seams writes.
pub(crate) fn unshared(positions: &[DVec3], tris: &[[usize; 3]]) -> Vec<[f32; 3]> {
    tris.iter().flat_map(|t| t.iter().map(|&v| positions[v].as_vec3().to_array())).collect()
}

/// A GLB container.
pub(crate) fn glb(doc: &Value, bin: Option<&[u8]>) -> Vec<u8> {
    let mut j = serde_json::to_vec(doc).unwrap();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let mut body = Vec::new();
    body.extend((j.len() as u32).to_le_bytes());
    body.extend(b"JSON");
    body.extend(&j);
    if let Some(bin) = bin {
        let mut b = bin.to_vec();
        while b.len() % 4 != 0 {
            b.push(0);
        }
        body.extend((b.len() as u32).to_le_bytes());
        body.extend(b"BIN\0");
        body.extend(&b);
    }
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + body.len()) as u32).to_le_bytes());
    out.extend(body);
    out
}

/// The transforms of the bunny's glTF nodes: a parent translating, a child rotating 90°
/// about x and scaling by 1.5.
const T: [f32; 3] = [0.05, -0.02, 0.1];
const S: f32 = 1.5;

fn node_world() -> DMat4 {
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let q = DQuat::from_xyzw(f64::from(h), 0.0, 0.0, f64::from(h)).normalize();
    DMat4::from_translation(DVec3::from(T.map(f64::from))) * DMat4::from_scale_rotation_translation(DVec3::splat(f64::from(S)), q, DVec3::ZERO)
}

/// A glTF document for `points` (f32 VEC3 at offset 0) with u32 indices 0..n after them,
/// one triangle primitive, in the node hierarchy of [`node_world`].
fn gltf_doc(points: &[[f32; 3]], uri: Option<&str>) -> (Value, Vec<u8>) {
    let n = points.len();
    let mut bin = Vec::new();
    for p in points {
        for c in p {
            bin.extend(c.to_le_bytes());
        }
    }
    for i in 0..n as u32 {
        bin.extend(i.to_le_bytes());
    }
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let mut buffer = json!({"byteLength": bin.len()});
    if let Some(u) = uri {
        buffer["uri"] = json!(u);
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": "wireplan tests"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"name": "parent", "translation": T, "children": [1]},
            {"name": "bunny", "rotation": [h, 0.0, 0.0, h], "scale": [S, S, S], "mesh": 0}
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5125, "count": n, "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteLength": 12 * n, "target": 34962},
            {"buffer": 0, "byteOffset": 12 * n, "byteLength": 4 * n, "target": 34963}
        ],
        "buffers": [buffer]
    });
    (doc, bin)
}

pub(crate) fn bunny_glb() -> Vec<u8> {
    let (p, t) = bunny();
    let (doc, bin) = gltf_doc(&unshared(&p, &t), None);
    glb(&doc, Some(&bin))
}

/// A 3MF package: content types, the start-part relationship, and these entries.
pub(crate) fn package(entries: &[(&str, &[u8])], method: zip::CompressionMethod) -> Vec<u8> {
    let mut w = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(method)
        .last_modified_time(zip::DateTime::default())
        .unix_permissions(0o644);
    for (name, bytes) in entries {
        w.start_file(*name, opts).unwrap();
        w.write_all(bytes).unwrap();
    }
    w.finish().unwrap().into_inner()
}

const CONTENT_TYPES: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types"><Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/><Default Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/></Types>"#;
const RELS: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships"><Relationship Target="/3D/3dmodel.model" Id="rel0" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/></Relationships>"#;

pub(crate) fn threemf(model: &str) -> Vec<u8> {
    threemf_bytes(model.as_bytes())
}

pub(crate) fn threemf_bytes(model: &[u8]) -> Vec<u8> {
    package(&[("[Content_Types].xml", CONTENT_TYPES.as_bytes()), ("_rels/.rels", RELS.as_bytes()), ("3D/3dmodel.model", model)], zip::CompressionMethod::Stored)
}

pub(crate) const MODEL_OPEN: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<model unit="millimeter" xml:lang="en-US" xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02" xmlns:b="http://schemas.microsoft.com/3dmanufacturing/beamlattice/2017/02" xmlns:wp="https://wireplan.invalid/2024/annotations">
"#;

pub(crate) fn mesh_xml(positions: &[DVec3], tris: &[[usize; 3]], beams: &[[usize; 2]]) -> String {
    let mut s = String::from("<mesh><vertices>");
    for p in positions {
        s += &format!(r#"<vertex x="{}" y="{}" z="{}"/>"#, p.x, p.y, p.z);
    }
    s += "</vertices>";
    if !tris.is_empty() {
        s += "<triangles>";
        for t in tris {
            s += &format!(r#"<triangle v1="{}" v2="{}" v3="{}"/>"#, t[0], t[1], t[2]);
        }
        s += "</triangles>";
    }
    if !beams.is_empty() {
        s += r#"<b:beamlattice radius="0.4" minlength="0.01" cap="sphere"><b:beams>"#;
        for (k, b) in beams.iter().enumerate() {
            s += &format!(r#"<b:beam v1="{}" v2="{}" wp:order="{k}"/>"#, b[0], b[1]);
        }
        s += "</b:beams></b:beamlattice>";
    }
    s + "</mesh>"
}

/// The bunny as 3MF: object 1 the mesh, object 2 one component of it, the build item
/// translating object 2.
fn bunny_3mf() -> Vec<u8> {
    let (p, t) = bunny();
    let model = format!(
        r#"{MODEL_OPEN}<resources><object id="1" type="model">{}</object><object id="2"><components><component objectid="1" transform="2 0 0 0 2 0 0 0 2 0 0 0"/></components></object></resources><build><item objectid="2" transform="1 0 0 0 1 0 0 0 1 10 20 30"/></build></model>"#,
        mesh_xml(&p, &t, &[])
    );
    threemf(&model)
}

pub(crate) fn stl_binary(points: &[[f32; 3]]) -> Vec<u8> {
    let mut b = b"solid (binary despite the word) written by wireplan tests".to_vec();
    b.resize(80, b' ');
    b.extend(((points.len() / 3) as u32).to_le_bytes());
    for t in points.chunks_exact(3) {
        b.extend([0u8; 12]);
        for p in t {
            for c in p {
                b.extend(c.to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    b
}

pub(crate) fn stl_ascii(points: &[[f32; 3]]) -> String {
    let mut s = String::from("solid bunny\n");
    for t in points.chunks_exact(3) {
        s += "  facet normal 0 0 0\n    outer loop\n";
        for p in t {
            s += &format!("      vertex {:e} {:e} {:e}\n", p[0], p[1], p[2]);
        }
        s += "    endloop\n  endfacet\n";
    }
    s + "endsolid bunny\n"
}

// ---------------------------------------------------------------------------------
// Good files.

fn counts(raw: wireplan::RawMesh) -> (usize, usize, usize) {
    let (m, _) = WireMesh::try_new(raw).unwrap();
    (m.vertices().len(), m.edges().len(), m.faces().len())
}

/// Vertices, edges and faces of the triangulated bunny built straight from the OBJ's
/// shared vertices: what every export of it must weld back to. (A few quad diagonals
/// coincide with existing edges, so the edge count is not 236 + 468 − 2.)
fn bunny_counts() -> (usize, usize, usize) {
    let (p, t) = bunny();
    let raw = wireplan::RawMesh { positions: p, faces: t.iter().map(|f| f.to_vec()).collect(), ..Default::default() };
    let c = counts(raw);
    assert_eq!((c.0, c.2), (236, 468));
    c
}

#[test]
fn glb_of_triangulated_bunny_welds_to_236_vertices() {
    let bytes = bunny_glb();
    let (raw, format) = io::read_mesh_bytes(&bytes, Path::new("bunny.glb"), &ReadLimits::default()).unwrap();
    assert_eq!(format, Format::Gltf);
    assert_eq!(raw.positions.len(), 3 * 468);
    assert_eq!(raw.unit_mm, Some(1000.0));
    assert!(raw.triangles_only);
    // Every position went through parent × child.
    let (p, t) = bunny();
    let world = node_world();
    for (k, got) in raw.positions.iter().enumerate() {
        let src = p[t[k / 3][k % 3]].as_vec3().as_dvec3();
        assert!(got.abs_diff_eq(world.transform_point3(src), 1e-9), "vertex {k}: {got} vs {}", world.transform_point3(src));
    }
    // The issue's acceptance line: 236 vertices after welding, and 468 triangles.
    assert_eq!(counts(raw), bunny_counts());
}

#[test]
fn gltf_with_external_buffers_beside_it() {
    let dir = temp_dir("gltf-external");
    let (p, t) = bunny();
    std::fs::create_dir_all(dir.join("bufs")).unwrap();
    for (uri, file) in [("bufs/bunny.bin", "bufs/bunny.bin"), ("my%20bunny.bin", "my bunny.bin")] {
        let (doc, bin) = gltf_doc(&unshared(&p, &t), Some(uri));
        std::fs::write(dir.join(file), &bin).unwrap();
        let path = dir.join("bunny.gltf");
        std::fs::write(&path, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
        let (raw, format) = io::read_mesh(&path, &ReadLimits::default()).unwrap();
        assert_eq!(format, Format::Gltf);
        assert_eq!(counts(raw).0, 236, "{uri}");
    }
    // A missing file is an I/O error naming the glTF and the URI.
    let (doc, _) = gltf_doc(&unshared(&p, &t), Some("nothere.bin"));
    let path = dir.join("missing.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    let e = io::read_mesh(&path, &ReadLimits::default()).unwrap_err();
    assert!(matches!(e.kind, ReadErrorKind::Io(_)) && e.to_string().contains("missing.gltf, buffer 0 (uri \"nothere.bin\")"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn gltf_buffer_symlink_leaving_the_directory_is_refused() {
    let dir = temp_dir("gltf-symlink");
    let (p, t) = bunny();
    let (doc, bin) = gltf_doc(&unshared(&p, &t), Some("link.bin"));
    std::fs::create_dir_all(dir.join("outside")).unwrap();
    std::fs::create_dir_all(dir.join("model")).unwrap();
    std::fs::write(dir.join("outside/real.bin"), &bin).unwrap();
    std::os::unix::fs::symlink(dir.join("outside/real.bin"), dir.join("model/link.bin")).unwrap();
    let path = dir.join("model/x.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    let e = io::read_mesh(&path, &ReadLimits::default()).unwrap_err();
    assert!(matches!(e.kind, ReadErrorKind::Unsupported(_)) && e.to_string().contains("link.bin"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn threemf_bunny_with_components_and_build_transform() {
    let (raw, format) = io::read_mesh_bytes(&bunny_3mf(), Path::new("bunny.3mf"), &ReadLimits::default()).unwrap();
    assert_eq!(format, Format::ThreeMf);
    assert_eq!(raw.unit_mm, Some(1.0));
    let (p, _) = bunny();
    assert_eq!(raw.positions.len(), p.len());
    // Component scale 2 then item translation (10, 20, 30).
    assert!(raw.positions[5].abs_diff_eq(p[5] * 2.0 + DVec3::new(10.0, 20.0, 30.0), 1e-9));
    assert_eq!(counts(raw), bunny_counts());
}

#[test]
fn threemf_beam_lattice_of_a_frame() {
    let path = data("frames/klein_bottle.json");
    let frame = io::read_frame(&std::fs::read(&path).unwrap(), &path, &ReadLimits::default()).unwrap();
    let model = format!(r#"{MODEL_OPEN}<resources><object id="4">{}</object></resources><build><item objectid="4"/></build></model>"#, mesh_xml(&frame.positions, &[], &frame.lines));
    let (raw, _) = io::read_mesh_bytes(&threemf(&model), Path::new("lattice.3mf"), &ReadLimits::default()).unwrap();
    assert!(raw.faces.is_empty());
    assert_eq!(raw.lines, frame.lines);
    assert_eq!(counts(raw), (126, 246, 0));
}

#[test]
fn stl_binary_and_ascii_bunny() {
    let (p, t) = bunny();
    let points = unshared(&p, &t);
    let limits = ReadLimits::default();
    let (raw, format) = io::read_mesh_bytes(&stl_binary(&points), Path::new("bunny.stl"), &limits).unwrap();
    assert_eq!(format, Format::Stl);
    assert_eq!(raw.positions.len(), 3 * 468);
    assert_eq!(counts(raw), bunny_counts());
    let (raw, _) = io::read_mesh_bytes(stl_ascii(&points).as_bytes(), Path::new("bunny.stl"), &limits).unwrap();
    assert_eq!(counts(raw), bunny_counts());
}

#[test]
fn frames_read_with_their_counts_and_grounding() {
    let table = [("klein_bottle.json", 126, 246), ("bunny_full_tri.json", 130, 384), ("semi_sphere.json", 40, 87)];
    let mut seen = 0;
    for entry in std::fs::read_dir(data("frames")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("json") {
            continue;
        }
        seen += 1;
        let doc: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        let nodes = doc["node_list"].as_array().unwrap();
        let elements = doc["element_list"].as_array().unwrap();
        let grounded: Vec<usize> = (0..nodes.len()).filter(|&i| nodes[i]["is_grounded"].as_i64() == Some(1) || nodes[i]["is_grounded"] == json!(true)).collect();
        let (raw, format) = io::read_mesh(&path, &ReadLimits::default()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(format, Format::Frame, "{}", path.display());
        assert_eq!((raw.positions.len(), raw.lines.len()), (nodes.len(), elements.len()), "{}", path.display());
        let name = path.file_name().unwrap().to_str().unwrap();
        if let Some(&(_, n, e)) = table.iter().find(|r| r.0 == name) {
            assert_eq!((raw.positions.len(), raw.lines.len()), (n, e), "{name}: README table");
        }
        assert_eq!(raw.grounded, grounded, "{name}");
        assert!(!grounded.is_empty(), "{name} has grounded nodes");
        assert_eq!(raw.unit_mm, Some(1.0));
        assert!(raw.faces.is_empty());
        // Element k joins the nodes its end_node_ids name (ids equal positions here).
        for (k, el) in elements.iter().enumerate() {
            let ends = &el["end_node_ids"];
            assert_eq!(raw.lines[k], [ends[0].as_u64().unwrap() as usize, ends[1].as_u64().unwrap() as usize]);
        }
        let (m, _) = WireMesh::try_new(raw).unwrap();
        let marked = (0..m.vertices().len()).filter(|&v| m.is_grounded(v)).count();
        assert_eq!(marked, grounded.len(), "{name}: grounded vertices after welding");
    }
    assert_eq!(seen, 6);
}

#[test]
fn formats_detected_by_extension_and_content() {
    let (p, t) = bunny();
    let points = unshared(&p, &t);
    let frame = std::fs::read(data("frames/bunny_full_tri.json")).unwrap();
    let cases: Vec<(&str, Vec<u8>, Format)> = vec![
        ("a.glb", bunny_glb(), Format::Gltf),
        ("a.GLTF", serde_json::to_vec(&square_gltf_doc(None)).unwrap(), Format::Gltf),
        ("a.3mf", bunny_3mf(), Format::ThreeMf),
        ("a.stl", stl_binary(&points), Format::Stl),
        ("a.json", frame.clone(), Format::Frame),
        // No extension: magic bytes and content.
        ("noext", bunny_glb(), Format::Gltf),
        ("noext", bunny_3mf(), Format::ThreeMf),
        ("noext", stl_ascii(&points).into_bytes(), Format::Stl),
        ("noext", frame, Format::Frame),
    ];
    for (name, bytes, want) in cases {
        assert_eq!(io::detect_format(Path::new(name), &bytes), Some(want), "{name}");
        // (The bare square document has no buffer data to read.)
        if name != "a.GLTF" {
            let (_, got) = io::read_mesh_bytes(&bytes, Path::new(name), &ReadLimits::default()).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(got, want, "{name}");
        }
    }
}

#[test]
fn cli_info_reports_236_vertices_for_glb_3mf_and_stl() {
    let dir = temp_dir("cli-good");
    let (p, t) = bunny();
    let points = unshared(&p, &t);
    let files = [("bunny.glb", bunny_glb(), "gltf"), ("bunny.3mf", bunny_3mf(), "3mf"), ("bunny.stl", stl_binary(&points), "stl")];
    for (name, bytes, format) in files {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let out = wireplan().args(["info", "--json"]).arg(&path).output().unwrap();
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["vertices"], 236, "{name}");
        assert_eq!(v["edges"], bunny_counts().1, "{name}");
        assert_eq!(v["faces_by_arity"]["triangles"], 468, "{name}");
        assert_eq!(v["format"], format, "{name}");
    }
    let out = wireplan().args(["info", "--json"]).arg(data("frames/klein_bottle.json")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((v["vertices"].clone(), v["edges"].clone(), v["format"].clone()), (json!(126), json!(246), json!("frame-json")));
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------
// Bad files.

/// Which stage refuses a bad file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Refused {
    /// The mesh reader (`io::read_mesh`).
    Reader,
    /// `WireMesh::try_new`, after the file read.
    Mesh,
    /// Placement (`wireplan::place` as `wireplan` runs it, without `--height`).
    Place,
    /// The schedule reader (`io::read_schedule`); the file may be a valid mesh.
    Schedule,
}

/// A committed bad input: its name under tests/data/bad/, its bytes, what its error
/// must say besides the file name, and which stage refuses it.
pub(crate) struct Bad {
    pub(crate) name: &'static str,
    pub(crate) bytes: Vec<u8>,
    pub(crate) want: &'static [&'static str],
    pub(crate) by: Refused,
}

/// Deterministic noise (xorshift), never starting with `solid` or `glTF`.
pub(crate) fn noise(n: usize, mut s: u64) -> Vec<u8> {
    let mut v = Vec::with_capacity(n);
    while v.len() < n {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        v.extend(s.to_le_bytes());
    }
    v.truncate(n);
    v[0] = 0xff;
    v
}

/// A small valid GLB: a unit square as two triangles, u16 indices.
pub(crate) fn square_glb(index_past_end: bool, with_bin: bool) -> Vec<u8> {
    let mut bin = Vec::new();
    for p in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in p {
            bin.extend(c.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0, 2, if index_past_end { 9 } else { 3 }] {
        bin.extend(i.to_le_bytes());
    }
    let doc = square_gltf_doc(None);
    glb(&doc, with_bin.then_some(&bin[..]))
}

pub(crate) fn square_gltf_doc(uri: Option<&str>) -> Value {
    let mut buffer = json!({"byteLength": 60});
    if let Some(u) = uri {
        buffer["uri"] = json!(u);
    }
    json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}
        ],
        "bufferViews": [{"buffer": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 12}],
        "buffers": [buffer]
    })
}

pub(crate) const TETRA: &str = r#"<vertices><vertex x="0" y="0" z="0"/><vertex x="1" y="0" z="0"/><vertex x="0" y="1" z="0"/></vertices>"#;

/// Sets the uncompressed size of the model entry in its local and central headers.
fn patch_uncompressed_size(zip: &mut [u8], size: u32) {
    let name = b"3D/3dmodel.model";
    let u16_at = |z: &[u8], k: usize| u16::from_le_bytes([z[k], z[k + 1]]) as usize;
    let mut patched = 0;
    for i in 0..zip.len().saturating_sub(46) {
        let (size_at, name_at, len_at) = match &zip[i..i + 4] {
            b"PK\x03\x04" => (i + 22, i + 30, i + 26),
            b"PK\x01\x02" => (i + 24, i + 46, i + 28),
            _ => continue,
        };
        if u16_at(zip, len_at) == name.len() && zip.get(name_at..name_at + name.len()) == Some(&name[..]) {
            zip[size_at..size_at + 4].copy_from_slice(&size.to_le_bytes());
            patched += 1;
        }
    }
    assert_eq!(patched, 2, "local and central header of {}", String::from_utf8_lossy(name));
}

pub(crate) fn bad_files() -> Vec<Bad> {
    let mut v = Vec::new();
    let mut add = |name: &'static str, bytes: Vec<u8>, want: &'static [&'static str]| v.push(Bad { name, bytes, want, by: Refused::Reader });

    // STL.
    let tri: Vec<[f32; 3]> = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let mut cut = stl_binary(&tri.repeat(10));
    cut.truncate(84 + 3 * 50 + 20);
    add("stl_truncated.stl", cut, &["triangle 3", "truncated"]);
    add("stl_garbage.stl", noise(1000, 1), &["binary STL header declares"]);
    let ascii = "solid t\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 1,5\n  vertex 0 1 0\n endloop\nendfacet\nendsolid t\n";
    add("stl_bad_number.stl", ascii.into(), &["line 5", "`1,5` is not a number"]);
    add("stl_two_vertex_facet.stl", ascii.replace("  vertex 0 1 0\n", "").replace("1,5", "1.5").into(), &["line 6", "facet has 2 vertices"]);

    // OBJ.
    add("obj_index_past_end.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n".to_vec(), &["line 4", "vertex 9"]);
    add("obj_index_zero.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n".to_vec(), &["line 4", "index 0"]);

    // 3MF.
    let model = |body: &str| format!("{MODEL_OPEN}{body}</model>");
    add("3mf_not_zip.3mf", b"<model>this is XML, not a zip package</model>\n".to_vec(), &["not a zip"]);
    add(
        "3mf_no_model.3mf",
        package(&[("[Content_Types].xml", CONTENT_TYPES.as_bytes()), ("_rels/.rels", RELS.as_bytes())], zip::CompressionMethod::Stored),
        &["no model part `3D/3dmodel.model`"],
    );
    add(
        "3mf_malformed_xml.3mf",
        threemf(&model(r#"<resources><object id="1"><mesh><vertices><vertex x="0" y="0" z="0"></vertices></mesh></object></resources>"#)),
        &["zip entry 3D/3dmodel.model, byte", "malformed XML"],
    );
    add("3mf_dtd.3mf", threemf(&format!("<?xml version=\"1.0\"?>\n<!DOCTYPE model [<!ENTITY boom \"boom\">]>\n{}", model(""))), &["DTD"]);
    add(
        "3mf_triangle_missing_vertex.3mf",
        threemf(&model(&format!(r#"<resources><object id="1"><mesh>{TETRA}<triangles><triangle v1="0" v2="1" v3="3"/></triangles></mesh></object></resources><build><item objectid="1"/></build>"#))),
        &["<triangle> 0 of object 1", "vertex 3"],
    );
    add(
        "3mf_beam_missing_vertex.3mf",
        threemf(&model(&format!(
            r#"<resources><object id="1"><mesh>{TETRA}<b:beamlattice radius="1"><b:beams><b:beam v1="0" v2="1"/><b:beam v1="1" v2="7"/></b:beams></b:beamlattice></mesh></object></resources><build><item objectid="1"/></build>"#
        ))),
        &["<beam> 1 of object 1", "vertex 7"],
    );
    add(
        "3mf_missing_object.3mf",
        threemf(&model(&format!(r#"<resources><object id="1"><mesh>{TETRA}<triangles><triangle v1="0" v2="1" v3="2"/></triangles></mesh></object></resources><build><item objectid="9"/></build>"#))),
        &["<item> 0 of <build>", "object 9"],
    );
    add(
        "3mf_deep_xml.3mf",
        threemf(&model(&format!("{}{}", "<metadatagroup>".repeat(80), "</metadatagroup>".repeat(80)))),
        &["<metadatagroup>", "nested deeper than 64"],
    );
    let mut declared = threemf(&model(""));
    patch_uncompressed_size(&mut declared, 0xF000_0000);
    add("3mf_bomb_declared.3mf", declared, &["zip entry 3D/3dmodel.model", "too large", "declares 4026531840 bytes"]);
    // 3 MiB of zeros (about 3 KiB deflated) whose headers claim 1000 bytes.
    let mut actual = package(&[("3D/3dmodel.model", &vec![0u8; 3 << 20])], zip::CompressionMethod::Deflated);
    patch_uncompressed_size(&mut actual, 1000);
    add("3mf_bomb_actual.3mf", actual, &["zip entry 3D/3dmodel.model"]);

    // glTF.
    add("glb_missing_buffer.glb", square_glb(false, false), &["buffer 0", "no GLB BIN chunk"]);
    let whole = square_glb(false, true);
    add("glb_truncated.glb", whole[..whole.len() / 2].to_vec(), &["truncated GLB"]);
    add("glb_index_past_end.glb", square_glb(true, true), &["mesh 0 primitive 0", "vertex 9"]);
    let doc = |uri: &str| serde_json::to_vec_pretty(&square_gltf_doc(Some(uri))).unwrap();
    add("gltf_dotdot_uri.gltf", doc("../meshes/secret.bin"), &["buffer 0 (uri \"../meshes/secret.bin\")", "`..`"]);
    add("gltf_http_uri.gltf", doc("http://example.com/bunny.bin"), &["uri \"http://example.com/bunny.bin\"", "scheme `http:`"]);
    add("gltf_absolute_uri.gltf", doc("/etc/passwd"), &["uri \"/etc/passwd\"", "absolute path"]);

    // Frame JSON.
    let frame = |elements: &str, z: &str| {
        format!(
            r#"{{"assembly_type": "extrusion", "unit": "millimeter",
  "node_list": [{{"point": {{"X": 0, "Y": 0, "Z": 0}}, "node_id": 0, "is_grounded": 1}},
                {{"point": {{"X": 10, "Y": 0, "Z": {z}}}, "node_id": 1, "is_grounded": 0}},
                {{"point": {{"X": 0, "Y": 10, "Z": 10}}, "node_id": 2, "is_grounded": 0}}],
  "element_list": [{elements}]}}
"#
        )
        .into_bytes()
    };
    v.push(Bad { name: "frame_extent_overflows.json", bytes: frame(r#"{"end_node_ids": [0, 1]}"#, "1e200"), want: &["too large to measure"], by: Refused::Mesh });
    let mut add = |name: &'static str, bytes: Vec<u8>, want: &'static [&'static str]| v.push(Bad { name, bytes, want, by: Refused::Reader });
    add(
        "frame_missing_node.json",
        frame(r#"{"end_node_ids": [0, 1]}, {"end_node_ids": [1, 2]}, {"end_node_ids": [2, 17]}"#, "10"),
        &["element_list[2]", "node 17"],
    );
    add("frame_bad_point.json", frame(r#"{"end_node_ids": [0, 1]}"#, r#""ten""#), &["node_list[1]", "point.Z"]);

    // Empty files and random bytes with each extension.
    for (name, _) in [("empty.obj", 0), ("empty.stl", 0), ("empty.3mf", 0), ("empty.glb", 0), ("empty.gltf", 0), ("empty.json", 0)] {
        add(name, Vec::new(), &[]);
    }
    for (k, name) in ["random.obj", "random.stl", "random.3mf", "random.glb", "random.gltf", "random.json"].into_iter().enumerate() {
        add(name, noise(512, 7 + k as u64), &[]);
    }

    // More reader errors: a cut 3MF package, a data URI shorter than its buffer.
    let whole = threemf(&model(&format!(r#"<resources><object id="1"><mesh>{TETRA}<triangles><triangle v1="0" v2="1" v3="2"/></triangles></mesh></object></resources><build><item objectid="1"/></build>"#)));
    add("3mf_truncated_zip.3mf", whole[..whole.len() * 2 / 3].to_vec(), &["zip"]);
    let mut short = square_gltf_doc(Some(&format!("data:application/octet-stream;base64,{}", base64_encode(&[0u8; 30]))));
    short["buffers"][0]["byteLength"] = json!(60);
    add("gltf_buffer_too_short.gltf", serde_json::to_vec_pretty(&short).unwrap(), &["buffer 0", "declares 60 bytes but has 30"]);

    // Read, then refused by WireMesh::try_new.
    let mut add_mesh = |name: &'static str, bytes: &[u8], want: &'static [&'static str]| v.push(Bad { name, bytes: bytes.to_vec(), want, by: Refused::Mesh });
    add_mesh("obj_nan_vertex.obj", b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", &["vertex 0 has a non-finite coordinate"]);
    add_mesh("obj_overflowing_vertex.obj", b"v 0 0 0\nv 1e400 0 0\nv 0 1 0\nf 1 2 3\n", &["vertex 1 has a non-finite coordinate"]);
    add_mesh("obj_only_degenerate_faces.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 0 0\nf 1 2 3\nf 1 4 2\n", &["the mesh is empty: no edges"]);
    let point = [[1.0f32, 2.0, 3.0]; 3];
    add_mesh("stl_facet_at_one_point.stl", &stl_binary(&point), &["the mesh is empty"]);
    v.push(Bad {
        name: "obj_kilometres_wide.obj",
        bytes: b"v 0 0 0\nv 2e7 0 0\nv 0 1e7 0\nf 1 2 3\n".to_vec(),
        want: &["the placed model measures 20000000 x 0 x 10000000 mm, more than 1000000 mm along an axis"],
        by: Refused::Place,
    });

    // Schedules: JSON.
    let good = tetra_schedule().to_json();
    let mut add_sched = |name: &'static str, bytes: Vec<u8>, want: &'static [&'static str]| v.push(Bad { name, bytes, want, by: Refused::Schedule });
    let edit = |from: &str, to: &str| -> Vec<u8> {
        assert!(good.contains(from), "{from}");
        good.replacen(from, to, 1).into_bytes()
    };
    add_sched("sched_wrong_version.json", edit("\"version\": 1", "\"version\": 2"), &["not a wireplan-schedule version 1 document", "version 2"]);
    add_sched("sched_version_past_u32.json", edit("\"version\": 1", "\"version\": 4294967297"), &["version 4294967297"]);
    add_sched("sched_wrong_format.json", edit("\"wireplan-schedule\"", "\"wireplan-schedul\""), &["format \"wireplan-schedul\""]);
    add_sched("sched_step_edge_out_of_range.json", edit("\"edge\": 5", "\"edge\": 9"), &["step 5 refers to edge 9, but there are only 6"]);
    add_sched("sched_step_vertex_out_of_range.json", edit("\"to\": 3", "\"to\": 40"), &["refers to vertex 40, but there are only 4"]);
    add_sched("sched_edge_vertex_out_of_range.json", edit("[\n    [\n      0,\n      1\n    ]", "[\n    [\n      0,\n      7\n    ]"), &["edge 0 refers to vertex 7"]);
    add_sched("sched_face_vertex_out_of_range.json", edit("\"faces\": [\n    [\n      0", "\"faces\": [\n    [\n      12"), &["face 0 refers to vertex 12"]);
    add_sched("sched_unprinted_out_of_range.json", edit("\"unprinted\": []", "\"unprinted\": [{\"edge\": 6, \"reason\": \"none\"}]"), &["unprinted entry 0 refers to edge 6"]);
    add_sched("sched_nan_orientation.json", edit("\"orientation\": [\n        0.0,", "\"orientation\": [\n        \"NaN\","), &["not a schedule", "invalid type: string \"NaN\""]);
    add_sched("sched_infinite_vertex.json", edit("\"vertices\": [\n    [\n      0.0", "\"vertices\": [\n    [\n      1e999"), &["not a schedule", "number out of range"]);
    add_sched("sched_negative_index.json", edit("\"edge\": 5", "\"edge\": -1"), &["not a schedule", "invalid value: integer `-1`"]);
    add_sched("sched_bad_status.json", edit("\"status\": \"complete\"", "\"status\": \"done\""), &["not a schedule", "unknown variant `done`"]);
    add_sched("sched_missing_printer.json", edit("\"printer\": {", "\"not_the_printer\": {"), &["not a schedule", "missing field `printer`"]);
    add_sched("sched_truncated.json", good.as_bytes()[..good.len() / 2].to_vec(), &["not a schedule", "EOF while parsing"]);
    add_sched("sched_not_an_object.json", b"[\"wireplan-schedule\", 1]\n".to_vec(), &["format \"\", version 0"]);
    let deep = format!("{}{}", "[".repeat(300), "]".repeat(300));
    add_sched("sched_deep_nesting.json", edit("\"units\": \"mm\"", &format!("\"units\": \"mm\", \"deep\": {deep}")), &["not a schedule", "recursion limit exceeded"]);
    let mut latin1 = good.clone().into_bytes();
    latin1.splice(2..2, [0xe9u8, 0xff]);
    add_sched("sched_not_utf8.json", latin1, &["neither UTF-8 JSON nor a 3MF package"]);

    // Schedules: annotated 3MF (the lattice read back and compared with the embedded JSON).
    let a3mf = wireplan::output::annotated_3mf_bytes(&tetra_schedule()).unwrap();
    let part = io::SCHEDULE_PART;
    add_sched("a3mf_truncated.3mf", a3mf[..a3mf.len() / 2].to_vec(), &["zip"]);
    let moved = repackage(&a3mf, |name, data| (name == part).then(|| String::from_utf8(data.to_vec()).unwrap().replacen("5.773502691896258", "6.5", 1).into_bytes()));
    add_sched("a3mf_vertex_moved.3mf", moved, &["the beam lattice disagrees with the embedded schedule", "vertex 3"]);
    let extra = repackage(&a3mf, |name, data| {
        (name == "3D/3dmodel.model").then(|| String::from_utf8(data.to_vec()).unwrap().replacen("</b:beams>", r#"<b:beam v1="0" v2="3"/></b:beams>"#, 1).into_bytes())
    });
    add_sched("a3mf_extra_beam.3mf", extra, &["the beam lattice disagrees with the embedded schedule", "7 beams, the schedule has 6 edges"]);
    let version = repackage(&a3mf, |name, data| (name == part).then(|| String::from_utf8(data.to_vec()).unwrap().replacen("\"version\": 1", "\"version\": 2", 1).into_bytes()));
    add_sched("a3mf_schedule_wrong_version.3mf", version, &["zip entry Metadata/wireplan-schedule.json", "version 2"]);
    let step = repackage(&a3mf, |name, data| (name == part).then(|| String::from_utf8(data.to_vec()).unwrap().replacen("\"edge\": 5", "\"edge\": 9", 1).into_bytes()));
    add_sched("a3mf_schedule_step_out_of_range.3mf", step, &["zip entry Metadata/wireplan-schedule.json", "step 5 refers to edge 9"]);
    let not_json = repackage(&a3mf, |name, _| (name == part).then(|| b"{\"format\": \"wireplan-schedule\", \"version\": 1,".to_vec()));
    add_sched("a3mf_schedule_not_json.3mf", not_json, &["zip entry Metadata/wireplan-schedule.json", "not a schedule"]);
    let not_utf8 = repackage(&a3mf, |name, _| (name == part).then(|| vec![0xff, 0xfe, b'{', b'}']));
    add_sched("a3mf_schedule_not_utf8.3mf", not_utf8, &["zip entry Metadata/wireplan-schedule.json", "not UTF-8"]);
    add_sched("a3mf_no_schedule.3mf", wireplan::output::core_3mf_bytes(&tetra_schedule()).unwrap(), &["without an embedded wireplan schedule"]);
    v
}

/// Standard base64 (the crate's own dependency is not visible to tests).
fn base64_encode(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in bytes.chunks(3) {
        let n = (u32::from(c[0]) << 16) | (u32::from(*c.get(1).unwrap_or(&0)) << 8) | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                out.push(A[(n >> (18 - 6 * k)) as usize & 63] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// A tetrahedron standing on the platform, printed completely: base edges first, then
/// the three edges up to the apex (not judged here; `check` may find collisions).
pub(crate) fn tetra_schedule() -> Schedule {
    let h = 3f64.sqrt();
    let vertices = vec![[0.0, 0.0, 0.0], [20.0, 0.0, 0.0], [10.0, 10.0 * h, 0.0], [10.0, 10.0 / h, 20.0 * (2.0f64 / 3.0).sqrt()]];
    let edges = vec![[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]];
    let faces = vec![vec![0, 2, 1], vec![0, 1, 3], vec![1, 2, 3], vec![2, 0, 3]];
    let mut s = Schedule::new(Status::Complete, Printer::default(), vertices, edges, faces);
    let up = [0.0, 0.0, 1.0];
    for (k, (edge, from, to, strip)) in [(0, 0, 1, 0), (3, 1, 2, 0), (1, 2, 0, 0), (2, 0, 3, 1), (4, 1, 3, 2), (5, 2, 3, 3)].into_iter().enumerate() {
        // Tilted for the last three, so that poses and C turns are exercised; a plan that
        // `check` accepts, so that its G-code (a fuzz seed) has safe moves.
        let orientation = match k {
            0..=2 => up,
            4 => [0.0, -0.6, 0.8],
            _ => [0.0, 0.6, 0.8],
        };
        s.steps.push(Step { edge, from, to, orientation, strip, platform: Default::default() });
    }
    wireplan::machine::assign_poses(&mut s);
    s.source = Some("generated tetrahedron (tests/readers.rs)".into());
    s
}

/// A zip package with entries replaced by `edit(name, bytes)` where it returns `Some`.
fn repackage(zip_bytes: &[u8], edit: impl Fn(&str, &[u8]) -> Option<Vec<u8>>) -> Vec<u8> {
    use std::io::Read;
    let mut z = zip::ZipArchive::new(Cursor::new(zip_bytes)).unwrap();
    let mut entries: Vec<(String, Vec<u8>)> = Vec::new();
    for i in 0..z.len() {
        let mut f = z.by_index(i).unwrap();
        let mut data = Vec::new();
        f.read_to_end(&mut data).unwrap();
        let name = f.name().to_string();
        let data = edit(&name, &data).unwrap_or(data);
        entries.push((name, data));
    }
    let refs: Vec<(&str, &[u8])> = entries.iter().map(|(n, d)| (n.as_str(), d.as_slice())).collect();
    package(&refs, zip::CompressionMethod::Deflated)
}

/// The fuzz seeds in tests/data/seeds/: small good files of every format, and the
/// tetrahedron plan's G-code for `simulate` (fuzz/seed.sh copies them, with the other test
/// data, into the corpus).
pub(crate) fn seed_files() -> Vec<(&'static str, Vec<u8>)> {
    let s = tetra_schedule();
    let tris: Vec<[usize; 3]> = s.faces.iter().map(|f| [f[0], f[1], f[2]]).collect();
    let positions: Vec<DVec3> = s.vertices.iter().map(|v| DVec3::from(*v)).collect();
    let points = unshared(&positions, &tris);
    let model = format!(
        r#"{MODEL_OPEN}<resources><object id="1">{}</object><object id="2"><components><component objectid="1" transform="1 0 0 0 1 0 0 0 1 0 0 5"/></components></object></resources><build><item objectid="2" transform="2 0 0 0 2 0 0 0 2 0 0 0"/></build></model>"#,
        mesh_xml(&positions, &tris, &[[0, 3]])
    );
    let uri = format!("data:application/octet-stream;base64,{}", base64_encode(&square_bin()));
    let a3mf = wireplan::output::annotated_3mf_bytes(&s).unwrap();
    // The annotated target's split form: model XML, a NUL, the schedule JSON.
    let mut split = Vec::new();
    {
        use std::io::Read;
        let mut z = zip::ZipArchive::new(Cursor::new(&a3mf[..])).unwrap();
        for name in ["3D/3dmodel.model", io::SCHEDULE_PART] {
            z.by_name(name).unwrap().read_to_end(&mut split).unwrap();
            split.push(0);
        }
        split.pop();
    }
    vec![
        ("tetra.obj", b"# tetrahedron with a quad cap and a free line
v 0 0 0
v 20 0 0
v 10 17.3 0
v 10 5.8 16.3
v 10 5.8 30
f 1 3 2
f 1 2 4
f 2 3 4
f 3 1 4
l 4 5
".to_vec()),
        ("tetra.stl", stl_binary(&points)),
        ("tetra_ascii.stl", stl_ascii(&points).into_bytes()),
        ("square.glb", square_glb(false, true)),
        ("square.gltf", serde_json::to_vec_pretty(&square_gltf_doc(Some(&uri))).unwrap()),
        ("tetra.3mf", threemf(&model)),
        ("tetra.model", model.into_bytes()),
        ("tetra.plan.json", s.to_json().into_bytes()),
        ("tetra.plan.3mf", a3mf),
        ("tetra.plan.split", split),
        ("tetra.gcode", wireplan::output::gcode_text(&s).unwrap().into_bytes()),
    ]
}

/// The square's buffer: four f32 positions and six u16 indices.
fn square_bin() -> Vec<u8> {
    let mut bin = Vec::new();
    for p in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in p {
            bin.extend(c.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend(i.to_le_bytes());
    }
    bin
}

#[test]
fn seed_files_match_generator() {
    let dir = data("seeds");
    let seeds = seed_files();
    if std::env::var_os("WIREPLAN_WRITE_SEEDS").is_some() {
        std::fs::create_dir_all(&dir).unwrap();
        for (name, bytes) in &seeds {
            std::fs::write(dir.join(name), bytes).unwrap();
        }
    }
    for (name, bytes) in &seeds {
        assert_eq!(&std::fs::read(dir.join(name)).unwrap_or_default(), bytes, "{name} differs from seed_files(); regenerate with WIREPLAN_WRITE_SEEDS=1");
    }
    // Every seed reads without error.
    for (name, bytes) in &seeds {
        let path = dir.join(name);
        if name.ends_with(".plan.json") || name.ends_with(".plan.3mf") {
            let s = io::read_schedule_bytes(bytes, &path, &ReadLimits::default()).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(s, tetra_schedule(), "{name}");
        } else if name.ends_with(".gcode") {
            let r = wireplan::simulate::simulate_text(std::str::from_utf8(bytes).unwrap(), &tetra_schedule()).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(r.extrusions, tetra_schedule().steps.len());
        } else if !name.ends_with(".model") && !name.ends_with(".split") {
            let (raw, _) = io::read_mesh_bytes(bytes, &path, &ReadLimits::default()).unwrap_or_else(|e| panic!("{e}"));
            WireMesh::try_new(raw).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }
}

#[test]
fn bad_files_match_generator() {
    let dir = data("bad");
    let bad = bad_files();
    if std::env::var_os("WIREPLAN_WRITE_BAD").is_some() {
        std::fs::create_dir_all(&dir).unwrap();
        for b in &bad {
            std::fs::write(dir.join(b.name), &b.bytes).unwrap();
        }
    }
    let mut committed: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n != "README.md")
        .collect();
    committed.sort();
    let mut generated: Vec<String> = bad.iter().map(|b| b.name.to_string()).collect();
    generated.sort();
    assert_eq!(committed, generated, "tests/data/bad/ differs from bad_files(); regenerate with WIREPLAN_WRITE_BAD=1");
    for b in &bad {
        assert_eq!(std::fs::read(dir.join(b.name)).unwrap(), b.bytes, "{} differs from bad_files(); regenerate with WIREPLAN_WRITE_BAD=1", b.name);
    }
}

/// The error a bad file gets from the stage that refuses it, with the file named as
/// `wireplan` names it (`WireMesh::try_new` does not know the file).
pub(crate) fn bad_error(b: &Bad) -> String {
    let path = data("bad").join(b.name);
    let r = std::panic::catch_unwind(|| match b.by {
        Refused::Reader => io::read_mesh(&path, &ReadLimits::default()).err().map(|e| e.to_string()),
        Refused::Mesh => {
            let (raw, _) = io::read_mesh(&path, &ReadLimits::default()).unwrap_or_else(|e| panic!("{}: refused by the reader, not by the mesh: {e}", b.name));
            WireMesh::try_new(raw).err().map(|e| format!("{}: invalid mesh: {e}", path.display()))
        }
        Refused::Place => {
            let (raw, format) = io::read_mesh(&path, &ReadLimits::default()).unwrap_or_else(|e| panic!("{}: refused by the reader: {e}", b.name));
            let unit_mm = raw.unit_mm.unwrap_or(1.0);
            let (m, _) = WireMesh::try_new(raw).unwrap_or_else(|e| panic!("{}: refused by the mesh: {e}", b.name));
            let opts = wireplan::PlaceOptions { up: format.default_up(), extra_rotation: glam::DMat3::IDENTITY, unit_mm, height_mm: None };
            wireplan::place(&m, &opts).err().map(|e| format!("{}: cannot place the model: {e}", path.display()))
        }
        Refused::Schedule => io::read_schedule(&path).err().map(|e| e.to_string()),
    });
    match r {
        Ok(Some(e)) => e,
        Ok(None) => panic!("{}: accepted by the stage that must refuse it ({:?})", b.name, b.by),
        Err(_) => panic!("{}: the {:?} stage panicked", b.name, b.by),
    }
}

#[test]
fn bad_files_are_errors_naming_file_and_place() {
    for b in bad_files() {
        let path = data("bad").join(b.name);
        let e = bad_error(&b);
        assert!(e.contains(&path.display().to_string()), "{}: {e}", b.name);
        for w in b.want {
            assert!(e.contains(w), "{}: wanted `{w}` in: {e}", b.name);
        }
        assert!(!e.ends_with('.'), "{}: {e}", b.name);
    }
}

#[test]
fn zip_bomb_is_stopped_by_the_entry_limit() {
    let path = data("bad/3mf_bomb_actual.3mf");
    let limits = ReadLimits { max_entry_bytes: 1 << 20, ..ReadLimits::default() };
    let e = io::read_mesh(&path, &limits).unwrap_err();
    assert!(matches!(e.kind, ReadErrorKind::TooLarge(_)), "{e}");
    assert!(e.to_string().contains("decompresses to more than 1048576 bytes (its header said 1000)"), "{e}");
}

#[test]
fn cli_info_fails_on_bad_files_naming_them() {
    for b in bad_files().into_iter().filter(|b| b.by != Refused::Schedule) {
        let path = data("bad").join(b.name);
        let out = wireplan().arg("info").arg(&path).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {stderr}", b.name);
        assert!(stderr.contains(&path.display().to_string()), "{}: {stderr}", b.name);
        assert!(!stderr.contains("panicked"), "{}: {stderr}", b.name);
    }
}

// ---------------------------------------------------------------------------------
// No input makes a reader panic.

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    const MODEL_SEED: usize = 6;

    fn seeds() -> &'static [(&'static str, Vec<u8>)] {
        static SEEDS: std::sync::OnceLock<Vec<(&'static str, Vec<u8>)>> = std::sync::OnceLock::new();
        SEEDS.get_or_init(make_seeds)
    }

    fn make_seeds() -> Vec<(&'static str, Vec<u8>)> {
        let (p, t) = bunny();
        let few: Vec<[usize; 3]> = t.iter().take(6).copied().collect();
        let points = unshared(&p, &few);
        let (doc, bin) = gltf_doc(&points, None);
        let model = format!(r#"{MODEL_OPEN}<resources><object id="1">{}</object></resources><build><item objectid="1" transform="1 0 0 0 1 0 0 0 1 0 0 0"/></build></model>"#, mesh_xml(&p[..30], &[[0, 1, 2], [2, 3, 4]], &[[5, 6]]));
        vec![
            ("f.glb", glb(&doc, Some(&bin))),
            ("f.3mf", threemf(&model)),
            ("f.stl", stl_binary(&points)),
            ("f.stl", stl_ascii(&points).into_bytes()),
            ("f.json", std::fs::read(data("frames/four-frame.json")).unwrap()),
            ("f.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nl 1 3\n".to_vec()),
            // Mutated before packaging, so the XML parser sees the edits.
            ("f.3mf", model.into_bytes()),
        ]
    }

    fn read(name: &str, bytes: &[u8]) {
        if let Ok((raw, _)) = io::read_mesh_bytes(bytes, Path::new(name), &ReadLimits::default()) {
            let _ = WireMesh::try_new(raw);
        }
    }

    proptest! {
        // More cases: WIREPLAN_FUZZ_CASES=100000.
        #![proptest_config(ProptestConfig {
            cases: std::env::var("WIREPLAN_FUZZ_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(500),
            failure_persistence: None,
            ..ProptestConfig::default()
        })]

        #[test]
        fn mutated_files_never_panic(which in 0usize..7, edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8), cut in any::<prop::sample::Index>()) {
            let (name, seed) = &seeds()[which];
            let mut bytes = seed.clone();
            for (at, b) in &edits {
                let k = at.index(bytes.len());
                bytes[k] = *b;
            }
            let k = cut.index(bytes.len());
            if which == MODEL_SEED {
                read(name, &threemf_bytes(&bytes));
                read(name, &threemf_bytes(&bytes[..k]));
            } else {
                read(name, &bytes);
                read(name, &bytes[..k]);
            }
        }
    }
}
