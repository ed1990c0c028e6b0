//! Robustness (issue 10): every bad file through every command that takes a file (a
//! non-zero exit, the file named, no output left), the resource limits and their flags,
//! glTF buffers only beside the file, Ctrl-C during the collision stage, and the
//! degenerate geometry real exports contain, each handled or refused with a reason.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use glam::{DMat3, DVec3};
use serde_json::Value;
use wireplan::collide::CollideOptions;
use wireplan::io::{self, ReadErrorKind, ReadLimits};
use wireplan::plan::PlanOptions;
use wireplan::recover::{plan_recovering, RecoverOptions};
use wireplan::{check_schedule, CheckReport, PlaceOptions, Printer, RawMesh, Schedule, Status, UpAxis, WireMesh};

use crate::readers::{bad_files, data, square_gltf_doc, temp_dir, Refused};

fn wireplan() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wireplan"))
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

// ---------------------------------------------------------------------------------
// Bad files through every command.

/// The commands of `wireplan --help` that take a file, with every output they can write
/// sent into `out`. `true` for the commands that read a mesh (the others read a
/// schedule or, for `printer --check`, a profile).
fn commands(file: &Path, out: &Path) -> Vec<(&'static str, bool, Vec<std::ffi::OsString>)> {
    let o = |name: &str| out.join(name).into_os_string();
    let f = file.as_os_str().to_owned();
    vec![
        ("info", true, vec!["info".into(), f.clone()]),
        ("collide", true, vec!["collide".into(), "-q".into(), f.clone()]),
        (
            "plan",
            true,
            vec!["plan".into(), "-q".into(), f.clone(), "-o".into(), o("p.json"), "--gcode".into(), o("p.gcode"), "--3mf".into(), o("p.3mf"), "--3mf-core".into(), o("c.3mf"), "--html".into(), o("p.html")],
        ),
        ("compare", true, vec!["compare".into(), f.clone(), "--samples".into(), "50".into(), "--write-stl".into(), o("m.stl")]),
        ("check", false, vec!["check".into(), f.clone()]),
        ("simulate", false, vec!["simulate".into(), f.clone(), "--plan".into(), f.clone()]),
        ("gcode", false, vec!["gcode".into(), f.clone(), "-o".into(), o("g.gcode")]),
        ("export", false, vec!["export".into(), f.clone(), "--3mf".into(), o("e.3mf"), "--3mf-core".into(), o("e-core.3mf")]),
        ("render", false, vec!["render".into(), f.clone(), "-o".into(), o("r.svg"), "--html".into(), o("r.html")]),
        ("printer --check", false, vec!["printer".into(), "--check".into(), f]),
    ]
}

#[test]
fn wireplan_help_lists_the_commands_tested() {
    let out = wireplan().arg("--help").output().unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    let listed: Vec<&str> = help
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter(|l| !l.starts_with("   "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .collect();
    // `example` writes a generated mesh and reads no file.
    assert_eq!(listed, ["info", "plan", "collide", "check", "simulate", "gcode", "export", "render", "example", "compare", "printer"], "{help}");
}

#[test]
fn every_bad_file_fails_every_command_leaving_no_output() {
    let bad = bad_files();
    assert!(bad.len() >= 40, "{} bad files", bad.len());
    let root = temp_dir("robust-bad");
    // Bad schedules whose 3MF geometry is a valid mesh: mesh commands may read them.
    let mut valid_meshes = Vec::new();
    let jobs: Vec<(usize, &crate::readers::Bad)> = bad.iter().enumerate().collect();
    let failures: Vec<String> = std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .chunks(jobs.len().div_ceil(2))
            .map(|chunk| {
                let root = root.clone();
                scope.spawn(move || {
                    let mut failures = Vec::new();
                    let mut valid = Vec::new();
                    for &(k, b) in chunk {
                        let path = data("bad").join(b.name);
                        let mesh_ok = b.by == Refused::Schedule
                            && io::read_mesh(&path, &ReadLimits::default()).ok().and_then(|(raw, _)| WireMesh::try_new(raw).ok()).is_some();
                        if mesh_ok {
                            valid.push(b.name);
                        }
                        for (name, reads_mesh, args) in commands(&path, &root.join(k.to_string())) {
                            if reads_mesh && mesh_ok {
                                continue;
                            }
                            let out = root.join(k.to_string());
                            std::fs::create_dir_all(&out).unwrap();
                            let r = wireplan().args(&args).stdin(Stdio::null()).output().unwrap();
                            let stderr = String::from_utf8_lossy(&r.stderr);
                            let left = files_in(&out);
                            if r.status.success() || !stderr.contains(&path.display().to_string()) || stderr.contains("panicked") || !left.is_empty() {
                                failures.push(format!("{} | wireplan {name}: exit {:?}, outputs left {left:?}, stderr: {stderr}", b.name, r.status.code()));
                            }
                            let _ = std::fs::remove_dir_all(&out);
                        }
                    }
                    (failures, valid)
                })
            })
            .collect();
        let mut all = Vec::new();
        for h in handles {
            let (f, v) = h.join().unwrap();
            all.extend(f);
            valid_meshes.extend(v);
        }
        all
    });
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
    valid_meshes.sort_unstable();
    assert!(valid_meshes.iter().all(|n| n.starts_with("a3mf_")), "{valid_meshes:?}");
    assert_eq!(valid_meshes.len(), 7, "{valid_meshes:?}");
    let _ = std::fs::remove_dir_all(&root);
}

