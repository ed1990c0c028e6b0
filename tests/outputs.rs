//! The outputs for machines and tools, on the planned quad bunny and generated meshes:
//! G-code parsed back and inverted through the kinematics; the annotated 3MF read back into
//! the same schedule and opened by lib3mf in strict mode (tests/tools/lib3mf_check.py, see
//! `WIREPLAN_LIB3MF_PYTHON`); the SVG/PNG pictures, and the nodes coloured by the touch
//! compliance of a plan with `stiffness` (each dot against the values of `per_step`); the
//! HTML preview and its compliance checkbox in headless Chromium (see `WIREPLAN_CHROMIUM`).

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use glam::{DMat3, DMat4, DVec3};
use wireplan::collide::{collide, CollideOptions};
use wireplan::io::{self, ReadLimits};
use wireplan::plan::{plan, PlanOptions};
use wireplan::output::render::{render_html, render_png, render_svg, Colouring, View};
use wireplan::{generate, place, PlaceOptions, Printer, RawMesh, Schedule, Status, Step, UpAxis, WireMesh};

fn plan_raw(raw: RawMesh, up: UpAxis, height: Option<f64>, printer: &Printer, source: &str) -> Schedule {
    plan_raw_with(raw, up, height, printer, source, &PlanOptions::default())
}

fn plan_raw_with(raw: RawMesh, up: UpAxis, height: Option<f64>, printer: &Printer, source: &str, popts: &PlanOptions) -> Schedule {
    let (mesh, _) = WireMesh::try_new(raw).unwrap();
    let opts = PlaceOptions { up, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: height };
    let (mesh, _) = place(&mesh, &opts).unwrap();
    let dirs = printer.orientations();
    let g = collide(&mesh, printer, &dirs, &CollideOptions::default()).unwrap();
    let mut s = plan(&mesh, printer, &dirs, &g, popts);
    s.source = Some(source.to_string());
    s
}

/// The quad bunny at 80 mm with the default profile, planned with `popts`; complete.
fn plan_bunny(popts: &PlanOptions) -> Schedule {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes/bunny_quad_im60.obj");
    let (raw, _) = io::read_mesh(&path, &ReadLimits::default()).unwrap();
    let s = plan_raw_with(raw, UpAxis::PosY, Some(80.0), &Printer::default(), "bunny_quad_im60.obj", popts);
    assert_eq!(s.status, Status::Complete);
    s
}

/// The quad bunny at 80 mm with the default profile, as `wireplan plan` plans it.
fn bunny() -> &'static Schedule {
    static S: OnceLock<Schedule> = OnceLock::new();
    S.get_or_init(|| plan_bunny(&PlanOptions::default()))
}

/// The quad bunny planned with the paper's strips, which tilt the nozzle far and often
/// (the long strips keep it nearly vertical): for the tests of tilts and their limits.
fn tilted_bunny() -> &'static Schedule {
    static S: OnceLock<Schedule> = OnceLock::new();
    S.get_or_init(|| {
        let s = plan_bunny(&PlanOptions { strips: wireplan::plan::StripRule::Paper, ..PlanOptions::default() });
        assert!(s.steps.iter().any(|st| st.orientation[2] < 0.5), "the paper's strips tilt some strand beyond 60°");
        s
    })
}

/// The woven sticks of the paper's Figure 7 with a vertical-only nozzle, beside a free
/// post: infeasible, the post printed, the sticks unprinted, and no faces.
fn sticks() -> &'static Schedule {
    static S: OnceLock<Schedule> = OnceLock::new();
    S.get_or_init(|| {
        let p = Printer { max_tilt_deg: 0.0, orientation_count: 1, ..Printer::default() };
        let mut raw = generate::woven_sticks(2.0);
        let base = raw.positions.len();
        raw.positions.extend([DVec3::new(30.0, 0.0, 0.0), DVec3::new(30.0, 0.0, 6.0), DVec3::new(36.0, 0.0, 6.0)]);
        raw.lines.extend([[base, base + 1], [base + 1, base + 2]]);
        let s = plan_raw(raw, UpAxis::PosZ, None, &p, "woven_sticks");
        assert_eq!(s.status, Status::Infeasible);
        assert!(!s.unprinted.is_empty() && !s.steps.is_empty() && s.faces.is_empty());
        s
    })
}

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("outputs");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn wireplan() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wireplan"))
}

fn write_json(name: &str, s: &Schedule) -> PathBuf {
    let path = tmp(name);
    std::fs::write(&path, s.to_json()).unwrap();
    path
}

// ---------------------------------------------------------------------------------------
// G-code

/// One G-code move as parsed back: the words on the line and the modal state after it.
#[derive(Debug, Clone)]
struct Move {
    code: String,
    words: BTreeMap<char, f64>,
    text: String,
}

/// A small G-code reader: strips `;` comments, splits words, parses numbers strictly (no
/// exponent, three decimals on X Y Z E and the rotary axes).
fn parse_gcode(text: &str, b_axis: char, c_axis: char) -> Vec<Move> {
    let mut out = Vec::new();
    for line in text.lines() {
        let code_part = line.split(';').next().unwrap().trim();
        if code_part.is_empty() {
            continue;
        }
        let mut parts = code_part.split_whitespace();
        let code = parts.next().unwrap().to_string();
        let mut words = BTreeMap::new();
        for w in parts {
            let letter = w.chars().next().unwrap();
            let num = &w[1..];
            assert!(!num.contains(['e', 'E']), "exponent in {line:?}");
            assert_ne!(num, "-0.000", "negative zero in {line:?}");
            if "XYZE".contains(letter) || letter == b_axis || letter == c_axis {
                let decimals = num.split_once('.').map(|(_, d)| d.len());
                assert_eq!(decimals, Some(3), "{letter} needs three decimals in {line:?}");
            }
            words.insert(letter, num.parse::<f64>().unwrap_or_else(|_| panic!("bad number in {line:?}")));
        }
        out.push(Move { code, words, text: line.to_string() });
    }
    out
}

/// The inverse kinematics, written here independently of `wireplan::machine`: machine
/// point m with axis values (B, C) is model point R(b, c)ᵀ (m − pivot), where b = B /
/// b_sign, c = C / c_sign and R = R_y(b)·R_z(c); the nozzle axis is R(b, c)ᵀ·Z.
fn inverse(p: &Printer, m: DVec3, b_val: f64, c_val: f64) -> (DVec3, DVec3) {
    let k = &p.kinematics;
    let (b, c) = ((b_val / k.b_sign).to_radians(), (c_val / k.c_sign).to_radians());
    let r = DMat3::from_rotation_y(b) * DMat3::from_rotation_z(c);
    (r.transpose() * (m - DVec3::from(k.pivot_mm)), r.transpose() * DVec3::Z)
}

