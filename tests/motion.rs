//! The moves between strands (`wireplan::motion`, through the G-code writer): what they cost
//! against the unsafe moves the writer made before (a 2 mm lift, the turn at that height, one
//! straight travel, a 2 mm approach), the machine's Z limit, and the printed example's moves.
//! Whether they are safe is `simulate`'s to judge (tests/simulate.rs).

use std::path::Path;
use std::sync::OnceLock;

use glam::{DMat3, DVec3};
use wireplan::collide::{collide, CollideOptions};
use wireplan::io::{self, ReadLimits};
use wireplan::plan::{plan, PlanOptions};
use wireplan::{place, PlaceOptions, Printer, Schedule, Status, UpAxis, WireMesh};

/// Every shared mesh at 80 mm (up +y) and every shared frame at its own size (up +z), as
/// `wireplan plan` plans them with the default profile: (name, schedule).
pub(crate) fn shared_plans() -> &'static [(String, Schedule)] {
    static S: OnceLock<Vec<(String, Schedule)>> = OnceLock::new();
    S.get_or_init(|| {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
        let mut inputs: Vec<(std::path::PathBuf, UpAxis, Option<f64>)> = Vec::new();
        for (dir, ext, up, height) in [("meshes", "obj", UpAxis::PosY, Some(80.0)), ("frames", "json", UpAxis::PosZ, None)] {
            let mut files: Vec<_> = std::fs::read_dir(root.join(dir)).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|e| e == ext)).collect();
            files.sort();
            inputs.extend(files.into_iter().map(|p| (p, up, height)));
        }
        let printer = Printer::default();
        inputs
            .into_iter()
            .map(|(path, up, height)| {
                let (raw, _) = io::read_mesh(&path, &ReadLimits::default()).unwrap();
                let (mesh, _) = WireMesh::try_new(raw).unwrap();
                let (mesh, _) = place(&mesh, &PlaceOptions { up, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: height }).unwrap();
                let dirs = printer.orientations();
                let g = collide(&mesh, &printer, &dirs, &CollideOptions::default()).unwrap();
                let s = plan(&mesh, &printer, &dirs, &g, &PlanOptions::default());
                (path.file_name().unwrap().to_string_lossy().into_owned(), s)
            })
            .collect()
    })
}

/// The time of a G-code text at its own feeds, read independently of the writer: each move
/// takes its X Y Z length at the modal F (mm/min), or, when only B and C move, the length of
/// (ΔB, ΔC) at F (deg/min); `G4 P` dwells in ms.
fn gcode_time_s(text: &str, b: char, c: char) -> f64 {
    let (mut pos, mut rot, mut f, mut t) = ([f64::NAN; 3], [0.0f64; 2], 1.0f64, 0.0);
    for line in text.lines() {
        let code = line.split(';').next().unwrap().trim();
        let mut words = code.split_whitespace();
        let Some(cmd) = words.next() else { continue };
        let get = |l: char| code.split_whitespace().skip(1).find_map(|w| w.strip_prefix(l).map(|n| n.parse::<f64>().unwrap()));
        match cmd {
            "G4" => t += get('P').unwrap_or(0.0) / 1000.0,
            "G0" | "G1" => {
                f = get('F').unwrap_or(f);
                let new = [get('X').unwrap_or(pos[0]), get('Y').unwrap_or(pos[1]), get('Z').unwrap_or(pos[2])];
                let new_rot = [get(b).unwrap_or(rot[0]), get(c).unwrap_or(rot[1])];
                let d = if pos.iter().all(|v| v.is_finite()) { DVec3::from(new).distance(DVec3::from(pos)) } else { 0.0 };
                let r = (new_rot[0] - rot[0]).hypot(new_rot[1] - rot[1]);
                t += if d > 0.0 { d } else { r } / f * 60.0;
                (pos, rot) = (new, new_rot);
            }
            _ => {}
        }
    }
    t
}

