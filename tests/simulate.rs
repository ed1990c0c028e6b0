//! `wireplan simulate`: hand-built scenes with an exact verdict (a travel through a post
//! and above it, a platform turn that sweeps a post into the nozzle and the same turn high
//! above, a travel below the platform, approaches onto a vertex and through a strand);
//! the bundled example's real G-code corrupted (a diagonal travel through the part, a
//! platform turn at 2 mm, a travel below the platform), each found at its line; agreement
//! with `check` on the extruding moves; other kinematics giving the same verdicts; bad
//! input refused with exit 2; the time estimate to the second.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use glam::{DMat3, DVec3};
use wireplan::simulate::{simulate_text, Hit, MoveKind, SimErrorKind, SimReport};
use wireplan::{Printer, Schedule, Status, Step};

const UP: [f64; 3] = [0.0, 0.0, 1.0];

fn wireplan() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wireplan"))
}

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("simulate");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A plan of straight strands printed in order with a vertical nozzle: strand i is edge i
/// from vertex `strands[i].0` to `strands[i].1`.
fn plan(vertices: &[[f64; 3]], strands: &[(usize, usize)]) -> Schedule {
    let edges = strands.iter().map(|&(a, b)| [a, b]).collect();
    let mut s = Schedule::new(Status::Complete, Printer::default(), vertices.to_vec(), edges, vec![]);
    for (i, &(a, b)) in strands.iter().enumerate() {
        s.steps.push(Step { edge: i, from: a, to: b, orientation: UP, strip: i, platform: Default::default() });
    }
    s
}

/// G-code lines after the header: `G90`, `M83`, then `body` (one command a line).
fn gcode(body: &[&str]) -> String {
    let mut s = String::from("; wireplan test scene\nG90\nM83\n");
    for l in body {
        s.push_str(l);
        s.push('\n');
    }
    s
}

/// The line number (1-based) of the `n`-th line of `body` in [`gcode`]'s text.
fn line_of(n: usize) -> usize {
    n + 3
}