/// Parses the G-code of `s` back and checks every rule; returns the extruding moves.
fn check_gcode(s: &Schedule, text: &str) {
    let k = &s.printer.kinematics;
    let (bl, cl) = (k.b_axis.chars().next().unwrap(), k.c_axis.chars().next().unwrap());
    let moves = parse_gcode(text, bl, cl);
    let (mut x, mut y, mut z, mut b, mut c) = (f64::NAN, f64::NAN, f64::NAN, 0.0, 0.0);
    let mut extrusions = Vec::new();
    let mut last_node_z: Option<f64> = None;
    let mut last_c: Option<f64> = None;
    for m in &moves {
        let w = &m.words;
        let turns = w.contains_key(&bl) || w.contains_key(&cl);
        if let Some(&bv) = w.get(&bl) {
            assert!(bv >= k.b_min_deg - 1e-9 && bv <= k.b_max_deg + 1e-9, "B outside the limits: {}", m.text);
        }
        if let Some(&cv) = w.get(&cl) {
            if let Some(prev) = last_c {
                assert!((cv - prev).abs() <= 180.0 + 1e-6, "C spins more than half a turn: {prev} -> {}", m.text);
            }
            last_c = Some(cv);
        }
        if turns {
            assert_eq!(m.code, "G0", "B/C change on a non-travel move: {}", m.text);
            assert!(!w.contains_key(&'E') && !w.contains_key(&'X') && !w.contains_key(&'Y') && !w.contains_key(&'Z'), "{}", m.text);
            if let Some(nz) = last_node_z {
                assert!(z >= nz + s.printer.gcode.lift_mm - 1.5e-3, "turned at Z {z}, not lifted above the node at {nz}: {}", m.text);
            }
        }
        let start = DVec3::new(x, y, z);
        x = *w.get(&'X').unwrap_or(&x);
        y = *w.get(&'Y').unwrap_or(&y);
        z = *w.get(&'Z').unwrap_or(&z);
        b = *w.get(&bl).unwrap_or(&b);
        c = *w.get(&cl).unwrap_or(&c);
        if w.contains_key(&'E') {
            assert_eq!(m.code, "G1", "{}", m.text);
            assert_eq!(w.get(&'F').copied(), Some(s.printer.gcode.wire_feed_mm_min), "{}", m.text);
            extrusions.push((start, DVec3::new(x, y, z), b, c, w[&'E']));
            last_node_z = Some(z);
        } else if m.code == "G1" || m.code == "G0" {
            assert!(!w.contains_key(&'E'));
        }
    }
    assert_eq!(extrusions.len(), s.steps.len(), "exactly one extruding move per step");
    let ratio = (s.printer.gcode.wire_diameter_mm / s.printer.gcode.filament_diameter_mm).powi(2);
    for (i, (st, &(m0, m1, bv, cv, e))) in s.steps.iter().zip(&extrusions).enumerate() {
        let (p0, w0) = inverse(&s.printer, m0, bv, cv);
        let (p1, _) = inverse(&s.printer, m1, bv, cv);
        let (from, to) = (DVec3::from(s.vertices[st.from]), DVec3::from(s.vertices[st.to]));
        assert!(p0.distance(from) < 3e-3, "step {i}: starts at {p0}, vertex {} is at {from}", st.from);
        assert!(p1.distance(to) < 3e-3, "step {i}: ends at {p1}, vertex {} is at {to}", st.to);
        let want = DVec3::from(st.orientation).normalize();
        assert!(w0.distance(want) < 1e-4, "step {i}: nozzle along {w0}, the plan says {want}");
        // The pose the G-code drives is the schedule's own `steps[].platform`, to the
        // three decimals written.
        let (pb, pc) = (s.printer.kinematics.b_sign * st.platform.b_deg, s.printer.kinematics.c_sign * st.platform.c_deg);
        assert!((bv - pb).abs() <= 5e-4 + 1e-9 && (cv - pc).abs() <= 5e-4 + 1e-9, "step {i}: G-code drives B {bv} C {cv}, the plan says {pb} {pc}");
        assert!((e - from.distance(to) * ratio).abs() <= 5e-4 + 1e-9, "step {i}: E {e}");
    }
    let dwells = moves.iter().filter(|m| m.code == "G4").count();
    assert_eq!(dwells, s.steps.len(), "one dwell per node");
    assert!(moves.iter().filter(|m| m.code == "G4").all(|m| m.words.get(&'P') == Some(&s.printer.gcode.dwell_ms)));
}

#[test]
fn gcode_inverts_to_the_plan_with_default_kinematics() {
    let s = bunny();
    let text = wireplan::output::gcode_text(s).unwrap();
    check_gcode(s, &text);
    for want in ["; wireplan 0.1.0", "; source: bunny_quad_im60.obj", "; profile: default-5dof", "; status: complete", "; steps: 468"] {
        assert!(text.contains(want), "header lacks {want:?}");
    }
    assert!(text.contains("\nM83"), "relative extrusion");
    assert_eq!(text, wireplan::output::gcode_text(s).unwrap(), "byte-identical on a second run");
    // The default plan keeps the nozzle nearly vertical; the paper's strips tilt it often.
    let t = tilted_bunny();
    check_gcode(t, &wireplan::output::gcode_text(t).unwrap());
}

#[test]
fn gcode_inverts_with_a_pivot_signs_and_other_letters() {
    let mut s = tilted_bunny().clone();
    let k = &mut s.printer.kinematics;
    k.pivot_mm = [110.0, -42.5, 35.0];
    k.b_sign = -1.0;
    k.c_sign = -1.0;
    k.b_axis = "A".into();
    k.c_axis = "W".into();
    // Only one tilt direction on this machine (written B ≤ 0, so b ≥ 0 with b_sign -1): the
    // writer must take the (b = +tilt, c = 180° − azimuth) solution for every tilted step.
    k.b_min_deg = -90.0;
    k.b_max_deg = 0.0;
    s.printer.gcode.lift_mm = 3.5;
    s.printer.gcode.dwell_ms = 250.0;
    // The poses belong to the profile: a plan carries those of the machine it was made for.
    assert!(wireplan::output::gcode_text(&s).is_err(), "poses of another machine's limits must be refused");
    wireplan::machine::assign_poses(&mut s);
    let text = wireplan::output::gcode_text(&s).unwrap();
    check_gcode(&s, &text);
    let moves = parse_gcode(&text, 'A', 'W');
    assert!(moves.iter().any(|m| m.words.contains_key(&'A')) && moves.iter().any(|m| m.words.contains_key(&'W')));
    assert!(moves.iter().all(|m| !m.words.contains_key(&'B') && !m.words.contains_key(&'C')));
}

#[test]
fn gcode_refuses_a_tilt_beyond_the_b_limits() {
    let mut s = tilted_bunny().clone();
    s.printer.kinematics.b_min_deg = -30.0;
    s.printer.kinematics.b_max_deg = 30.0;
    let first = s.steps.iter().position(|st| DVec3::from(st.orientation).normalize().z.acos().to_degrees() > 30.0 + 1e-6).unwrap();
    let e = wireplan::output::gcode_text(&s).unwrap_err().to_string();
    assert!(e.starts_with(&format!("step {first} (edge {}): a tilt of", s.steps[first].edge)), "{e}");
    assert!(e.contains("outside the profile's limits [-30.000, 30.000]"), "{e}");
    // And the command line says so with exit status 2, writing nothing.
    let plan = write_json("tilt-limits.plan.json", &s);
    let out_path = tmp("tilt-limits.gcode");
    let _ = std::fs::remove_file(&out_path);
    let out = wireplan().arg("gcode").arg(&plan).arg("-o").arg(&out_path).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains(&format!("step {first} (edge")));
    assert!(!out_path.exists());
}

#[test]
fn gcode_keeps_c_continuous_and_vertical_keeps_c() {
    // A hand-made schedule: strands around a ring with the nozzle tilted 45° outwards,
    // turning three times around, then one vertical strand.
    let n = 54;
    let mut vertices = Vec::new();
    let mut edges = Vec::new();
    for i in 0..=n {
        let a = (i as f64 * 20.0).to_radians();
        vertices.push([20.0 * a.cos(), 20.0 * a.sin(), i as f64 * 0.5]);
        if i > 0 {
            edges.push([i - 1, i]);
        }
    }
    vertices.push([0.0, 0.0, 40.0]);
    edges.push([n, n + 1]);
    let mut s = Schedule::new(Status::Complete, Printer::default(), vertices, edges.clone(), vec![]);
    for (k, &[a, b]) in edges.iter().enumerate() {
        let w = if k < n {
            let t = (k as f64 * 20.0).to_radians();
            [45f64.to_radians().sin() * t.cos(), 45f64.to_radians().sin() * t.sin(), 45f64.to_radians().cos()]
        } else {
            [0.0, 0.0, 1.0]
        };
        s.steps.push(Step { edge: k, from: a, to: b, orientation: w, strip: 0, platform: Default::default() });
    }
    wireplan::machine::assign_poses(&mut s);
    let text = wireplan::output::gcode_text(&s).unwrap();
    check_gcode(&s, &text);
    let cs: Vec<f64> = parse_gcode(&text, 'B', 'C').iter().filter_map(|m| m.words.get(&'C').copied()).collect();
    assert!(cs.windows(2).all(|w| (w[1] - w[0]).abs() <= 20.0 + 1e-6), "{cs:?}");
    assert!(cs.iter().any(|c| c.abs() > 720.0), "C should wind past two turns: {cs:?}");
    // The vertical strand continues the ring without a turn: C never jumps back.
    let last = parse_gcode(&text, 'B', 'C').into_iter().rev().find(|m| m.words.contains_key(&'C')).unwrap();
    assert!(last.words[&'C'].abs() > 720.0);
}