// ---------------------------------------------------------------------------------
// Resource limits, each with its flag.

fn info(args: &[&str], file: &Path) -> (Option<i32>, String) {
    let out = wireplan().arg("info").args(args).arg(file).output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn limits_refuse_with_a_clear_error_and_flags_raise_them() {
    let bunny = data("meshes/bunny_quad_im60.obj");
    let cases: [(&[&str], &str); 3] = [
        (&["--max-file-mb", "0"], "too large: 11369 bytes, over the limit of 0 (raise it with --max-file-mb)"),
        (&["--max-vertices", "100"], "too large: more than 100 vertices (raise it with --max-vertices)"),
        (&["--max-edges", "100"], "too large: 468 edges, over the limit of 100 (raise it with --max-edges)"),
    ];
    for (args, want) in cases {
        let (code, stderr) = info(args, &bunny);
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(&bunny.display().to_string()) && stderr.contains(want), "{args:?}: {stderr}");
    }
    let (code, stderr) = info(&["--max-file-mb", "1", "--max-vertices", "236", "--max-edges", "468"], &bunny);
    assert_eq!(code, Some(0), "{stderr}");

    // A model 20 km wide is refused by placement; --height rescales it.
    let wide = data("bad/obj_kilometres_wide.obj");
    let (code, stderr) = info(&[], &wide);
    assert!(code == Some(2) && stderr.contains("more than 1000000 mm along an axis: are the units right? (--height rescales it)"), "{stderr}");
    let (code, stderr) = info(&["--height", "50"], &wide);
    assert_eq!(code, Some(0), "{stderr}");

    // A zip entry that inflates past the limit (3 MiB of zeros behind a 1000-byte header).
    let bomb = data("bad/3mf_bomb_actual.3mf");
    let (code, stderr) = info(&["--max-entry-mb", "1"], &bomb);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("zip entry 3D/3dmodel.model: too large: decompresses to more than 1048576 bytes (its header said 1000)"), "{stderr}");
    let (_, stderr) = info(&["--max-entry-mb", "4"], &bomb);
    assert!(!stderr.contains("too large"), "{stderr}");

    // XML depth: 80 nested elements are refused at the default 64 and read at 100.
    let deep = data("bad/3mf_deep_xml.3mf");
    let (_, stderr) = info(&[], &deep);
    assert!(stderr.contains("too large: XML nested deeper than 64 elements"), "{stderr}");
    let (_, stderr) = info(&["--max-xml-depth", "10"], &deep);
    assert!(stderr.contains("nested deeper than 10"), "{stderr}");
    let (code, stderr) = info(&["--max-xml-depth", "100"], &deep);
    assert!(code == Some(2) && !stderr.contains("nested deeper") && stderr.contains("no <build> element"), "{stderr}");
}