/// The time of the moves the writer made before they were planned: after each strand that
/// does not go on, a lift of `lift_mm`, the turn at that height, one straight travel above
/// the next start and an approach of `lift_mm`; strands at the wire feed and the dwells.
fn unsafe_reference_time_s(s: &Schedule) -> f64 {
    let g = &s.printer.gcode;
    let k = &s.printer.kinematics;
    let machine = |b: f64, c: f64, v: usize| {
        let r = DMat3::from_rotation_y(b.to_radians()) * DMat3::from_rotation_z(c.to_radians());
        DVec3::from(k.pivot_mm) + r * DVec3::from(s.vertices[v])
    };
    let mut t = 0.0;
    let mut prev: Option<(usize, f64, f64)> = None;
    for st in &s.steps {
        let (b, c) = (st.platform.b_deg, st.platform.c_deg);
        let p = machine(b, c, st.from);
        if let Some((v, pb, pc)) = prev {
            if v != st.from || (pb, pc) != (b, c) {
                let at = machine(pb, pc, v);
                t += (2.0 * g.lift_mm + at.distance(p)) / g.travel_feed_mm_min * 60.0;
                t += (b - pb).hypot(c - pc) / g.rotary_feed_deg_min * 60.0;
            }
        }
        t += DVec3::from(s.vertices[st.from]).distance(DVec3::from(s.vertices[st.to])) / g.wire_feed_mm_min * 60.0 + g.dwell_ms / 1000.0;
        prev = Some((st.to, b, c));
    }
    t
}

#[test]
fn safe_moves_cost_at_most_a_quarter_more_than_the_unsafe_ones() {
    let mut report = String::new();
    for (name, s) in shared_plans() {
        assert_eq!(s.status, Status::Complete, "{name}");
        let text = wireplan::output::gcode_text(s).unwrap_or_else(|e| panic!("{name}: {e}"));
        let safe = gcode_time_s(&text, 'B', 'C');
        let before = unsafe_reference_time_s(s);
        // The header's estimate is the same figure.
        let header = text.lines().find_map(|l| l.strip_prefix("; estimated time ")).unwrap();
        let minutes: f64 = header.split_whitespace().next().unwrap().parse().unwrap();
        assert!((minutes - safe / 60.0).abs() <= 0.051, "{name}: header says {minutes} min, the moves take {} min", safe / 60.0);
        report.push_str(&format!("{name}: {:.1} -> {:.1} min ({:.3}x)\n", before / 60.0, safe / 60.0, safe / before));
        assert!(safe <= 1.25 * before, "{name}: {safe:.0} s against {before:.0} s before\n{report}");
        assert!(safe >= before * 0.999, "{name}: safe moves cannot be shorter than the direct ones: {safe:.0} s against {before:.0} s");
    }
    eprintln!("{report}");
}

#[test]
fn a_print_that_needs_more_z_than_the_machine_has_is_refused_naming_the_step() {
    let (name, s) = &shared_plans().iter().find(|(n, _)| n == "bunny_quad_im60.obj").unwrap();
    let mut s = s.clone();
    let top = s.vertices.iter().map(|v| v[2]).fold(0.0, f64::max);
    s.printer.kinematics.z_max_mm = top * 0.5;
    let e = wireplan::output::gcode_text(&s).unwrap_err().to_string();
    assert!(e.starts_with("step ") && e.contains("(edge ") && e.contains("above kinematics.z_max_mm"), "{name}: {e}");
    // With room above the model, the same plan writes.
    s.printer.kinematics.z_max_mm = top + 200.0;
    wireplan::output::gcode_text(&s).unwrap();
}

/// A vertex far beyond any machine (a schedule in the wrong unit, a corrupt file: the
/// fuzzer found one at 2·10⁹⁰ mm that took 14 s to refuse) is refused before any move is
/// planned, naming the step and the vertex.
#[test]
fn a_vertex_beyond_any_machine_is_refused_before_planning_moves_naming_it() {
    let (name, s) = &shared_plans().iter().find(|(n, _)| n == "bunny_quad_im60.obj").unwrap();
    let mut s = s.clone();
    let v = s.steps[3].to;
    s.vertices[v][0] = 2.0e90;
    let e = wireplan::output::gcode_text(&s).unwrap_err().to_string();
    assert!(e.contains(&format!("vertex {v} lies 2.000000e90 mm from the platform's centre, beyond 1000 mm")), "{name}: {e}");
    // 900 mm away is far, but a machine could reach it: no such refusal.
    s.vertices[v][0] = 900.0;
    if let Err(e) = wireplan::output::gcode_text(&s) {
        assert!(!e.to_string().contains("from the platform's centre"), "{name}: {e}");
    }
}