#[test]
fn gcode_command_reads_json_and_3mf_alike() {
    let s = bunny();
    let json = write_json("bunny.plan.json", s);
    let threemf = tmp("bunny-for-gcode.3mf");
    std::fs::write(&threemf, wireplan::output::annotated_3mf_bytes(s).unwrap()).unwrap();
    let mut outputs = Vec::new();
    for (input, name) in [(&json, "a.gcode"), (&json, "b.gcode"), (&threemf, "c.gcode")] {
        let out_path = tmp(name);
        let out = wireplan().arg("gcode").arg(input).arg("-o").arg(&out_path).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        outputs.push(std::fs::read(&out_path).unwrap());
    }
    assert!(outputs[0] == outputs[1], "byte-identical on two runs");
    assert!(outputs[0] == outputs[2], "the same from the 3MF");
    assert!(outputs[0] == wireplan::output::gcode_text(s).unwrap().into_bytes(), "the same as the library writes");
}

// ---------------------------------------------------------------------------------------
// 3MF

fn zip_entry(bytes: &[u8], name: &str) -> Option<Vec<u8>> {
    let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    let mut f = z.by_name(name).ok()?;
    let mut out = Vec::new();
    f.read_to_end(&mut out).unwrap();
    Some(out)
}

fn fan_count(s: &Schedule) -> usize {
    s.faces.iter().map(|f| f.len().saturating_sub(2)).sum()
}

#[test]
fn annotated_3mf_round_trips_to_the_same_schedule() {
    for s in [bunny(), sticks()] {
        let bytes = wireplan::output::annotated_3mf_bytes(s).unwrap();
        assert!(bytes == wireplan::output::annotated_3mf_bytes(s).unwrap(), "byte-stable");
        let path = tmp("round-trip.3mf");
        std::fs::write(&path, &bytes).unwrap();
        let back = io::read_schedule(&path).unwrap();
        assert_eq!(&back, s);
        // And the JSON route gives the same.
        assert_eq!(&io::read_schedule(&write_json("round-trip.plan.json", s)).unwrap(), s);
    }
}