#[test]
fn edge_limit_in_the_library() {
    let l = ReadLimits { max_edges: 5, ..ReadLimits::default() };
    let e = l.check_edges(6, Path::new("m.obj")).unwrap_err();
    assert!(matches!(e.kind, ReadErrorKind::TooLarge(_)));
    assert_eq!(e.to_string(), "m.obj: too large: 6 edges, over the limit of 5 (raise it with --max-edges)");
    assert!(l.check_edges(5, Path::new("m.obj")).is_ok());
}

#[test]
fn obj_face_and_vertex_counts_are_bounded_while_reading() {
    let limits = ReadLimits { max_vertices: 3, ..ReadLimits::default() };
    let text = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n";
    let e = io::read_obj_limited(text, Path::new("v.obj"), &limits).unwrap_err();
    assert_eq!(e.to_string(), "v.obj, line 4: too large: more than 3 vertices (raise it with --max-vertices)");
    // 8 elements per allowed vertex: 25 faces over 3 vertices are too many.
    let mut text = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    text += &"f 1 2 3\n".repeat(25);
    let e = io::read_obj_limited(text.as_bytes(), Path::new("f.obj"), &limits).unwrap_err();
    assert!(e.to_string().contains("line 28: too large: more than 24 faces and lines"), "{e}");
}