#[test]
fn moves_between_strands_never_extrude_or_turn_while_moving() {
    let (_, s) = &shared_plans().iter().find(|(n, _)| n == "spot_control_mesh.obj").unwrap();
    let text = wireplan::output::gcode_text(s).unwrap();
    let mut starts = 0;
    let mut after_extrusion = false;
    for line in text.lines() {
        let code = line.split(';').next().unwrap();
        let has = |l: char| code.split_whitespace().skip(1).any(|w| w.starts_with(l));
        if code.starts_with("G1") && has('E') {
            assert!(!has('B') && !has('C'), "{line}");
            after_extrusion = true;
        } else if code.starts_with("G0") {
            assert!(!has('E'), "{line}");
            assert!(!(has('B') || has('C')) || !(has('X') || has('Y') || has('Z')), "turns and moves in one line: {line}");
            if after_extrusion {
                starts += 1;
                after_extrusion = false;
            }
        }
    }
    assert!(starts > 0);
}

#[test]
fn simulate_finds_no_colliding_move_on_any_shared_plan() {
    let mut report = String::new();
    for (name, s) in shared_plans() {
        let text = wireplan::output::gcode_text(s).unwrap_or_else(|e| panic!("{name}: {e}"));
        let r = wireplan::simulate::simulate_text(&text, s).unwrap_or_else(|e| panic!("{name}: {e}"));
        report.push_str(&format!("{name}: {} moves, {} starts, {} colliding, lift {:.0} mm, {:.1} min\n", r.moves, r.extrusion_starts, r.colliding_moves, r.lift_mm, r.print_time_s / 60.0));
        assert_eq!(r.extrusions, s.steps.len(), "{name}");
        assert_eq!(r.colliding_moves, 0, "{name}: {:?}\n{report}", r.collisions.iter().take(3).collect::<Vec<_>>());
        // After G28 the position is unknown: a platform turn to the first pose, if any, and the
        // travel to the first node go untested, and nothing after them.
        let before_known = text
            .lines()
            .map(|l| l.split(';').next().unwrap().trim())
            .filter(|l| l.starts_with("G0") || l.starts_with("G1"))
            .position(|l| ['X', 'Y', 'Z'].iter().all(|&a| l.split_whitespace().any(|w| w.starts_with(a))))
            .unwrap_or_else(|| panic!("{name}: no move gives the whole position"))
            + 1;
        assert!(before_known <= 2, "{name}: {before_known} moves before the position is known");
        assert_eq!(r.untested_moves, before_known, "{name}: only the moves from the unknown home position go untested");
    }
    eprintln!("{report}");
}

/// The value of axis word `letter` on a G-code line, if it has one.
fn word(line: &str, letter: char) -> Option<f64> {
    line.split(';').next().unwrap().split_whitespace().skip(1).find_map(|w| w.strip_prefix(letter).and_then(|n| n.parse().ok()))
}