#[test]
fn annotated_3mf_carries_the_order_in_xml() {
    let s = sticks();
    let bytes = wireplan::output::annotated_3mf_bytes(s).unwrap();
    for part in ["[Content_Types].xml", "_rels/.rels", "3D/3dmodel.model", "3D/_rels/3dmodel.model.rels", io::SCHEDULE_PART] {
        assert!(zip_entry(&bytes, part).is_some(), "no {part}");
    }
    let xml = String::from_utf8(zip_entry(&bytes, "3D/3dmodel.model").unwrap()).unwrap();
    assert!(xml.contains(r#"xmlns:b="http://schemas.microsoft.com/3dmanufacturing/beamlattice/2017/02""#));
    assert!(xml.contains(&format!(r#"xmlns:wp="{}""#, io::WP_NS)) && xml.contains(r#"requiredextensions="b""#));
    assert!(xml.contains(r#"clippingmode="none""#) && xml.contains(r#"radius="0.4""#));
    assert!(xml.contains("<triangles>") || xml.contains("<triangles/>"), "lattice-only objects keep an empty <triangles>");
    // Parse the beams and their wireplan attributes.
    let mut reader = quick_xml::Reader::from_str(&xml);
    let mut beams: Vec<BTreeMap<String, String>> = Vec::new();
    let mut sets: Vec<(String, Vec<usize>)> = Vec::new();
    loop {
        match reader.read_event().unwrap() {
            quick_xml::events::Event::Empty(e) | quick_xml::events::Event::Start(e) => {
                let attrs: BTreeMap<String, String> = e
                    .attributes()
                    .map(|a| {
                        let a = a.unwrap();
                        (String::from_utf8(a.key.as_ref().to_vec()).unwrap(), a.unescape_value().unwrap().into_owned())
                    })
                    .collect();
                match e.name().as_ref() {
                    b"b:beam" => beams.push(attrs),
                    b"b:beamset" => sets.push((attrs["name"].clone(), vec![])),
                    b"b:ref" => sets.last_mut().unwrap().1.push(attrs["index"].parse().unwrap()),
                    _ => {}
                }
            }
            quick_xml::events::Event::Eof => break,
            _ => {}
        }
    }
    assert_eq!(beams.len(), s.edges.len());
    for (i, st) in s.steps.iter().enumerate() {
        let b = &beams[st.edge];
        assert_eq!(b["wp:order"], i.to_string());
        assert_eq!(b["wp:strip"], st.strip.to_string());
        assert_eq!(b["wp:from"], st.from.to_string());
        let o: Vec<f64> = ["wp:ox", "wp:oy", "wp:oz"].iter().map(|k| b[*k].parse().unwrap()).collect();
        assert_eq!(o, st.orientation.to_vec());
    }
    for u in &s.unprinted {
        assert_eq!(beams[u.edge]["wp:unprinted"], u.reason.to_string());
        assert!(!beams[u.edge].contains_key("wp:order"));
    }
    // Beamsets in print order: concatenated, they are the steps; the last set is the unprinted.
    let (last_name, last_refs) = sets.last().unwrap();
    assert_eq!(last_name, "unprinted");
    assert_eq!(last_refs.len(), s.unprinted.len());
    let order: Vec<usize> = sets[..sets.len() - 1].iter().flat_map(|(_, r)| r.clone()).collect();
    assert_eq!(order, s.steps.iter().map(|st| st.edge).collect::<Vec<_>>());
}

#[test]
fn core_3mf_has_only_triangles_and_needs_faces() {
    let s = bunny();
    let bytes = wireplan::output::core_3mf_bytes(s).unwrap();
    let xml = String::from_utf8(zip_entry(&bytes, "3D/3dmodel.model").unwrap()).unwrap();
    assert!(!xml.contains("beamlattice") && !xml.contains("requiredextensions") && !xml.contains("wireplan.dev"));
    assert_eq!(xml.matches("<triangle ").count(), fan_count(s));
    assert!(zip_entry(&bytes, io::SCHEDULE_PART).is_none());
    // Any 3MF reader (wireplan's own) reads the same surface back.
    let (raw, _) = io::read_mesh_bytes(&bytes, Path::new("core.3mf"), &ReadLimits::default()).unwrap();
    assert_eq!(raw.faces.len(), fan_count(s));
    assert!(raw.lines.is_empty());
    // Without faces there is no core 3MF, and the message says why.
    let e = wireplan::output::core_3mf_bytes(sticks()).unwrap_err().to_string();
    assert!(e.contains("no faces") && e.contains("core 3MF needs triangles"), "{e}");
    // A core 3MF holds no schedule.
    let path = tmp("core-only.3mf");
    std::fs::write(&path, &bytes).unwrap();
    let e = io::read_schedule(&path).unwrap_err().to_string();
    assert!(e.contains("core-only.3mf") && e.contains("without an embedded wireplan schedule"), "{e}");
}

/// Rewrites one entry of a zip package.
fn replace_entry(bytes: &[u8], name: &str, f: impl Fn(&str) -> String) -> Vec<u8> {
    let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for i in 0..z.len() {
        let mut e = z.by_index(i).unwrap();
        let entry_name = e.name().to_string();
        let mut data = Vec::new();
        e.read_to_end(&mut data).unwrap();
        if entry_name == name {
            data = f(&String::from_utf8(data).unwrap()).into_bytes();
        }
        w.start_file(entry_name, zip::write::SimpleFileOptions::default()).unwrap();
        w.write_all(&data).unwrap();
    }
    w.finish().unwrap().into_inner()
}

#[test]
fn annotated_3mf_refuses_edited_geometry_and_bad_schedules() {
    let s = sticks();
    let bytes = wireplan::output::annotated_3mf_bytes(s).unwrap();
    let limits = ReadLimits::default();
    // A vertex moved in the model but not in the embedded schedule.
    let x0 = format!(r#"x="{}""#, s.vertices[0][0]);
    let moved = replace_entry(&bytes, "3D/3dmodel.model", |xml| xml.replacen(&x0, r#"x="123.5""#, 1));
    let e = io::read_schedule_bytes(&moved, Path::new("moved.3mf"), &limits).unwrap_err().to_string();
    assert!(e.contains("moved.3mf") && e.contains("disagrees with the embedded schedule") && e.contains("vertex 0"), "{e}");
    // A broken embedded schedule.
    let broken = replace_entry(&bytes, io::SCHEDULE_PART, |json| json.replacen("\"version\": 1", "\"version\": 7", 1));
    let e = io::read_schedule_bytes(&broken, Path::new("broken.3mf"), &limits).unwrap_err().to_string();
    assert!(e.contains(io::SCHEDULE_PART) && e.contains("version 7"), "{e}");
    // Not a schedule at all.
    let e = io::read_schedule_bytes(b"\x00\xff", Path::new("junk.bin"), &limits).unwrap_err().to_string();
    assert!(e.contains("junk.bin") && e.contains("not a schedule"), "{e}");
}

/// The Python interpreter with lib3mf: `WIREPLAN_LIB3MF_PYTHON`, else the project's
/// `.venv`, else `python3`. `None` when `WIREPLAN_SKIP_LIB3MF=1` (said on stderr); a clear failure when none
/// has lib3mf.
fn lib3mf_python() -> Option<String> {
    if crate::common::skip("WIREPLAN_SKIP_LIB3MF", "the 3MF validation by lib3mf") {
        return None;
    }
    let venv = format!("{}/.venv/bin/python", env!("CARGO_MANIFEST_DIR"));
    let candidates: Vec<String> = match std::env::var("WIREPLAN_LIB3MF_PYTHON") {
        Ok(p) => vec![p],
        Err(_) => vec![venv, "python3".into()],
    };
    let has = |py: &String| Command::new(py).args(["-c", "import lib3mf"]).output().map(|o| o.status.success()).unwrap_or(false);
    match candidates.iter().find(|p| has(p)) {
        Some(p) => Some(p.clone()),
        None => panic!(
            "no Python with lib3mf among {candidates:?}: run `python3 -m venv .venv && .venv/bin/pip install lib3mf` \
             (as .ci/run does), set WIREPLAN_LIB3MF_PYTHON, or WIREPLAN_SKIP_LIB3MF=1 to skip"
        ),
    }
}

/// What lib3mf read, from tests/tools/lib3mf_check.py.
fn lib3mf_read(py: &str, path: &Path) -> serde_json::Value {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/tools/lib3mf_check.py");
    let out = Command::new(py).arg(script).arg(path).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|_| panic!("lib3mf_check.py printed no JSON: {}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr)));
    assert!(out.status.success(), "lib3mf refused or warned about {}: {v:#}", path.display());
    assert_eq!(v["warnings"], serde_json::json!([]), "{v:#}");
    v
}

#[test]
fn lib3mf_reads_the_packages_in_strict_mode() {
    let Some(py) = lib3mf_python() else { return };
    // The annotated bunny: triangles, a beam per edge, a beamset per strip in print order.
    let s = bunny();
    let path = tmp("lib3mf-bunny.3mf");
    std::fs::write(&path, wireplan::output::annotated_3mf_bytes(s).unwrap()).unwrap();
    let v = lib3mf_read(&py, &path);
    let objects = v["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 1);
    let o = &objects[0];
    assert_eq!(o["vertices"], s.vertices.len());
    assert_eq!(o["triangles"], fan_count(s));
    assert_eq!(o["beams"], s.edges.len());
    assert_eq!(o["manifold"], true, "the fan triangulation keeps the surface manifold");
    let runs = 1 + s.steps.windows(2).filter(|w| w[0].strip != w[1].strip).count();
    assert_eq!(o["beamsets"], runs);
    let order: Vec<u64> = o["beamset_list"].as_array().unwrap().iter().flat_map(|b| b["refs"].as_array().unwrap().iter().map(|r| r.as_u64().unwrap())).collect();
    assert_eq!(order, s.steps.iter().map(|st| st.edge as u64).collect::<Vec<_>>());
    let wp = io::WP_NS;
    assert_eq!(v["metadata"][format!("{wp}:status")], "complete");
    assert_eq!(v["metadata"][format!("{wp}:printer")], "default-5dof");
    assert_eq!(v["metadata"][format!("{wp}:version")], env!("CARGO_PKG_VERSION"));
    let att = &v["attachments"][0];
    assert_eq!(att["path"], format!("/{}", io::SCHEDULE_PART));
    assert_eq!(att["relationship"], io::SCHEDULE_REL);
    assert_eq!(att["bytes"], s.to_json().len());

    // Lattice-only (no faces): an empty <triangles>, still valid for lib3mf.
    let s = sticks();
    let path = tmp("lib3mf-sticks.3mf");
    std::fs::write(&path, wireplan::output::annotated_3mf_bytes(s).unwrap()).unwrap();
    let o = lib3mf_read(&py, &path)["objects"][0].clone();
    assert_eq!(o["triangles"], 0);
    assert_eq!(o["beams"], s.edges.len());
    assert_eq!(o["vertices"], s.vertices.len());
    assert_eq!(o["beamset_list"].as_array().unwrap().last().unwrap()["name"], "unprinted");

    // The plain core package: triangles only.
    let path = tmp("lib3mf-core.3mf");
    std::fs::write(&path, wireplan::output::core_3mf_bytes(bunny()).unwrap()).unwrap();
    let v = lib3mf_read(&py, &path);
    assert_eq!(v["objects"][0]["beams"], 0);
    assert_eq!(v["objects"][0]["triangles"], fan_count(bunny()));
    assert_eq!(v["objects"][0]["manifold"], true);
    assert_eq!(v["attachments"], serde_json::json!([]));
}

#[test]
fn check_and_export_accept_the_annotated_3mf() {
    let s = bunny();
    let json = write_json("export.plan.json", s);
    let (a, core) = (tmp("export.3mf"), tmp("export-core.3mf"));
    let out = wireplan().arg("export").arg(&json).arg("--3mf").arg(&a).arg("--3mf-core").arg(&core).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(std::fs::read(&a).unwrap() == wireplan::output::annotated_3mf_bytes(s).unwrap(), "export --3mf writes what the library writes");
    assert!(std::fs::read(&core).unwrap() == wireplan::output::core_3mf_bytes(s).unwrap(), "export --3mf-core writes what the library writes");
    let out = wireplan().arg("check").arg(&a).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains(": valid: 468 edges, 468 steps"));
    // The core package has no schedule: check says so (exit 2), naming the file.
    let out = wireplan().arg("check").arg(&core).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("export-core.3mf") && err.contains("without an embedded wireplan schedule"), "{err}");
    // Nothing to export is an error, and a faceless plan has no core 3MF.
    let out = wireplan().arg("export").arg(&json).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let sticks_json = write_json("export-sticks.plan.json", sticks());
    let out = wireplan().arg("export").arg(&sticks_json).arg("--3mf-core").arg(tmp("never.3mf")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no faces"));
}

#[test]
fn plan_writes_every_output() {
    let dir = tmp("plan-all");
    std::fs::create_dir_all(&dir).unwrap();
    let p = |n: &str| dir.join(n);
    let out = wireplan()
        .args(["plan", "-q", "-o"])
        .arg(p("bunny.plan.json"))
        .arg("--gcode")
        .arg(p("bunny.gcode"))
        .arg("--3mf")
        .arg(p("bunny.3mf"))
        .arg("--3mf-core")
        .arg(p("bunny-core.3mf"))
        .arg("--html")
        .arg(p("bunny.html"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let s = io::read_schedule(&p("bunny.plan.json")).unwrap();
    assert_eq!(io::read_schedule(&p("bunny.3mf")).unwrap(), s);
    assert_eq!(std::fs::read_to_string(p("bunny.gcode")).unwrap(), wireplan::output::gcode_text(&s).unwrap());
    assert!(std::fs::read(p("bunny-core.3mf")).unwrap() == wireplan::output::core_3mf_bytes(&s).unwrap(), "plan --3mf-core");
    assert_eq!(std::fs::read_to_string(p("bunny.html")).unwrap(), render_html(&s).unwrap());
}

// ---------------------------------------------------------------------------------------
// Pictures

fn colours(svg: &str) -> Vec<(String, String)> {
    svg.lines()
        .filter(|l| l.starts_with("<line "))
        .map(|l| {
            let attr = |k: &str| l.split(&format!("{k}=\"")).nth(1).unwrap().split('"').next().unwrap().to_string();
            (attr("stroke"), attr("stroke-width"))
        })
        .collect()
}

#[test]
fn svg_shows_order_strip_boundaries_and_unprinted() {
    let s = bunny();
    let view = View::default();
    let svg = render_svg(s, &view).unwrap();
    assert_eq!(svg, render_svg(s, &view).unwrap(), "deterministic");
    let lines = colours(&svg);
    let legend = 24;
    assert_eq!(lines.len(), s.edges.len() + legend);
    // Grey ramp: the first step's edge is the lightest grey, the last one black.
    assert!(lines.iter().any(|(c, _)| c == "#d7d7d7") && lines.iter().any(|(c, _)| c == "#000000"));
    assert!(lines[..s.edges.len()].iter().all(|(c, _)| c[1..3] == c[3..5] && c[3..5] == c[5..7]), "all grey when complete");
    // Strip boundaries are thick: steps whose strip differs from the previous or next step's.
    let n = s.steps.len();
    let boundaries = (0..n).filter(|&i| (i > 0 && s.steps[i - 1].strip != s.steps[i].strip) || (i + 1 < n && s.steps[i + 1].strip != s.steps[i].strip)).count();
    assert_eq!(lines[..s.edges.len()].iter().filter(|(_, w)| w == "3.00").count(), boundaries);
    assert!(boundaries < n);
    // Another camera, another picture; still the same number of lines.
    let side = render_svg(s, &View { azimuth_deg: 120.0, elevation_deg: -10.0, ..View::default() }).unwrap();
    assert_ne!(side, svg);
    assert_eq!(colours(&side).len(), lines.len());
    // An infeasible plan: its unprinted edges are red.
    let sticks = sticks();
    let red = colours(&render_svg(sticks, &view).unwrap()).iter().filter(|(c, _)| c == "#d62728").count();
    assert_eq!(red, sticks.unprinted.len());
    // Levels: a colour map, more than a handful of distinct colours.
    let levels = render_svg(s, &View { colouring: Colouring::Levels, ..View::default() }).unwrap();
    let distinct: std::collections::BTreeSet<String> = colours(&levels).into_iter().map(|(c, _)| c).collect();
    assert!(distinct.len() > 10, "{distinct:?}");
}

/// Decodes a PNG: (width, height, RGBA pixels).
fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<[u8; 4]>) {
    let p = tiny_skia::Pixmap::decode_png(bytes).unwrap();
    let px = p.pixels().iter().map(|c| {
        let c = c.demultiply();
        [c.red(), c.green(), c.blue(), c.alpha()]
    });
    (p.width(), p.height(), px.collect())
}

#[test]
fn png_matches_the_scene() {
    let s = sticks();
    let view = View { width: 400, height: 300, ..View::default() };
    let png = render_png(s, &view).unwrap();
    assert!(png == render_png(s, &view).unwrap(), "deterministic");
    let (w, h, px) = decode_png(&png);
    assert_eq!((w, h), (400, 300));
    let dark = px.iter().filter(|p| p[0] < 120 && p[1] < 120 && p[2] < 120).count();
    let red = px.iter().filter(|p| p[0] > 180 && p[1] < 90 && p[2] < 90).count();
    assert!(dark > 200 && red > 50, "dark {dark}, red {red}");
    assert!(render_png(s, &View { width: 4, ..View::default() }).unwrap_err().to_string().contains("picture size 4x600"));
}

#[test]
fn render_command_writes_svg_png_and_html() {
    let plan = write_json("render.plan.json", bunny());
    let (svg, png, html) = (tmp("render.svg"), tmp("render.png"), tmp("render.html"));
    for (out_file, extra) in [(&svg, vec!["--azimuth", "-45", "--elevation", "35"]), (&png, vec!["--levels", "--size", "640x480"])] {
        let out = wireplan().arg("render").arg(&plan).arg("-o").arg(out_file).args(&extra).arg("--html").arg(&html).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let view = View { azimuth_deg: -45.0, elevation_deg: 35.0, ..View::default() };
    assert_eq!(std::fs::read_to_string(&svg).unwrap(), render_svg(bunny(), &view).unwrap());
    assert_eq!(decode_png(&std::fs::read(&png).unwrap()).0, 640);
    assert!(std::fs::read_to_string(&html).unwrap().starts_with("<!DOCTYPE html>"));
    let out = wireplan().arg("render").arg(&plan).arg("-o").arg(tmp("render.gif")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown picture type"));
}

/// The cube with a blind hole (the paper's Figure 11) planned by `wireplan plan
/// --stiffness report`, and the same plan with `--stiffness off`: (with, without).
fn cube_hole_plans() -> &'static (PathBuf, PathBuf) {
    static P: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    P.get_or_init(|| {
        let obj = tmp("cube-hole.obj");
        let out = wireplan().args(["example", "cube-hole", "-o"]).arg(&obj).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let plan = |mode: &str, name: &str| {
            let json = tmp(name);
            let out = wireplan().arg("plan").arg(&obj).args(["-q", "--stiffness", mode, "-o"]).arg(&json).output().unwrap();
            assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
            json
        };
        (plan("report", "cube-hole.stiff.json"), plan("off", "cube-hole.nostiff.json"))
    })
}

/// What the docs promise, computed here from `stiffness.per_step`: every touched vertex's
/// largest start (at `from`) or end (at `to`) compliance, and the ramp's red end: the p95
/// (nearest rank over every non-null compliance), or the largest value when it is 0.
fn expected_compliance(s: &Schedule) -> (BTreeMap<usize, f64>, f64) {
    let per_step = &s.stiffness.as_ref().expect("a plan with stiffness").per_step;
    assert_eq!(per_step.len(), s.steps.len());
    let mut node: BTreeMap<usize, f64> = BTreeMap::new();
    let mut all = Vec::new();
    for (st, p) in s.steps.iter().zip(per_step) {
        for (v, c) in [(st.from, p.start_compliance_mm_per_n), (st.to, p.end_compliance_mm_per_n)] {
            if let Some(c) = c {
                all.push(c);
                let e = node.entry(v).or_insert(c);
                *e = e.max(c);
            }
        }
    }
    all.sort_by(f64::total_cmp);
    let p95 = all[(all.len() * 95).div_ceil(100).max(1) - 1];
    let clamp = if p95 > 0.0 { p95 } else { node.values().copied().fold(0.0, f64::max) };
    (node, clamp)
}

fn hex(rgb: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2])
}

/// The ramp's colour for `c` mm/N under the red end `clamp`.
fn ramp_colour(c: f64, clamp: f64) -> String {
    hex(wireplan::output::render::compliance_rgb(if clamp > 0.0 { (c / clamp).min(1.0) } else { 0.0 }))
}

#[test]
fn svg_colours_each_touched_node_by_its_compliance() {
    let (plan, _) = cube_hole_plans();
    let s = io::read_schedule(plan).unwrap();
    let (node, clamp) = expected_compliance(&s);
    assert!(node.len() > 20 && clamp > 0.0, "{} touched nodes, red end {clamp}", node.len());
    let svg_path = tmp("compliance.svg");
    let out = wireplan().arg("render").arg(plan).arg("--compliance").arg("-o").arg(&svg_path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    let view = View { colouring: Colouring::Compliance, ..View::default() };
    assert_eq!(svg, render_svg(&s, &view).unwrap(), "the command draws the library's picture");
    // One dot per touched node, in the ramp's colour of the value computed above.
    let mut seen: BTreeMap<usize, (String, f64)> = BTreeMap::new();
    for l in svg.lines().filter(|l| l.starts_with("<circle ")) {
        let fill = l.split("fill=\"").nth(1).unwrap().split('"').next().unwrap().to_string();
        let title = l.split("<title>vertex ").nth(1).unwrap().split(" mm/N</title>").next().unwrap();
        let (v, c) = title.split_once(": ").unwrap();
        assert!(seen.insert(v.parse().unwrap(), (fill, c.parse().unwrap())).is_none(), "two dots on vertex {v}");
    }
    assert_eq!(seen.keys().collect::<Vec<_>>(), node.keys().collect::<Vec<_>>(), "one dot per touched node");
    for (v, (fill, c)) in &seen {
        assert_eq!(*c, node[v], "vertex {v}");
        assert_eq!(*fill, ramp_colour(node[v], clamp), "vertex {v}: {} mm/N", node[v]);
    }
    // The floppiest node is the red end; the platform's are the stiff blue end.
    let red = hex(*wireplan::output::render::COMPLIANCE_RAMP.last().unwrap());
    let blue = hex(wireplan::output::render::COMPLIANCE_RAMP[0]);
    let floppiest = node.iter().max_by(|a, b| a.1.total_cmp(b.1)).unwrap().0;
    assert_eq!(seen[floppiest].0, red);
    let platform: Vec<usize> = node.keys().copied().filter(|&v| s.vertices[v][2] <= s.printer.platform_tolerance_mm).collect();
    assert!(!platform.is_empty());
    for v in platform {
        assert_eq!(node[&v], 0.0, "platform vertex {v}");
        assert_eq!(seen[&v].0, blue, "platform vertex {v}");
    }
    assert!(seen.values().any(|(f, _)| *f != red && *f != blue), "the ramp has colours between its ends");
    // The legend names the unit and both ends; the strands are drawn, thin and grey.
    assert!(svg.contains(">0 mm/N</text>"), "{svg}");
    let top = format!("&gt;={} mm/N (p95)</text>", wireplan::output::render::compliance::format_compliance(clamp));
    assert!(svg.contains(&top), "no {top}");
    let lines = colours(&svg);
    assert_eq!(lines.len(), s.edges.len() + 24);
    assert!(lines[..s.edges.len()].iter().all(|(c, w)| w == "1.25" && c[1..3] == c[3..5] && c[3..5] == c[5..7]), "strands thin grey");
    // Another colouring draws no dots.
    assert!(!render_svg(&s, &View::default()).unwrap().contains("<circle"));
}

#[test]
fn png_draws_the_compliance_dots_and_legend() {
    let (plan, _) = cube_hole_plans();
    let s = io::read_schedule(plan).unwrap();
    let png_path = tmp("compliance.png");
    let out = wireplan().arg("render").arg(plan).args(["--compliance", "--size", "640x480", "-o"]).arg(&png_path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let view = View { colouring: Colouring::Compliance, width: 640, height: 480, ..View::default() };
    let bytes = std::fs::read(&png_path).unwrap();
    assert!(bytes == render_png(&s, &view).unwrap(), "the command draws the library's picture");
    let (w, h, px) = decode_png(&bytes);
    assert_eq!((w, h), (640, 480));
    // The nearest dot is drawn last: its centre pixel has its colour.
    let sc = wireplan::output::render::scene(&s, &view).unwrap();
    let last = sc.dots.last().unwrap();
    let at = |p: [f64; 2]| px[p[1] as usize * w as usize + p[0] as usize];
    let c = at(last.centre);
    assert_eq!([c[0], c[1], c[2]], last.rgb, "vertex {}", last.vertex);
    // Every floppiest dot's colour is in the picture; the legend's labels are ink.
    let red = *wireplan::output::render::COMPLIANCE_RAMP.last().unwrap();
    assert!(px.iter().filter(|p| [p[0], p[1], p[2]] == red).count() > 20);
    let ink = px[(h as usize - 60) * w as usize..].iter().filter(|p| [p[0], p[1], p[2]] == [51, 51, 51]).count();
    assert!(ink > 150, "legend text pixels {ink}");
}

#[test]
fn compliance_without_stiffness_is_refused_naming_the_file() {
    let (with, without) = cube_hole_plans();
    let svg = tmp("nostiff.svg");
    let _ = std::fs::remove_file(&svg);
    for extra in [vec!["-o".to_string(), svg.display().to_string()], vec!["--html".to_string(), tmp("nostiff.html").display().to_string()]] {
        let out = wireplan().arg("render").arg(without).arg("--compliance").args(&extra).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(&without.display().to_string()) && err.contains("--stiffness report") && !err.contains("panicked"), "{err}");
    }
    assert!(!svg.exists() && !tmp("nostiff.html").exists(), "nothing written");
    // The same plan renders in print order, and --levels and --compliance exclude each other.
    assert!(wireplan().arg("render").arg(without).arg("-o").arg(&svg).output().unwrap().status.success());
    let out = wireplan().arg("render").arg(with).args(["--compliance", "--levels", "-o"]).arg(tmp("both.svg")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    // The library says so too, and refuses figures that do not fit the steps.
    let s = io::read_schedule(without).unwrap();
    let view = View { colouring: Colouring::Compliance, ..View::default() };
    assert_eq!(render_svg(&s, &view).unwrap_err(), wireplan::output::render::RenderError::NoStiffness);
    let mut s = io::read_schedule(with).unwrap();
    s.stiffness.as_mut().unwrap().per_step.pop();
    let e = render_png(&s, &view).unwrap_err().to_string();
    assert!(e.contains(&format!("per_step has {} entries for {} steps", s.steps.len() - 1, s.steps.len())), "{e}");
    assert!(render_html(&s).is_err());
    let mut s = io::read_schedule(with).unwrap();
    s.stiffness.as_mut().unwrap().per_step[3].end_compliance_mm_per_n = Some(-1.0);
    assert!(render_svg(&s, &view).unwrap_err().to_string().contains("per_step[3].end_compliance_mm_per_n is -1"));
}

#[test]
fn html_has_the_compliance_toggle_only_with_stiffness() {
    let (with, without) = cube_hole_plans();
    let page = render_html(&io::read_schedule(with).unwrap()).unwrap();
    assert!(page.contains(r#"<input id="compliance" type="checkbox">"#));
    assert!(page.contains(r#"<script id="compliance-data" type="application/json">"#));
    assert!(page.contains("\"per_step\""));
    let page = render_html(&io::read_schedule(without).unwrap()).unwrap();
    assert!(!page.contains(r#"<input id="compliance""#) && !page.contains(r#"<script id="compliance-data""#) && !page.contains("\"per_step\""));
    assert_eq!(page.matches("</script>").count(), 3);
}

// ---------------------------------------------------------------------------------------
// HTML preview

#[test]
fn html_page_is_self_contained() {
    let mut s = sticks().clone();
    // A source name that would break out of the data script if it were not escaped.
    s.source = Some("</script><b>@SCRIPT@ & co".into());
    let page = render_html(&s).unwrap();
    assert_eq!(page, render_html(&s).unwrap());
    assert_eq!(page.matches("</script>").count(), 3, "only the three scripts (schedule, moves, code) close");
    assert!(!page.contains("<script src") && !page.contains("<link"));
    let data_start = page.find(r#"<script id="schedule" type="application/json">"#).unwrap();
    let data_end = data_start + page[data_start..].find("</script>").unwrap();
    let outside = format!("{}{}", &page[..data_start], &page[data_end..]);
    assert!(!outside.contains("http://") && !outside.contains("https://"), "no network");
    assert!(outside.contains("window.wireplan"));
    // The embedded data is the schedule itself.
    let json = &page[data_start + page[data_start..].find('>').unwrap() + 1..data_end];
    assert_eq!(Schedule::from_json(json).unwrap(), s);
}

/// Headless Chromium: `WIREPLAN_CHROMIUM`, else `chromium`. `None` when
/// `WIREPLAN_SKIP_CHROMIUM=1` (said on stderr); a clear failure when it is missing.
fn chromium() -> Option<String> {
    if crate::common::skip("WIREPLAN_SKIP_CHROMIUM", "the HTML preview in headless Chromium") {
        return None;
    }
    let candidates: Vec<String> = match std::env::var("WIREPLAN_CHROMIUM") {
        Ok(p) => vec![p],
        Err(_) => vec!["chromium".into(), "chromium-browser".into()],
    };
    let works = |c: &String| Command::new(c).arg("--version").output().map(|o| o.status.success()).unwrap_or(false);
    match candidates.iter().find(|c| works(c)) {
        Some(c) => Some(c.clone()),
        None => panic!("no headless Chromium among {candidates:?}: `apt-get install chromium` (as .ci/run does), set WIREPLAN_CHROMIUM, or WIREPLAN_SKIP_CHROMIUM=1 to skip"),
    }
}

fn run_chromium(browser: &str, profile: &Path, args: &[String]) -> std::process::Output {
    let out = Command::new(browser)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .output()
        .unwrap();
    assert!(out.status.success(), "chromium failed: {}", String::from_utf8_lossy(&out.stderr));
    out
}

/// The page state `<pre id="state">` as the browser left it.
fn page_state(browser: &str, profile: &Path, url: &str) -> serde_json::Value {
    let out = run_chromium(browser, profile, &["--dump-dom".into(), url.into()]);
    let dom = String::from_utf8_lossy(&out.stdout);
    let start = dom.find(r#"<pre id="state">"#).unwrap_or_else(|| panic!("no state in the DOM: {}", &dom[..dom.len().min(400)])) + 16;
    let text = &dom[start..start + dom[start..].find("</pre>").unwrap()];
    let text = text.replace("&quot;", "\"").replace("&lt;", "<").replace("&gt;", ">").replace("&amp;", "&");
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("state is not JSON ({e}): {text}"))
}

#[test]
fn html_preview_steps_through_the_order_in_chromium() {
    let Some(browser) = chromium() else { return };
    let s = bunny();
    let page = tmp("preview.html");
    std::fs::write(&page, render_html(s).unwrap()).unwrap();
    let profile = tmp("chromium-profile");
    let url = |q: &str| format!("file://{}{q}", page.display());
    let st = page_state(&browser, &profile, &url("?step=10"));
    assert_eq!(st["step"], 10);
    assert_eq!(st["printed"], 10);
    assert_eq!(st["total"], s.steps.len());
    assert_eq!(st["status"], "complete");
    let cur = &s.steps[9];
    assert_eq!(st["current"]["edge"], cur.edge);
    assert_eq!(st["current"]["from"], cur.from);
    assert_eq!(st["current"]["to"], cur.to);
    let o: Vec<f64> = st["current"]["orientation"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(o, cur.orientation.to_vec());
    // The moves before a strand that starts anew are in the page, as a path.
    let motion = wireplan::motion::plan_motion(s).unwrap();
    let anew = (1..s.steps.len()).find(|&j| !motion.before[j].is_empty()).unwrap();
    let st = page_state(&browser, &profile, &url(&format!("?step={}", anew + 1)));
    assert_eq!(st["motion"], true);
    assert!(st["current"]["moves"].as_u64().unwrap() >= 3, "lift, travel and approach at least: {st}");
    let on = (1..s.steps.len()).find(|&j| motion.before[j].is_empty()).unwrap();
    assert_eq!(page_state(&browser, &profile, &url(&format!("?step={}", on + 1)))["current"]["moves"], 0, "a strip that goes on has no moves");
    // The slider clamps; no parameter shows the whole print.
    assert_eq!(page_state(&browser, &profile, &url("?step=99999"))["step"], s.steps.len());
    assert_eq!(page_state(&browser, &profile, &url("?step=-3"))["current"], serde_json::Value::Null);
    assert_eq!(page_state(&browser, &profile, &url(""))["printed"], s.steps.len());
    // Playing from step 5 advances the slider on a timer (virtual time runs it quickly).
    let out = run_chromium(&browser, &profile, &["--virtual-time-budget=3000".into(), "--dump-dom".into(), url("?step=5&play")]);
    let dom = String::from_utf8_lossy(&out.stdout);
    let start = dom.find(r#"<pre id="state">"#).unwrap() + 16;
    let played: serde_json::Value = serde_json::from_str(&dom[start..start + dom[start..].find("</pre>").unwrap()]).unwrap();
    let reached = played["step"].as_u64().unwrap();
    assert!(reached > 5, "play did not advance: {played}");
    assert_eq!(played["playing"], reached < s.steps.len() as u64);

    // A screenshot part-way, at a strand reached by a travel: printed edges dark, the
    // current strand orange, the nozzle blue, the moves before it green.
    let shot = tmp("preview.png");
    let _ = std::fs::remove_file(&shot);
    let at = (200..s.steps.len()).find(|&j| motion.before[j].len() >= 3).unwrap() + 1;
    run_chromium(&browser, &profile, &[format!("--screenshot={}", shot.display()), "--window-size=800,600".into(), "--hide-scrollbars".into(), url(&format!("?step={at}"))]);
    let (w, h, px) = decode_png(&std::fs::read(&shot).unwrap());
    assert_eq!((w, h), (800, 600));
    let count = |f: &dyn Fn(&[u8; 4]) -> bool| px.iter().filter(|p| f(p)).count();
    let dark = count(&|p| p[0] < 90 && p[1] < 90 && p[2] < 90);
    let light = count(&|p| (200..=230).contains(&p[0]) && p[0] == p[1] && p[1] == p[2]);
    let orange = count(&|p| p[0] > 220 && (90..=160).contains(&p[1]) && p[2] < 60);
    let blue = count(&|p| p[2] > 150 && p[0] < 90 && (90..=150).contains(&p[1]));
    let green = count(&|p| p[1] > 130 && p[0] < 110 && p[2] < 110 && p[1] > p[0] + 40);
    assert!(dark > 2000 && light > 1000 && orange > 20 && blue > 50 && green > 10, "dark {dark}, light {light}, orange {orange}, blue {blue}, green {green}");
    let mean = px.iter().map(|p| p[0] as f64).sum::<f64>() / px.len() as f64;
    let var = px.iter().map(|p| (p[0] as f64 - mean).powi(2)).sum::<f64>() / px.len() as f64;
    assert!(var > 100.0, "the screenshot is blank (variance {var})");
}

#[test]
fn html_toggle_colours_the_nodes_by_compliance_in_chromium() {
    let Some(browser) = chromium() else { return };
    let (with, without) = cube_hole_plans();
    let s = io::read_schedule(with).unwrap();
    let page = tmp("compliance.html");
    let out = wireplan().arg("render").arg(with).arg("--html").arg(&page).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let profile = tmp("chromium-profile-compliance");
    let url = |q: &str| format!("file://{}{q}", page.display());
    let (_, clamp) = expected_compliance(&s);
    let at = s.steps.len() * 3 / 4;
    // Off: the order's colours, no dots; the label's figures are the step's.
    let st = page_state(&browser, &profile, &url(&format!("?step={at}")));
    assert_eq!(st["stiffness"], true);
    assert_eq!(st["colourBy"], "order");
    assert_eq!(st["dots"], serde_json::json!([]));
    let fig = s.stiffness.as_ref().unwrap().per_step[at - 1];
    assert_eq!(st["current"]["start_compliance_mm_per_n"], serde_json::json!(fig.start_compliance_mm_per_n));
    assert_eq!(st["current"]["end_compliance_mm_per_n"], serde_json::json!(fig.end_compliance_mm_per_n));
    // Clicked on: a dot on every node touched so far, in the ramp's colour of its value so far.
    let st = page_state(&browser, &profile, &url(&format!("?step={at}&compliance")));
    assert_eq!(st["colourBy"], "compliance");
    let mut head = s.clone();
    head.steps.truncate(at);
    head.stiffness.as_mut().unwrap().per_step.truncate(at);
    let (node, _) = expected_compliance(&head);
    let want: Vec<serde_json::Value> = node.iter().map(|(v, c)| serde_json::json!([v, ramp_colour(*c, clamp)])).collect();
    assert_eq!(st["dots"], serde_json::Value::Array(want));
    // The screenshots: the red end appears only with the toggle on.
    let red = *wireplan::output::render::COMPLIANCE_RAMP.last().unwrap();
    let reds = |q: &str| {
        let shot = tmp("compliance-shot.png");
        let _ = std::fs::remove_file(&shot);
        run_chromium(&browser, &profile, &[format!("--screenshot={}", shot.display()), "--window-size=800,600".into(), "--hide-scrollbars".into(), url(q)]);
        let (_, _, px) = decode_png(&std::fs::read(&shot).unwrap());
        px.iter().filter(|p| (0..3).all(|c| p[c].abs_diff(red[c]) <= 6)).count()
    };
    let (off, on) = (reds(""), reds("?compliance"));
    assert!(off == 0 && on > 100, "red-end pixels: off {off}, on {on}");
    // Without stiffness nothing changes: no toggle, `?compliance` ignored.
    let plain = tmp("plain.html");
    std::fs::write(&plain, render_html(&io::read_schedule(without).unwrap()).unwrap()).unwrap();
    let st = page_state(&browser, &profile, &format!("file://{}?compliance", plain.display()));
    assert_eq!((st["stiffness"].clone(), st["colourBy"].clone(), st["dots"].clone()), (serde_json::json!(false), serde_json::json!("order"), serde_json::json!([])));
}

#[test]
fn machine_map_matches_the_readme_convention() {
    // pivot + R_B(b)·R_C(c)·p, and R_B(b)·R_C(c)·ω = +Z, by forward kinematics on a few poses.
    let k = Printer::default().kinematics;
    let mut k2 = k.clone();
    k2.pivot_mm = [5.0, 6.0, 7.0];
    for w in [[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, -0.6, 0.8], [-0.48, 0.36, 0.8]] {
        let pose = wireplan::machine::pose_for(&k2, w, wireplan::machine::Pose::HOME).unwrap();
        let m = DMat4::from_translation(DVec3::from(k2.pivot_mm)) * DMat4::from_mat3(pose.rotation());
        assert!((m.transform_vector3(DVec3::from(w)) - DVec3::Z).length() < 1e-12, "{w:?}");
        let p = DVec3::new(1.0, 2.0, 3.0);
        assert!((pose.to_machine(&k2, p) - m.transform_point3(p)).length() < 1e-12);
        let (p_back, w_back) = inverse(&Printer { kinematics: k2.clone(), ..Printer::default() }, pose.to_machine(&k2, p), pose.b_deg, pose.c_deg);
        assert!((p_back - p).length() < 1e-12 && (w_back - DVec3::from(w)).length() < 1e-12);
    }
}

#[test]
fn no_writer_or_reader_panics_on_odd_input() {
    // Odd schedules: empty, a zero-length edge, a zero orientation, far-away coordinates,
    // a bad profile. Every output either succeeds or says why.
    let mut cases = vec![Schedule::new(Status::Stuck, Printer::default(), vec![], vec![], vec![vec![]])];
    let mut s = sticks().clone();
    s.vertices[1] = s.vertices[0];
    cases.push(s);
    let mut s = sticks().clone();
    s.steps[0].orientation = [0.0, 0.0, 0.0];
    cases.push(s);
    let mut s = bunny().clone();
    s.vertices.iter_mut().for_each(|v| v[0] *= 1e200);
    cases.push(s);
    let mut s = bunny().clone();
    s.printer.gcode.wire_diameter_mm = -1.0;
    cases.push(s);
    // Stiffness figures that are not numbers, and too few of them.
    let mut s = sticks().clone();
    let odd = wireplan::schedule::StepStiffness { max_deflection_mm: f64::NAN, start_compliance_mm_per_n: Some(f64::NAN), end_compliance_mm_per_n: Some(f64::INFINITY) };
    s.stiffness = Some(wireplan::stiffness::summarise(wireplan::stiffness::material_from_profile(&s.printer), vec![odd; s.steps.len()]));
    cases.push(s.clone());
    s.stiffness.as_mut().unwrap().per_step.clear();
    cases.push(s);
    for (i, s) in cases.iter().enumerate() {
        let results = [
            wireplan::output::gcode_text(s).map(|_| ()).map_err(|e| e.to_string()),
            wireplan::output::annotated_3mf_bytes(s).map(|_| ()).map_err(|e| e.to_string()),
            wireplan::output::core_3mf_bytes(s).map(|_| ()).map_err(|e| e.to_string()),
            render_svg(s, &View::default()).map(|_| ()).map_err(|e| e.to_string()),
            render_png(s, &View { width: 64, height: 64, ..View::default() }).map(|_| ()).map_err(|e| e.to_string()),
            render_svg(s, &View { colouring: Colouring::Compliance, ..View::default() }).map(|_| ()).map_err(|e| e.to_string()),
            render_html(s).map(|_| ()).map_err(|e| e.to_string()),
        ];
        for e in results.iter().filter_map(|r| r.as_ref().err()) {
            assert!(!e.is_empty() && !e.ends_with('.') && e.chars().next().is_some_and(|c| !c.is_uppercase()), "case {i}: {e}");
        }
    }
    assert!(wireplan::output::gcode_text(&cases[2]).unwrap_err().to_string().starts_with("step 0 (edge"));
    assert!(wireplan::output::annotated_3mf_bytes(&cases[1]).unwrap_err().to_string().contains("zero length"));
    assert!(wireplan::output::annotated_3mf_bytes(&cases[4]).unwrap_err().to_string().contains("wire_diameter_mm"));
    // Mutated packages: the reader refuses or reads, never panics.
    let bytes = wireplan::output::annotated_3mf_bytes(sticks()).unwrap();
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    for _ in 0..300 {
        let mut m = bytes.clone();
        for _ in 0..1 + next() % 4 {
            let at = (next() % m.len() as u64) as usize;
            m[at] = next() as u8;
        }
        if next() % 5 == 0 {
            m.truncate((next() % m.len() as u64) as usize);
        }
        let _ = io::read_schedule_bytes(&m, Path::new("mutated.3mf"), &ReadLimits::default());
    }
}