#[test]
fn gltf_external_buffers_only_beside_the_file() {
    let dir = temp_dir("robust-gltf");
    std::fs::create_dir_all(dir.join("model/sub")).unwrap();
    let mut bin = Vec::new();
    for p in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in p {
            bin.extend(c.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend(i.to_le_bytes());
    }
    for f in ["model/x.bin", "model/sub/x.bin", "x.bin"] {
        std::fs::write(dir.join(f), &bin).unwrap();
    }
    let read = |uri: &str| {
        let path = dir.join("model/m.gltf");
        std::fs::write(&path, serde_json::to_vec(&square_gltf_doc(Some(uri))).unwrap()).unwrap();
        io::read_mesh(&path, &ReadLimits::default()).map(|_| ()).map_err(|e| e.to_string())
    };
    for ok in ["x.bin", "sub/x.bin", "sub/../x.bin", "./x.bin", "sub%2Fx.bin"] {
        // `sub/../x.bin` stays beside the file but is refused all the same: any `..` is.
        let r = read(ok);
        if ok.contains("..") {
            assert!(r.as_ref().is_err_and(|e| e.contains("`..` leaves the glTF's directory")), "{ok}: {r:?}");
        } else {
            assert!(r.is_ok(), "{ok}: {r:?}");
        }
    }
    let refused = [
        ("../x.bin", "`..` leaves the glTF's directory"),
        ("%2e%2e/x.bin", "`..` leaves the glTF's directory"),
        ("sub/%2E%2E/%2E%2E/x.bin", "`..` leaves the glTF's directory"),
        ("..\\x.bin", "`..` leaves the glTF's directory"),
        ("/etc/passwd", "absolute path"),
        ("%2Fetc%2Fpasswd", "absolute path"),
        ("file:///etc/passwd", "URI scheme `file:`"),
        ("https://example.com/x.bin", "URI scheme `https:`"),
        ("C:/x.bin", "URI scheme `C:`"),
        ("x.bin?v=1", "query or fragment"),
    ];
    for (uri, want) in refused {
        let r = read(uri);
        assert!(r.as_ref().is_err_and(|e| e.contains(want) && e.contains("m.gltf, buffer 0")), "{uri}: {r:?}");
    }
    // A buffer file over the file-size limit is refused before it is read (the glTF
    // itself is already in memory here).
    let path = dir.join("model/m.gltf");
    let doc = serde_json::to_vec(&square_gltf_doc(Some("x.bin"))).unwrap();
    let e = io::read_mesh_bytes(&doc, &path, &ReadLimits { max_file_bytes: 60, ..ReadLimits::default() }).map(|_| ());
    assert!(e.is_ok(), "{e:?}");
    let e = io::read_mesh_bytes(&doc, &path, &ReadLimits { max_file_bytes: 59, ..ReadLimits::default() }).map(|_| ()).unwrap_err();
    assert!(matches!(e.kind, ReadErrorKind::TooLarge(_)) && e.to_string().contains("60 bytes, over the limit of 59"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------
// Ctrl-C.

/// A quad sphere big enough that its collision graph takes seconds.
fn big_sphere(dir: &Path) -> PathBuf {
    let (m, _) = WireMesh::try_new(wireplan::generate::quad_sphere(40, 40.0)).unwrap();
    let path = dir.join("big.obj");
    std::fs::write(&path, io::obj_text(&m, "quad sphere")).unwrap();
    path
}

/// Starts `wireplan args`, sends SIGINT after `after`, and returns the exit code, stderr
/// and the time from the signal to the exit.
fn interrupt(args: &[std::ffi::OsString], after: Duration) -> (Option<i32>, String, Duration) {
    let mut child = wireplan().args(args).stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    std::thread::sleep(after);
    assert!(child.try_wait().unwrap().is_none(), "wireplan finished before the signal: make the mesh bigger");
    let sent = Instant::now();
    let kill = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let deadline = sent + Duration::from_secs(10);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("wireplan did not stop within 10 s of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let took = sent.elapsed();
    let mut stderr = String::new();
    use std::io::Read;
    child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
    (status.code(), stderr, took)
}

#[cfg(unix)]
#[test]
fn sigint_during_the_collision_stage_exits_130_promptly_and_writes_nothing() {
    let dir = temp_dir("robust-sigint");
    let mesh = big_sphere(&dir);
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let o = |n: &str| out.join(n).into_os_string();
    let plan: Vec<std::ffi::OsString> = vec![
        "plan".into(),
        "-q".into(),
        mesh.clone().into_os_string(),
        "-o".into(),
        o("p.json"),
        "--gcode".into(),
        o("p.gcode"),
        "--3mf".into(),
        o("p.3mf"),
        "--html".into(),
        o("p.html"),
    ];
    let collide: Vec<std::ffi::OsString> = vec!["collide".into(), "-q".into(), "--json".into(), mesh.into_os_string()];
    for args in [plan, collide] {
        let (code, stderr, took) = interrupt(&args, Duration::from_millis(500));
        assert_eq!(code, Some(130), "{args:?}: {stderr}");
        assert_eq!(stderr.trim_end(), "wireplan: interrupted", "{args:?}");
        assert!(took < Duration::from_secs(2), "{args:?}: took {took:?} after SIGINT");
        assert_eq!(files_in(&out), Vec::<String>::new(), "{args:?}: outputs left");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_raised_cancel_flag_stops_plan_recovering() {
    let (m, _) = WireMesh::try_new(wireplan::generate::tetrahedron(30.0)).unwrap();
    let flag = std::sync::atomic::AtomicBool::new(true);
    let copts = CollideOptions { cancel: Some(&flag), ..Default::default() };
    let r = plan_recovering(&m, &place_opts(), &Printer::default(), &PlanOptions::default(), &RecoverOptions::default(), &copts);
    assert!(matches!(r, Err(wireplan::recover::RecoverError::Collide(wireplan::collide::CollideError::Interrupted))), "{:?}", r.map(|r| r.schedule.status));
}

// ---------------------------------------------------------------------------------
// Degenerate geometry.

fn place_opts() -> PlaceOptions {
    PlaceOptions { up: UpAxis::PosZ, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: None }
}

/// A square pyramid on the platform: base 0 1 2 3 at z = 0, apex 4.
fn pyramid() -> RawMesh {
    RawMesh {
        positions: vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(20.0, 0.0, 0.0),
            DVec3::new(20.0, 20.0, 0.0),
            DVec3::new(0.0, 20.0, 0.0),
            DVec3::new(10.0, 10.0, 14.0),
        ],
        faces: vec![vec![0, 3, 2, 1], vec![0, 1, 4], vec![1, 2, 4], vec![2, 3, 4], vec![3, 0, 4]],
        ..RawMesh::default()
    }
}

/// Plans as `wireplan plan` does and checks the result: every edge printed, or listed as
/// unprinted with a reason, and `check` finds no violation. Returns the mesh as
/// validated (not placed), the warnings, the schedule and the report.
fn plan_and_check(raw: RawMesh) -> (WireMesh, Vec<wireplan::Warning>, Schedule, CheckReport) {
    let (m, warnings) = WireMesh::try_new(raw).unwrap();
    let rec = plan_recovering(&m, &place_opts(), &Printer::default(), &PlanOptions::default(), &RecoverOptions::default(), &CollideOptions::default()).unwrap();
    let report = check_schedule(&rec.schedule);
    assert!(report.valid, "{:?}", report.violations);
    for u in &rec.schedule.unprinted {
        assert!(!u.reason.to_string().trim().is_empty(), "edge {} unprinted without a reason", u.edge);
    }
    assert_eq!(report.printed + rec.schedule.unprinted.len(), rec.schedule.edges.len());
    (m, warnings, rec.schedule, report)
}

fn kinds(w: &[wireplan::Warning]) -> Vec<&'static str> {
    w.iter().map(|w| w.kind.name()).collect()
}

#[test]
fn the_pyramid_plans_complete() {
    let (m, w, s, r) = plan_and_check(pyramid());
    assert!(w.is_empty(), "{w:?}");
    assert_eq!((m.vertices().len(), m.edges().len(), m.faces().len()), (5, 8, 5));
    assert!(r.complete && s.status == Status::Complete);
}

#[test]
fn duplicate_vertices_are_welded() {
    // Every face with its own copies of its corners, as STL and split-seam exports write.
    let p = pyramid();
    let mut raw = RawMesh::default();
    for f in &p.faces {
        let base = raw.positions.len();
        raw.positions.extend(f.iter().map(|&v| p.positions[v]));
        raw.faces.push((base..base + f.len()).collect());
    }
    // And copies a hair apart (well inside the relative weld tolerance).
    raw.positions[7] += DVec3::splat(1e-9);
    let (m, w, s, r) = plan_and_check(raw);
    assert_eq!((m.vertices().len(), m.edges().len()), (5, 8));
    assert_eq!(kinds(&w), ["welded-vertices"]);
    assert!(w[0].message.starts_with("11 duplicate vertices welded"), "{}", w[0].message);
    assert!(r.complete, "{:?}", s.unprinted);
}

#[test]
fn zero_area_faces_are_dropped_with_a_warning() {
    let mut raw = pyramid();
    // A sliver along the base edge 0-1 through its midpoint, and a face repeating a vertex.
    raw.positions.push(DVec3::new(10.0, 0.0, 0.0));
    raw.faces.push(vec![0, 5, 1]);
    raw.faces.push(vec![1, 2, 1, 4]);
    let (m, w, _, r) = plan_and_check(raw);
    assert_eq!((m.vertices().len(), m.edges().len(), m.faces().len()), (5, 8, 5));
    assert!(kinds(&w).contains(&"degenerate-face") && kinds(&w).contains(&"unused-vertices"), "{w:?}");
    assert!(w.iter().any(|w| w.message == "2 degenerate faces dropped (repeated vertices or zero area)"), "{w:?}");
    assert!(r.complete);
}

#[test]
fn t_junctions_are_reported_and_planned() {
    // The side 0-1-apex split at the midpoint of 0-1 while the base keeps the long edge:
    // vertex 5 lies inside edge 0-1, so strands 0-5 and 5-1 would be drawn over 0-1.
    let mut raw = pyramid();
    raw.positions.push(DVec3::new(10.0, 0.0, 0.0));
    raw.faces[1] = vec![0, 5, 4];
    raw.faces.push(vec![5, 1, 4]);
    let (m, w, s, _) = plan_and_check(raw);
    assert_eq!(m.edges().len(), 11);
    let t = w.iter().find(|w| w.kind == wireplan::WarningKind::TJunction).unwrap_or_else(|| panic!("no t-junction warning: {w:?}"));
    assert!(t.message.contains("1 vertex lies inside an edge"), "{}", t.message);
    // Handled: every edge printed, or unprinted with its reason (plan_and_check).
    assert!(s.steps.len() + s.unprinted.len() == 11);
}

#[test]
fn faces_over_the_same_vertices_are_reported_and_planned() {
    // The side 0-1-apex twice more: once as is, once flipped (back to back).
    let mut raw = pyramid();
    raw.faces.push(vec![0, 1, 4]);
    raw.faces.push(vec![4, 1, 0]);
    let (m, w, s, r) = plan_and_check(raw);
    assert_eq!((m.faces().len(), m.edges().len()), (7, 8));
    assert_eq!(kinds(&w), ["duplicate-face"]);
    assert!(w[0].message.starts_with("2 faces repeat the vertices of an earlier face"), "{w:?}");
    assert!(r.complete && s.steps.len() == 8);
    // Two quads sharing three vertices (a fold) are different faces: both kept.
    let raw = RawMesh {
        positions: vec![DVec3::new(0.0, 0.0, 0.0), DVec3::new(20.0, 0.0, 0.0), DVec3::new(20.0, 0.0, 15.0), DVec3::new(0.0, 0.0, 15.0), DVec3::new(10.0, 12.0, 15.0)],
        faces: vec![vec![0, 1, 2, 3], vec![0, 1, 2, 4]],
        ..RawMesh::default()
    };
    let (m, w, _, _) = plan_and_check(raw);
    assert_eq!((m.faces().len(), m.edges().len()), (2, 6));
    assert!(w.is_empty(), "{w:?}");
}

#[test]
fn non_manifold_edges_are_planned() {
    // A fin on the base edge 0-1: three faces share it.
    let mut raw = pyramid();
    raw.positions.push(DVec3::new(10.0, -10.0, 8.0));
    raw.faces.push(vec![0, 1, 5]);
    let (m, w, s, r) = plan_and_check(raw);
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(m.non_manifold_edges(), vec![m.edge_between(0, 1).unwrap()]);
    assert!(r.complete, "{:?}", s.unprinted);
}

#[test]
fn flipped_faces_plan_the_same() {
    let (_, _, s, _) = plan_and_check(pyramid());
    let mut raw = pyramid();
    raw.faces[2].reverse();
    raw.faces[0].reverse();
    let (_, w, flipped, r) = plan_and_check(raw);
    assert!(w.is_empty() && r.complete);
    assert_eq!(flipped.edges, s.edges);
    assert_eq!(flipped.steps, s.steps, "the print order does not depend on face orientation");
}

/// The pyramid, and beside it a second component `dz` above the platform.
fn two_components(dz: f64) -> RawMesh {
    let mut raw = pyramid();
    let base = raw.positions.len();
    for p in [DVec3::new(40.0, 0.0, dz), DVec3::new(55.0, 0.0, dz), DVec3::new(47.0, 10.0, dz + 12.0)] {
        raw.positions.push(p);
    }
    raw.faces.push(vec![base, base + 1, base + 2]);
    raw
}

#[test]
fn components_off_the_platform_are_reported_through_check() {
    let (m, _, s, r) = plan_and_check(two_components(0.0));
    assert_eq!(m.components().len(), 2);
    assert!(r.complete, "{:?}", s.unprinted);

    let (m, _, s, r) = plan_and_check(two_components(5.0));
    assert_eq!(m.components().len(), 2);
    assert_ne!(s.status, Status::Complete);
    assert!(r.valid && !r.complete);
    assert_eq!(s.unprinted.len(), 3);
    assert!(s.unprinted.iter().all(|u| u.reason == wireplan::schedule::Reason::OffPlatform), "{:?}", s.unprinted);
    assert_eq!(r.printed, 8);

    // The CLI: info counts the components, plan exits 3 and writes the partial plan,
    // check calls it valid but incomplete.
    let dir = temp_dir("robust-components");
    let (mesh, _) = WireMesh::try_new(two_components(5.0)).unwrap();
    let obj = dir.join("two.obj");
    std::fs::write(&obj, io::obj_text(&mesh, "two components")).unwrap();
    let out = wireplan().args(["info", "--json", "--up", "+z"]).arg(&obj).output().unwrap();
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["components"], 2);
    let plan = dir.join("two.plan.json");
    let out = wireplan().args(["plan", "--up", "+z"]).arg(&obj).arg("-o").arg(&plan).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{stderr}");
    assert!(stderr.contains("its component does not touch the platform"), "{stderr}");
    let out = wireplan().arg("check").arg(&plan).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("valid but incomplete"), "{stdout}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn vertices_exactly_at_the_platform_tolerance() {
    let tol = Printer::default().platform_tolerance_mm;
    // Two posts beside the pyramid: one starting exactly at the tolerance (on the
    // platform), one a hair above it (a component of its own, off the platform).
    let mut raw = pyramid();
    for (x, z) in [(30.0, tol), (40.0, tol + 1e-9)] {
        let base = raw.positions.len();
        raw.positions.push(DVec3::new(x, 0.0, z));
        raw.positions.push(DVec3::new(x, 0.0, 10.0));
        raw.lines.push([base, base + 1]);
    }
    let (m, _, s, r) = plan_and_check(raw);
    assert_eq!(m.vertices()[5].z, tol);
    assert_eq!(s.vertices[5][2], tol, "placement moved the vertex at the tolerance");
    let on = m.edge_between(5, 6).unwrap();
    let off = m.edge_between(7, 8).unwrap();
    assert!(s.steps.iter().any(|st| st.edge == on && st.from == 5), "the post at z = tolerance starts on the platform");
    assert_eq!(s.unprinted.iter().map(|u| (u.edge, u.reason.clone())).collect::<Vec<_>>(), [(off, wireplan::schedule::Reason::OffPlatform)]);
    assert!(r.valid);
    // The checker agrees at the boundary: a step from the vertex a hair above is unsupported.
    let mut forced = s.clone();
    let up = [0.0, 0.0, 1.0];
    forced.steps.push(wireplan::Step { edge: off, from: 7, to: 8, orientation: up, strip: 99, platform: Default::default() });
    forced.unprinted.clear();
    forced.status = Status::Complete;
    let r = check_schedule(&forced);
    assert!(r.violations.iter().any(|v| v.kind == wireplan::ViolationKind::Unsupported && v.edge == Some(off)), "{:?}", r.violations);
    assert_eq!(r.unsupported, 1);
}

mod soups {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        // More cases: WIREPLAN_SOUP_CASES=1000.
        #![proptest_config(ProptestConfig {
            cases: std::env::var("WIREPLAN_SOUP_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(40),
            failure_persistence: None,
            ..ProptestConfig::default()
        })]

        /// Polygon and line soups on a coarse integer grid (coincident, collinear and
        /// T-junction points are common) either fail validation or plan, and `check`
        /// accepts the plan with every edge printed or unprinted with a reason.
        #[test]
        fn random_soups_are_refused_or_planned_and_checked(
            points in prop::collection::vec((0..5i32, 0..5i32, 0..4i32), 3..9),
            faces in prop::collection::vec(prop::collection::vec(0usize..9, 3..5), 0..5),
            lines in prop::collection::vec((0usize..9, 0usize..9), 0..5),
        ) {
            let n = points.len();
            let raw = RawMesh {
                positions: points.iter().map(|&(x, y, z)| DVec3::new(f64::from(x), f64::from(y), f64::from(z)) * 6.0).collect(),
                faces: faces.iter().map(|f| f.iter().map(|&v| v % n).collect()).collect(),
                lines: lines.iter().map(|&(a, b)| [a % n, b % n]).collect(),
                ..RawMesh::default()
            };
            let Ok((m, _)) = WireMesh::try_new(raw) else { return Ok(()) };
            let rec = plan_recovering(&m, &place_opts(), &Printer::default(), &PlanOptions::default(), &RecoverOptions::default(), &CollideOptions::default()).unwrap();
            let report = check_schedule(&rec.schedule);
            prop_assert!(report.valid, "{:?}", report.violations);
            prop_assert!(rec.schedule.unprinted.iter().all(|u| !u.reason.to_string().is_empty()));
        }
    }
}

// ---------------------------------------------------------------------------------
// Fuzz regressions (tests/data/fuzz/).

#[test]
fn fuzz_regressions_pass_their_target() {
    let dir = data("fuzz");
    let mut seen = 0;
    for name in files_in(&dir).into_iter().filter(|n| n != "README.md") {
        seen += 1;
        let path = dir.join(&name);
        if name.starts_with("read_schedule-") {
            // As the schedule target runs it: read, check, then the writers; the G-code
            // writer refuses it with a reason (exit 2), it does not hang.
            let r = wireplan().arg("check").arg(&path).output().unwrap();
            assert!(matches!(r.status.code(), Some(0 | 1)), "{name}: {}", String::from_utf8_lossy(&r.stderr));
            let out = temp_dir(&format!("robust-fuzz-{seen}"));
            let r = wireplan().arg("gcode").arg(&path).arg("-o").arg(out.join("p.gcode")).output().unwrap();
            let err = String::from_utf8_lossy(&r.stderr);
            assert!(r.status.code() == Some(2) && err.contains("from the platform's centre, beyond 1000 mm"), "{name}: {err}");
            let _ = std::fs::remove_dir_all(&out);
            continue;
        }
        assert!(name.starts_with("read_frame-") || name.starts_with("read_obj-") || name.starts_with("read_stl-") || name.starts_with("read_gltf-") || name.starts_with("read_3mf-"), "{name}: unknown target");
        // As the mesh targets run it (fuzz/src/lib.rs).
        let (raw, format) = io::read_mesh(&path, &ReadLimits::default()).unwrap();
        let unit_mm = raw.unit_mm.unwrap_or(1.0);
        let (m, _) = WireMesh::try_new(raw).unwrap();
        let opts = PlaceOptions { up: format.default_up(), extra_rotation: DMat3::IDENTITY, unit_mm, height_mm: Some(40.0) };
        let (placed, _) = wireplan::place(&m, &opts).unwrap();
        let printer = Printer::default();
        let dirs = printer.orientations();
        let graph = wireplan::collide::collide(&placed, &printer, &dirs, &Default::default()).unwrap();
        let s = wireplan::plan::plan(&placed, &printer, &dirs, &graph, &Default::default());
        let report = check_schedule(&s);
        assert!(report.valid, "{name}: {:?}", report.violations);
        // And through the CLI.
        let out = temp_dir(&format!("robust-fuzz-{seen}"));
        let plan = out.join("p.json");
        let r = wireplan().args(["plan", "-q", "--height", "40"]).arg(&path).arg("-o").arg(&plan).output().unwrap();
        assert!(matches!(r.status.code(), Some(0 | 3)), "{name}: {}", String::from_utf8_lossy(&r.stderr));
        let r = wireplan().arg("check").arg(&plan).output().unwrap();
        assert_eq!(r.status.code(), Some(0), "{name}: {}", String::from_utf8_lossy(&r.stdout));
        let _ = std::fs::remove_dir_all(&out);
    }
    assert!(seen >= 1);
}

#[test]
fn grounded_vertices_above_the_platform_are_not_platform_vertices() {
    let path = data("fuzz/read_frame-grounded-above-platform.json");
    let out = wireplan().args(["info", "--json", "--height", "40"]).arg(&path).output().unwrap();
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["platform_vertices"], 1, "{v}");
    let w = v["warnings"].as_array().unwrap();
    assert!(
        w.iter().any(|w| w["kind"] == "grounded-above-platform" && w["message"].as_str().unwrap().starts_with("1 vertex marked grounded lies more than 5 mm above the platform")),
        "{w:?}"
    );
    // The shared Klein bottle has a grounded node 0.101 mm up: its plan now passes check.
    let dir = temp_dir("robust-klein");
    let plan = dir.join("k.json");
    let r = wireplan().args(["plan", "-q"]).arg(data("frames/klein_bottle.json")).arg("-o").arg(&plan).output().unwrap();
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let r = wireplan().arg("check").arg(&plan).output().unwrap();
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stdout));
    let _ = std::fs::remove_dir_all(&dir);
}