#[test]
fn every_preset_plans_a_shared_mesh_with_its_own_letters_within_its_limits() {
    let mesh = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/meshes/spot_control_mesh.obj");
    let dir = std::env::temp_dir().join(format!("wireplan-presets-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bin = env!("CARGO_BIN_EXE_wireplan");
    let listed = std::process::Command::new(bin).args(["printer", "--list"]).output().unwrap();
    let listed = String::from_utf8(listed.stdout).unwrap();
    for (name, _) in wireplan::printer::PRESETS {
        assert!(listed.lines().any(|l| l.split_whitespace().next() == Some(name)), "{name} not listed:\n{listed}");
        let shown = std::process::Command::new(bin).args(["printer", "--show", name]).output().unwrap();
        let p = Printer::from_toml(&String::from_utf8(shown.stdout).unwrap()).unwrap();
        let (plan, gcode) = (dir.join(format!("{name}.plan.json")), dir.join(format!("{name}.gcode")));
        let out = std::process::Command::new(bin).args(["plan", mesh, "--height", "60", "--printer", name, "-q", "-o"]).arg(&plan).arg("--gcode").arg(&gcode).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        let s = io::read_schedule(&plan).unwrap();
        assert_eq!(s.printer, p, "{name}: the plan carries the preset");
        let text = std::fs::read_to_string(&gcode).unwrap();
        assert!(text.contains(&format!("\n; profile: {name}\n")), "{name}: the header names the preset");
        let k = &p.kinematics;
        let (bl, cl) = (k.b_axis.chars().next().unwrap(), k.c_axis.chars().next().unwrap());
        let mut turns = 0;
        for line in text.lines().filter(|l| l.starts_with("G0") || l.starts_with("G1")) {
            for w in line.split(';').next().unwrap().split_whitespace().skip(1) {
                let letter = w.chars().next().unwrap();
                assert!("XYZEF".contains(letter) || letter == bl || letter == cl, "{name}: foreign axis word {w} in {line}");
            }
            if let Some(b) = word(line, bl) {
                assert!(b >= k.b_min_deg - 1e-9 && b <= k.b_max_deg + 1e-9, "{name}: {line}");
                turns += 1;
            }
            if let Some(z) = word(line, 'Z') {
                assert!(z <= k.z_max_mm + 1e-9, "{name}: above z_max: {line}");
            }
        }
        assert!(turns > 0, "{name}: the platform never turns");
        let r = wireplan::simulate::simulate_files(&gcode, &plan).unwrap();
        assert_eq!(r.colliding_moves, 0, "{name}: {:?}", r.collisions.first());
    }
    let open5x = std::fs::read_to_string(dir.join("open5x.gcode")).unwrap();
    assert!(open5x.contains(" U") && open5x.contains(" V") && !open5x.contains(" B") && !open5x.contains(" C"), "open5x writes U/V only");
    assert!(open5x.contains("\nT0 ") && open5x.contains("\nM109 S210"), "RRF selects the tool, then heats it");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every G-code ends with the platform level: the planner turns it back after the last
/// strand, above the turn height, so the profile's end block never has to (open5x's once
/// levelled the bed 2 mm above the print and swept the spot's last strands through the
/// nozzle: simulate caught it). On the shared plans and on the spot with every preset, the
/// last tilt word is 0 (C may stay where it is: it turns the platform in its own plane) and
/// no move collides.
#[test]
fn every_print_ends_with_the_platform_level_and_no_move_colliding() {
    let mesh = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/meshes/spot_control_mesh.obj");
    let mut cases: Vec<(String, Schedule)> = shared_plans().to_vec();
    for (name, _) in wireplan::printer::PRESETS {
        let printer = Printer::preset(name).unwrap();
        let (raw, _) = io::read_mesh(Path::new(mesh), &ReadLimits::default()).unwrap();
        let (m, _) = WireMesh::try_new(raw).unwrap();
        let (m, _) = place(&m, &PlaceOptions { up: UpAxis::PosY, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: Some(60.0) }).unwrap();
        let dirs = printer.orientations();
        let g = collide(&m, &printer, &dirs, &CollideOptions::default()).unwrap();
        cases.push((format!("spot at 60 mm, {name}"), plan(&m, &printer, &dirs, &g, &PlanOptions::default())));
    }
    let mut tilted = 0;
    for (name, s) in &cases {
        let text = wireplan::output::gcode_text(s).unwrap_or_else(|e| panic!("{name}: {e}"));
        let k = &s.printer.kinematics;
        let (bl, cl) = (k.b_axis.chars().next().unwrap(), k.c_axis.chars().next().unwrap());
        let Some(last) = s.steps.last().map(|st| st.platform) else {
            continue;
        };
        tilted += usize::from(last.b_deg != 0.0);
        let (mut b, mut c) = (None, None);
        for line in text.lines().filter(|l| l.starts_with("G0") || l.starts_with("G1")) {
            b = word(line, bl).or(b);
            c = word(line, cl).or(c);
        }
        assert!(b.is_none_or(|b| b == 0.0), "{name}: ends at {bl}{b:?} {cl}{c:?}");
        let r = wireplan::simulate::simulate_text(&text, s).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(r.colliding_moves, 0, "{name}: {:?}", r.collisions.first());
    }
    assert!(tilted > 0, "no plan ends tilted: the test shows nothing");
}