/// The colliding moves as (line, kind, strand step hit or None, platform hit).
fn verdict(r: &SimReport) -> Vec<(usize, MoveKind, Option<usize>, bool)> {
    r.collisions
        .iter()
        .map(|c| {
            let step = c.hits.iter().find_map(|h| match h {
                Hit::Strand { step, .. } => Some(*step),
                Hit::Platform { .. } => None,
            });
            (c.line, c.kind, step, c.hits.iter().any(|h| matches!(h, Hit::Platform { .. })))
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// Hand-built scenes

/// A 30 mm post at the origin, then a 10 mm post at x = 40; between them a travel at
/// `travel_z` (through the first post at 10, above it at 32).
fn posts(travel_z: &str) -> (Schedule, String, usize) {
    let s = plan(&[[0.0, 0.0, 0.0], [0.0, 0.0, 30.0], [40.0, 0.0, 0.0], [40.0, 0.0, 10.0]], &[(0, 1), (2, 3)]);
    let body = [
        "G0 X0 Y0 Z2 F3000",
        "G0 Z0",
        "G1 X0 Y0 Z30 E1 F300",
        "G4 P500",
        "G0 Z32 F3000",
        "G0 X-20 Y0 Z32",
        &format!("G0 X-20 Y0 Z{travel_z}"),
        &format!("G0 X40 Y0 Z{travel_z}"),
        "G0 Z0",
        "G1 X40 Y0 Z10 E0.5 F300",
        "G0 Z12 F3000",
    ];
    (s, gcode(&body), line_of(8))
}

#[test]
fn a_travel_through_a_post_collides_and_above_it_does_not() {
    let (s, text, line) = posts("10");
    let r = simulate_text(&text, &s).unwrap();
    assert_eq!(verdict(&r), vec![(line, MoveKind::Travel, Some(0), false)], "{}", r.text("posts", 20));
    assert_eq!(r.colliding_by_kind.travel, 1);
    let (s, text, _) = posts("32");
    let r = simulate_text(&text, &s).unwrap();
    assert_eq!(r.colliding_moves, 0, "{}", r.text("posts", 20));
    assert_eq!((r.by_kind.extrude, r.by_kind.lift, r.by_kind.travel, r.by_kind.approach), (2, 2, 3, 2));
    assert_eq!(r.extrusion_starts, 2);
}

/// A 30 mm post at 60° on the circle of radius 20, then a 10 mm post at (20, 0); lifted to
/// `z` above the second, the platform turns C by −60°, which brings the first post to
/// where the nozzle is.
fn turn(z: &str) -> (Schedule, String, usize) {
    let s = plan(&[[10.0, 17.321, 0.0], [10.0, 17.321, 30.0], [20.0, 0.0, 0.0], [20.0, 0.0, 10.0]], &[(0, 1), (2, 3)]);
    let body = [
        "G0 X10 Y17.321 Z2 F3000",
        "G0 Z0",
        "G1 X10 Y17.321 Z30 E1 F300",
        "G0 Z32 F3000",
        "G0 X20 Y0 Z32",
        "G0 Z0",
        "G1 X20 Y0 Z10 E0.5 F300",
        &format!("G0 Z{z} F3000"),
        "G0 C-60",
    ];
    (s, gcode(&body), line_of(9))
}

#[test]
fn a_platform_turn_2_mm_above_a_strand_sweeps_a_post_into_the_nozzle() {
    let (s, text, line) = turn("12");
    let r = simulate_text(&text, &s).unwrap();
    assert_eq!(verdict(&r), vec![(line, MoveKind::Turn, Some(0), false)], "{}", r.text("turn", 20));
    assert!(r.exact_tests > 0 && r.bound_evaluations > r.exact_tests);
    let (s, text, _) = turn("50");
    let r = simulate_text(&text, &s).unwrap();
    assert_eq!(r.colliding_moves, 0, "{}", r.text("turn", 20));
    assert_eq!(r.by_kind.turn, 1);
}

#[test]
fn a_travel_below_the_platform_is_a_platform_collision() {
    let (s, _, _) = turn("12");
    let body = [
        "G0 X10 Y17.321 Z2 F3000",
        "G0 Z0",
        "G1 X10 Y17.321 Z30 E1 F300",
        "G0 Z32 F3000",
        "G0 X20 Y0 Z32",
        "G0 Z0",
        "G1 X20 Y0 Z10 E0.5 F300",
        "G0 Z12 F3000",
        "G0 X60 Y0 Z12",
        "G0 X70 Y0 Z-1",
        "G0 X70 Y0 Z5",
    ];
    let r = simulate_text(&gcode(&body), &s).unwrap();
    // Down below the plane, then the lift back (below it at its start).
    assert_eq!(verdict(&r), vec![(line_of(10), MoveKind::Travel, None, true), (line_of(11), MoveKind::Lift, None, true)], "{}", r.text("below", 20));
    assert_eq!(r.platform_collisions, 2);
    let Hit::Platform { point, .. } = &r.collisions[0].hits[0] else { panic!() };
    assert!(point[2] < 0.0);
}

/// Posts at x = ±5 joined by a bar at 10 mm, then a post at (0, 8): the bar starts at the
/// first post's top (approached vertically: the post is excused by the fixed ball), and
/// the last post is approached from `approach_from`.
fn bar(approach_from: &str) -> (Schedule, String) {
    let v = [[-5.0, 0.0, 0.0], [-5.0, 0.0, 10.0], [5.0, 0.0, 0.0], [5.0, 0.0, 10.0], [0.0, 8.0, 0.0], [0.0, 8.0, 6.0]];
    let s = plan(&v, &[(0, 1), (2, 3), (1, 3), (4, 5)]);
    let body = [
        "G0 X-5 Y0 Z2 F3000",
        "G0 Z0",
        "G1 X-5 Y0 Z10 E0.5 F300",
        "G0 Z12",
        "G0 X5 Y0 Z12",
        "G0 Z0",
        "G1 X5 Y0 Z10 E0.5 F300",
        "G0 Z12",
        "G0 X-5 Y0 Z12",
        "G0 Z10",
        "G1 X5 Y0 Z10 E0.5 F300",
        "G0 Z12",
        approach_from,
        "G0 X0 Y8 Z0",
        "G1 X0 Y8 Z6 E0.3 F300",
    ];
    (s, gcode(&body))
}

#[test]
fn approaches_onto_a_vertex_are_excused_and_through_a_strand_are_not() {
    // From straight above the last post's foot: clean, and so is the vertical approach onto
    // the first post's top (line 10), whose strand meets the tip there.
    let (s, text) = bar("G0 X0 Y8 Z14");
    let r = simulate_text(&text, &s).unwrap();
    assert_eq!(r.colliding_moves, 0, "{}", r.text("bar", 20));
    assert_eq!(r.by_kind.approach, 4, "{}", r.text("bar", 20));
    // From the other side of the bar, descending under it onto the foot.
    let (s, text) = bar("G0 X0 Y-4 Z14");
    let r = simulate_text(&text, &s).unwrap();
    assert_eq!(verdict(&r), vec![(line_of(14), MoveKind::Approach, Some(2), false)], "{}", r.text("bar", 20));
    // Without the first post's strand excused, the approach at line 10 would collide: the
    // post's top is at the tip. It is not, and the check rule agrees on the extrusions.
    assert_eq!(r.colliding_by_kind.extrude, 0);
}

#[test]
fn the_time_estimate_counts_feeds_rotations_and_dwells() {
    let s = plan(&[[30.0, 40.0, 0.0], [30.0, 40.0, 20.0]], &[(0, 1)]);
    let body = [
        "G0 X0 Y0 Z10 F6000", // from an unknown position: not timed
        "G0 X30 Y40 Z10",     // 50 mm at 6000 mm/min: 0.5 s
        "G0 Z0",              // 10 mm: 0.1 s
        "G1 X30 Y40 Z20 E1 F300", // 20 mm at 300: 4 s
        "G4 P500",            // 0.5 s
        "G0 Z25 F6000",       // 5 mm: 0.05 s
        "G0 B30 C40 F600",    // hypot(30°, 40°) = 50° at 600°/min: 5 s
        "G4 S2",              // 2 s
        "G0 F100",            // no motion, only the feed
        "G4 P250 ; a comment",// 0.25 s
    ];
    let r = simulate_text(&gcode(&body), &s).unwrap();
    assert!((r.print_time_s - 12.4).abs() < 1e-9, "{}", r.print_time_s);
    assert!((r.dwell_s - 2.75).abs() < 1e-12);
    assert_eq!((r.moves, r.untested_moves, r.extrusions, r.extrusion_starts), (6, 1, 1, 1));
    assert_eq!((r.by_kind.travel, r.by_kind.approach, r.by_kind.extrude, r.by_kind.lift, r.by_kind.turn), (2, 1, 1, 1, 1));
    assert!((r.lift_mm - 5.0).abs() < 1e-12 && (r.travel_mm - 65.0).abs() < 1e-12 && (r.rotation_deg - 70.0).abs() < 1e-12, "{r:?}");
}

#[test]
fn absolute_extrusion_and_rehoming() {
    let s = plan(&[[0.0, 0.0, 0.0], [0.0, 0.0, 10.0]], &[(0, 1)]);
    // M82: E counts up; a retraction (E going down) draws nothing; G92 E resets.
    let text = gcode(&["M82", "G92 E5", "G0 X0 Y0 Z2 F3000", "G0 Z0", "G1 E4 F1800", "G1 E5", "G1 X0 Y0 Z10 E5.5 F300", "G0 Z12"]);
    let r = simulate_text(&text, &s).unwrap();
    assert_eq!((r.extrusions, r.colliding_moves), (1, 0), "{r:?}");
    // After G28 the position is unknown: an extrusion then is refused.
    let text = gcode(&["G0 X0 Y0 Z2 F3000", "G0 Z0", "G28", "G1 X0 Y0 Z10 E0.5 F300"]);
    let e = simulate_text(&text, &s).unwrap_err();
    assert_eq!((e.line, e.kind), (Some(line_of(4)), SimErrorKind::Motion), "{e}");
}

// ---------------------------------------------------------------------------------------
// The bundled example

/// The bundled quad bunny planned by the CLI: (plan JSON, G-code) paths.
fn bundled() -> &'static (PathBuf, PathBuf) {
    static P: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    P.get_or_init(|| {
        let (json, gc) = (tmp("bunny.plan.json"), tmp("bunny.gcode"));
        let out = wireplan().args(["plan", "-q", "-o"]).arg(&json).arg("--gcode").arg(&gc).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        (json, gc)
    })
}

fn simulate(gcode: &Path, plan: &Path, json: bool) -> (Option<i32>, String, String) {
    let mut c = wireplan();
    c.arg("simulate").arg(gcode).arg("--plan").arg(plan);
    if json {
        c.arg("--json");
    }
    let out = c.output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn report(gcode: &Path, plan: &Path) -> serde_json::Value {
    let (code, out, err) = simulate(gcode, plan, true);
    assert!(matches!(code, Some(0 | 1)), "{err}");
    serde_json::from_str(&out).unwrap()
}

/// Where the machine is after line `n` (1-based) of `text`: X Y Z and the B, C values.
fn state_after(text: &str, n: usize) -> (DVec3, f64, f64) {
    let (mut m, mut b, mut c) = (DVec3::ZERO, 0.0, 0.0);
    for l in text.lines().take(n) {
        let code = l.split(';').next().unwrap();
        let mut w = code.split_whitespace();
        if !matches!(w.next(), Some("G0" | "G1")) {
            continue;
        }
        for t in w {
            let v: f64 = t[1..].parse().unwrap();
            match &t[..1] {
                "X" => m.x = v,
                "Y" => m.y = v,
                "Z" => m.z = v,
                "B" => b = v,
                "C" => c = v,
                _ => {}
            }
        }
    }
    (m, b, c)
}

/// The machine point of model point p at written B, C (default profile: pivot at the
/// origin, signs +1), by the README's convention.
fn machine(p: DVec3, b: f64, c: f64) -> DVec3 {
    DMat3::from_rotation_y(b.to_radians()) * DMat3::from_rotation_z(c.to_radians()) * p
}

/// `text` with `lines` inserted after line `after`; the new lines' numbers.
fn insert(text: &str, after: usize, lines: &[String]) -> (String, Vec<usize>) {
    let mut out: Vec<String> = text.lines().map(str::to_string).collect();
    for (k, l) in lines.iter().enumerate() {
        out.insert(after + k, l.clone());
    }
    (out.join("\n") + "\n", (0..lines.len()).map(|k| after + k + 1).collect())
}

/// The line just after the dwell that follows the `k`-th extruding move.
fn after_extrusion(text: &str, k: usize) -> usize {
    let mut seen = 0;
    for (i, l) in text.lines().enumerate() {
        if l.starts_with("G1 ") && l.contains(" E") {
            if seen == k {
                return i + 2; // the G4 after it
            }
            seen += 1;
        }
    }
    panic!("no extrusion {k}");
}

fn colliding(v: &serde_json::Value) -> Vec<(usize, String, bool)> {
    v["collisions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let platform = c["hits"].as_array().unwrap().iter().any(|h| h["with"] == "platform");
            (c["line"].as_u64().unwrap() as usize, c["kind"].as_str().unwrap().to_string(), platform)
        })
        .collect()
}

#[test]
fn the_bundled_gcode_replays_and_its_extrusions_agree_with_check() {
    let (json, gc) = bundled();
    let out = wireplan().arg("check").arg(json).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "check accepts the bundled plan");
    let t0 = std::time::Instant::now();
    let v = report(gc, json);
    let secs = t0.elapsed().as_secs_f64();
    assert_eq!(v["extrusions"], 468);
    assert_eq!(v["by_kind"]["extrude"], 468);
    assert_eq!(v["colliding_by_kind"]["extrude"], 0, "every strand of a plan check accepts is clean");
    assert!(secs < 5.0, "{secs} s");
    // Deterministic, and the text names every colliding move up to the cap.
    let (code, text, _) = simulate(gc, json, false);
    assert_eq!(code, Some(if v["colliding_moves"] == 0 { 0 } else { 1 }));
    assert_eq!(report(gc, json), v);
    assert!(text.contains(" moves (468 extrude, "), "{text}");
}

#[test]
fn extrusions_of_plans_check_accepts_are_clean() {
    use wireplan::collide::{collide, CollideOptions};
    use wireplan::plan::PlanOptions;
    use wireplan::{generate, place, PlaceOptions, UpAxis, WireMesh};
    let p = Printer::default();
    let dirs = p.orientations();
    for (name, raw) in [("quad sphere", generate::quad_sphere(4, 30.0)), ("standing torus", generate::torus(25.0, 8.0, 16, 8, true)), ("tube", generate::tube(20.0, 40.0, 12, 6))] {
        let (mesh, _) = WireMesh::try_new(raw).unwrap();
        let opts = PlaceOptions { up: UpAxis::PosZ, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: None };
        let (mesh, _) = place(&mesh, &opts).unwrap();
        let g = collide(&mesh, &p, &dirs, &CollideOptions::default()).unwrap();
        let s = wireplan::plan::plan(&mesh, &p, &dirs, &g, &PlanOptions::default());
        assert!(wireplan::check_schedule(&s).valid, "{name}");
        let r = simulate_text(&wireplan::output::gcode_text(&s).unwrap(), &s).unwrap();
        assert_eq!((r.extrusions, r.colliding_by_kind.extrude), (s.steps.len(), 0), "{name}: {}", r.text(name, 5));
    }
}

#[test]
fn corrupted_bundled_gcode_is_caught_at_its_lines() {
    let (json, gc) = bundled();
    let text = std::fs::read_to_string(gc).unwrap();
    let base: Vec<(usize, String, bool)> = colliding(&report(gc, json));
    let write = |name: &str, t: &str| {
        let p = tmp(name);
        std::fs::write(&p, t).unwrap();
        p
    };
    let fmt = |m: DVec3| format!("X{:.3} Y{:.3} Z{:.3}", m.x, m.y, m.z);
    let after = after_extrusion(&text, 250);
    let (node, b, c) = state_after(&text, after);

    // A diagonal travel from the node down through the part to beside its foot, and back.
    let inside = machine(DVec3::new(0.0, -60.0, 3.0), b, c);
    let (t, lines) = insert(&text, after, &[format!("G0 {}", fmt(inside)), format!("G0 {}", fmt(node))]);
    let found = colliding(&report(&write("through.gcode", &t), json));
    // The way back ends at the node: an approach when the next strand starts there.
    for (&l, kinds) in lines.iter().zip([&["travel"][..], &["travel", "approach"][..]]) {
        assert!(found.iter().any(|(fl, kind, _)| *fl == l && kinds.contains(&kind.as_str())), "line {l} not found as a colliding {kinds:?}: {found:?}");
    }
    assert_eq!(found.len(), base.len() + 2, "only the two inserted moves are new");

    // A platform turn 2 mm above a node: C a quarter turn and back. Whether it sweeps a strand
    // into the nozzle depends on the strands around the node, so the first of a few nodes
    // where it does is taken; at that node the turn, and only the moves it adds, collide.
    let turned = [250, 200, 300, 150, 350].iter().find_map(|&k| {
        let after = after_extrusion(&text, k);
        let (node, _, c) = state_after(&text, after);
        let lifted = node + DVec3::Z * 2.0;
        let (t, lines) = insert(&text, after, &[format!("G0 Z{:.3}", lifted.z), format!("G0 C{:.3}", c + 90.0), format!("G0 C{c:.3}"), format!("G0 Z{:.3}", node.z)]);
        let found = colliding(&report(&write("turn.gcode", &t), json));
        found.iter().any(|(fl, kind, _)| *fl == lines[1] && kind == "turn").then_some((found, lines))
    });
    let (found, lines) = turned.expect("a quarter turn 2 mm above one of five nodes collides");
    assert!(base.is_empty(), "the bundled G-code replays clean: {base:?}");
    assert!(found.iter().all(|(fl, _, _)| lines.contains(fl)), "only inserted moves collide: {found:?}");

    // A travel out to beside the part and below the platform plane, and back up.
    let below = machine(DVec3::new(75.0, 0.0, -3.0), b, c);
    let high = machine(DVec3::new(70.0, 0.0, 20.0), b, c) + DVec3::Z * 60.0;
    let up = node + DVec3::Z * 60.0;
    let (t, lines) = insert(&text, after, &[format!("G0 Z{:.3}", up.z), format!("G0 {}", fmt(high)), format!("G0 {}", fmt(below)), format!("G0 {}", fmt(high)), format!("G0 {}", fmt(up)), format!("G0 Z{:.3}", node.z)]);
    let found = colliding(&report(&write("below.gcode", &t), json));
    assert!(found.iter().any(|&(fl, ref kind, platform)| fl == lines[2] && kind == "travel" && platform), "line {} not found below the platform: {found:?}", lines[2]);
}

#[test]
fn other_letters_pivot_and_signs_give_the_same_verdicts() {
    let (json, gc) = bundled();
    let mut s: Schedule = wireplan::io::read_schedule(json).unwrap();
    let k = &mut s.printer.kinematics;
    k.pivot_mm = [150.0, -40.0, 25.0];
    k.b_axis = "U".into();
    k.c_axis = "V".into();
    k.b_sign = -1.0;
    k.c_sign = -1.0;
    let text = wireplan::output::gcode_text(&s).unwrap();
    let r = simulate_text(&text, &s).unwrap();
    let v = report(gc, json);
    assert_eq!(r.colliding_moves as u64, v["colliding_moves"].as_u64().unwrap(), "{}", r.text("uv", 5));
    assert_eq!(r.by_kind.turn as u64, v["by_kind"]["turn"].as_u64().unwrap());
    // The default letters are now unknown to the profile.
    let default_text = std::fs::read_to_string(gc).unwrap();
    let e = simulate_text(&default_text, &s).unwrap_err();
    assert!(e.message.contains("the letter B is not an axis"), "{e}");
}

// ---------------------------------------------------------------------------------------
// Bad input

#[test]
fn bad_input_is_refused_with_exit_2_and_the_file_named() {
    let (json, gc) = bundled();
    let text = std::fs::read_to_string(gc).unwrap();
    let write = |name: &str, t: &[u8]| {
        let p = tmp(name);
        std::fs::write(&p, t).unwrap();
        p
    };
    let expect = |gcode: &Path, plan: &Path, want: &str| {
        let (code, _, err) = simulate(gcode, plan, false);
        assert_eq!(code, Some(2), "{}: {err}", gcode.display());
        assert!(err.contains(want), "{}: wanted {want:?} in {err}", gcode.display());
        assert!(!err.contains("panicked"), "{err}");
    };
    // Not wireplan's G-code.
    let cura = write("cura.gcode", b";FLAVOR:Marlin\nG28\nG1 X10 Y10 Z0.3 E1 F1200\n");
    expect(&cura, json, "cura.gcode: line 3: not wireplan's G-code");
    // Relative positioning.
    let g91 = write("g91.gcode", text.replacen("G90", "G91", 1).as_bytes());
    expect(&g91, json, "relative positioning (G91) is not supported");
    // Garbage, and a word that does not parse.
    let mut noise = b"; wireplan\n".to_vec();
    let mut x = 12345u32;
    for _ in 0..4000 {
        x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
        noise.push((x >> 16) as u8);
    }
    expect(&write("garbage.gcode", &noise), json, "garbage.gcode");
    expect(&write("word.gcode", text.replacen("G1 X", "G1 X1e5 X", 1).as_bytes()), json, "does not parse");
    // A plan that does not match: another mesh, a step missing, a vertex moved.
    let tetra = tmp("tetra.plan.json");
    let obj = tmp("tetra.obj");
    assert!(wireplan().args(["example", "tetrahedron", "-o"]).arg(&obj).status().unwrap().success());
    assert!(wireplan().args(["plan", "-q", "--up", "+z"]).arg(&obj).arg("-o").arg(&tetra).status().unwrap().success());
    expect(gc, &tetra, "the G-code does not match the plan");
    let mut s: Schedule = wireplan::io::read_schedule(json).unwrap();
    s.steps.pop();
    let missing = write("missing.plan.json", s.to_json().as_bytes());
    expect(gc, &missing, "extruding move 468 has no step, the plan has 467 steps");
    let mut s: Schedule = wireplan::io::read_schedule(json).unwrap();
    let v = s.steps[100].to;
    s.vertices[v][0] += 0.5;
    let first = s.steps.iter().position(|st| st.from == v || st.to == v).unwrap();
    let moved = write("moved.plan.json", s.to_json().as_bytes());
    expect(gc, &moved, &format!("but step {first} draws edge"));
    // Files that are not there, and a plan that is not one.
    expect(&tmp("nowhere.gcode"), json, "nowhere.gcode");
    expect(gc, gc, "bunny.gcode");
}

#[test]
fn moves_that_cannot_be_replayed_are_refused_at_their_line() {
    let s = plan(&[[0.0, 0.0, 0.0], [0.0, 0.0, 10.0]], &[(0, 1)]);
    let cases: [(&[&str], usize, SimErrorKind, &str); 9] = [
        (&["G0 X0 Y0 Z2", "G0 Z0", "G1 Z10 E1 F300"], 1, SimErrorKind::Motion, "no feed rate"),
        (&["G0 X0 Y0 Z2 F3000", "G0 Z0", "G1 Z10 B5 E1 F300"], 3, SimErrorKind::Motion, "an extruding move turns the platform"),
        (&["G0 X0 Y0 Z2 F3000", "G0 C3600.5"], 2, SimErrorKind::Unsupported, "more than 3600°"),
        (&["G0 X0 Y0 Z2 F3000", "G0 Y-2020000"], 2, SimErrorKind::Unsupported, "more than 100 m about the print (2020000 mm)"),
        (&["G0 X0 Y150000 Z0 F3000", "G0 C-45"], 2, SimErrorKind::Unsupported, "more than 100 m about the print (117810 mm)"),
        (&["G0 X0 Y0 Z2 F0"], 1, SimErrorKind::Syntax, "is not positive"),
        (&["G0 X0 Y0 Z2 U1 F3000"], 1, SimErrorKind::Syntax, "the letter U is not an axis of the plan's profile (a move takes X Y Z E F B C)"),
        (&["G0 X0 Y0 Z2 F3000", "G0 Z0", "G1 Z10 E1 F300", "G0 Z12", "G0 Z0", "G1 Z10 E1"], 6, SimErrorKind::Mismatch, "extruding move 2 has no step, the plan has 1 steps"),
        (&["G0 X0 Y0 Z2 F3000", "G0 Z0", "G1 X0.03 Y0 Z10 E1 F300"], 3, SimErrorKind::Mismatch, "draws (0.000, 0.000, 0.000) → (0.030, 0.000, 10.000) in the model frame, but step 0 draws edge 0"),
    ];
    for (body, line, kind, want) in cases {
        let e = simulate_text(&gcode(body), &s).unwrap_err();
        assert_eq!((e.line, e.kind), (Some(line_of(line)), kind), "{body:?}: {e}");
        assert!(e.message.contains(want), "{body:?}: {e}");
    }
    // Fewer extrusions than steps: no line to name.
    let e = simulate_text(&gcode(&["G0 X0 Y0 Z2 F3000"]), &s).unwrap_err();
    assert_eq!((e.line, e.kind), (None, SimErrorKind::Mismatch), "{e}");
    assert!(e.message.contains("it has 0 extruding moves, the plan 1 steps"), "{e}");
    // A plan that is itself invalid.
    let mut bad = s.clone();
    bad.steps[0].to = 7;
    assert_eq!(simulate_text(&gcode(&[]), &bad).unwrap_err().kind, SimErrorKind::Plan);
}

#[test]
fn mutated_gcode_never_panics() {
    let s = plan(&[[0.0, 0.0, 0.0], [0.0, 0.0, 10.0], [10.0, 0.0, 10.0]], &[(0, 1), (1, 2)]);
    let text = wireplan::output::gcode_text(&s).unwrap();
    assert_eq!(simulate_text(&text, &s).unwrap().colliding_moves, 0);
    let bytes = text.as_bytes();
    let mut x = 0x1234_5678u64;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let alphabet = b"GMXYZBCEF0123456789.-+ ;\n\tPS";
    for _ in 0..3000 {
        let mut t = bytes.to_vec();
        for _ in 0..(next() % 6 + 1) {
            let i = (next() % t.len() as u64) as usize;
            match next() % 3 {
                0 => t[i] = alphabet[(next() % alphabet.len() as u64) as usize],
                1 => {
                    t.remove(i);
                }
                _ => t.insert(i, alphabet[(next() % alphabet.len() as u64) as usize]),
            }
        }
        let _ = simulate_text(&String::from_utf8_lossy(&t), &s);
    }
}
