//! G-code for a schedule: machine XYZ and B/C from the profile's kinematics
//! (`crate::machine`), relative extrusion, one extruding move per strand, the safe moves
//! between strands that `crate::motion` chooses, and a cooling dwell at each node. Returns
//! text; writes no file, and plans neither strands nor moves.
//!
//! Per step, unless the strip goes on from the same vertex in the same pose: `G0 Z ; lift`
//! (straight up), `G0 B C ; turn the platform` (only when the pose changes, the tool point
//! fixed), `G0 X Y Z ; travel` (one straight move at a fixed pose), `G0 Z ; approach`
//! (straight down onto the start vertex); then one `G1` to the end vertex with
//! `E = length × (wire diameter / filament diameter)²` at `wire_feed_mm_min`, and
//! `G4 P<dwell_ms>`. The B/C words are exactly `steps[k].platform` times the profile's
//! signs. Numbers have three decimals, never `-0.000`.

use glam::DVec3;

use crate::machine::{within_limits, MachineError, Pose};
use crate::motion::{plan_motion, totals, MotionError, MotionPlan, Move};
use crate::printer::PrinterError;
use crate::schedule::Schedule;

/// Why a schedule cannot become G-code.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
#[allow(missing_docs)] // variant fields are described by the messages
pub enum GcodeError {
    /// The schedule's printer profile is invalid.
    #[error("printer profile: {0}")]
    Profile(#[from] PrinterError),
    /// The schedule's indices or numbers are invalid.
    #[error("{0}")]
    Schedule(#[from] crate::schedule::ScheduleError),
    /// A step's orientation has no platform pose within the machine's limits.
    #[error("step {step} (edge {edge}): {source}")]
    Pose { step: usize, edge: usize, source: MachineError },
    /// No safe move between two strands.
    #[error(transparent)]
    Motion(#[from] MotionError),
}

/// A number with three decimals, no exponent and no negative zero.
pub fn fmt3(x: f64) -> String {
    let s = format!("{x:.3}");
    if s == "-0.000" {
        "0.000".to_string()
    } else {
        s
    }
}

/// A feed rate: whole numbers without decimals, others with three.
fn feed(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{x:.0}")
    } else {
        fmt3(x)
    }
}

/// The strands longer than the profile's `max_strand_mm`: (step index, length mm).
pub fn long_strands(s: &Schedule) -> Vec<(usize, f64)> {
    let limit = s.printer.gcode.max_strand_mm;
    s.steps
        .iter()
        .enumerate()
        .filter_map(|(i, st)| {
            let (a, b) = (s.vertices.get(st.from)?, s.vertices.get(st.to)?);
            let len = DVec3::from(*a).distance(DVec3::from(*b));
            (len > limit).then_some((i, len))
        })
        .collect()
}

/// Whether a block of profile lines already has a line starting with `code`.
fn has_code(block: &str, code: &str) -> bool {
    block.lines().any(|l| l.trim_start().split(|c: char| c.is_whitespace() || c == ';').next() == Some(code))
}

/// The G-code of a schedule (the printed steps, whatever the status), byte-stable.
///
/// # Errors
/// An invalid profile or schedule; a step whose pose needs a B outside the profile's
/// limits (named by its index and edge, never clamped) or does not bring its orientation
/// up; a step that no safe move reaches within `kinematics.z_max_mm`.
pub fn gcode_text(s: &Schedule) -> Result<String, GcodeError> {
    s.printer.validate()?;
    s.validate()?;
    let k = &s.printer.kinematics;
    for (i, st) in s.steps.iter().enumerate() {
        let pose = Pose::from(st.platform);
        if !within_limits(k, pose) {
            let tilt = pose.b_deg.abs();
            let source = MachineError::BeyondLimits { tilt_deg: tilt, b_first: -k.b_sign * tilt, b_second: k.b_sign * tilt, b_min: k.b_min_deg, b_max: k.b_max_deg };
            return Err(GcodeError::Pose { step: i, edge: st.edge, source });
        }
    }
    let motion = plan_motion(s)?;
    Ok(text_with_motion(s, &motion))
}

/// The text of a schedule's G-code with its motion plan.
fn text_with_motion(s: &Schedule, motion: &MotionPlan) -> String {
    let k = &s.printer.kinematics;
    let g = &s.printer.gcode;
    let e_per_mm = (g.wire_diameter_mm / g.filament_diameter_mm).powi(2);
    let source = s.source.as_deref().unwrap_or("unknown");
    let (bl, cl) = (&k.b_axis, &k.c_axis);
    let t = totals(s, motion);
    let mut out = String::new();
    let mut line = |text: String| {
        out.push_str(&text);
        out.push('\n');
    };
    line(format!("; wireplan {} G-code for a 5-axis wireframe print", env!("CARGO_PKG_VERSION")));
    line(format!("; source: {}", one_line(source)));
    line(format!("; profile: {}", one_line(&s.printer.name)));
    line(format!("; status: {}", s.status));
    line(format!("; steps: {} (unprinted edges: {})", s.steps.len(), s.unprinted.len()));
    line(format!(
        "; machine = pivot + R_B(b)*R_C(c)*model, pivot [{}, {}, {}] mm; head vertical; {bl} = {}*b about machine Y, {cl} = {}*c about the platform normal (continuous)",
        fmt3(k.pivot_mm[0]),
        fmt3(k.pivot_mm[1]),
        fmt3(k.pivot_mm[2]),
        fmt3(k.b_sign),
        fmt3(k.c_sign)
    ));
    line(format!(
        "; wire {} mm, filament {} mm, relative E {} per mm of strand",
        fmt3(g.wire_diameter_mm),
        fmt3(g.filament_diameter_mm),
        format_args!("{e_per_mm:.5}")
    ));
    line(format!(
        "; estimated time {:.1} min: strands {:.1}, dwells {:.1}, moves between strands {:.1} ({} starts, {} mm lifted, {} mm travelled, {} deg turned)",
        t.total_s() / 60.0,
        t.extrude_s / 60.0,
        t.dwell_s / 60.0,
        t.motion_s / 60.0,
        t.starts,
        fmt1(t.lift_mm),
        fmt1(t.travel_mm),
        fmt1(t.rotation_deg)
    ));
    for l in g.start.lines() {
        line(l.to_string());
    }
    if !has_code(&g.start, "G90") {
        line("G90 ; absolute positions".into());
    }
    if !has_code(&g.start, "M83") {
        line("M83 ; relative extrusion".into());
    }
    if !["M104", "M109", "G10", "M568"].iter().any(|c| has_code(&g.start, c)) {
        line(format!("M109 S{} ; heat the hotend and wait", feed(g.hotend_temperature_c)));
    }
    let travel = feed(g.travel_feed_mm_min);
    let rotary = feed(g.rotary_feed_deg_min);
    let wire = feed(g.wire_feed_mm_min);
    let xyz = |m: DVec3| format!("X{} Y{} Z{}", fmt3(m.x), fmt3(m.y), fmt3(m.z));
    let emit = |moves: &[Move], line: &mut dyn FnMut(String)| {
        for m in moves {
            match *m {
                Move::Lift(p) => line(format!("G0 Z{} F{travel} ; lift", fmt3(p.z))),
                Move::Turn(pose) => {
                    let (b, c) = pose.axis_values(k);
                    line(format!("G0 {bl}{} {cl}{} F{rotary} ; turn the platform", fmt3(b), fmt3(c)));
                }
                Move::Travel(p) => line(format!("G0 {} F{travel} ; travel", xyz(p))),
                Move::Approach(p) => line(format!("G0 Z{} F{travel} ; approach", fmt3(p.z))),
            }
        }
    };
    for (i, st) in s.steps.iter().enumerate() {
        let pose = motion.poses[i];
        let q = DVec3::from(s.vertices[st.to]);
        line(format!("; step {i}: edge {}, vertex {} -> {}, strip {}", st.edge, st.from, st.to, st.strip));
        emit(&motion.before[i], &mut line);
        let e = DVec3::from(s.vertices[st.from]).distance(q) * e_per_mm;
        line(format!("G1 {} E{} F{wire}", xyz(pose.to_machine(k, q)), fmt3(e)));
        let dwell = g.dwell_ms.round();
        if dwell > 0.0 {
            line(format!("G4 P{dwell:.0} ; cool the node"));
        }
    }
    emit(&motion.after, &mut line);
    for l in g.end.lines() {
        line(l.to_string());
    }
    out.push_str("; end of wireplan G-code\n");
    out
}

/// A length with one decimal, for comments.
fn fmt1(x: f64) -> String {
    format!("{x:.1}")
}

/// A profile or file name safe inside a one-line comment.
fn one_line(s: &str) -> String {
    s.chars().map(|c| if c.is_control() { ' ' } else { c }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::printer::Printer;
    use crate::machine::assign_poses;
    use crate::schedule::{PlatformAngles, Status, Step};

    fn schedule(orientations: &[[f64; 3]]) -> Schedule {
        let mut s = Schedule::new(Status::Complete, Printer::default(), vec![[0.0; 3], [10.0, 0.0, 0.0], [10.0, 0.0, 10.0]], vec![[0, 1], [1, 2]], vec![]);
        for (i, w) in orientations.iter().enumerate() {
            s.steps.push(Step { edge: i, from: i, to: i + 1, orientation: *w, strip: 0, platform: PlatformAngles::default() });
        }
        assign_poses(&mut s);
        s
    }

    #[test]
    fn numbers_are_fixed_and_never_negative_zero() {
        assert_eq!(fmt3(-0.0001), "0.000");
        assert_eq!(fmt3(-0.0), "0.000");
        assert_eq!(fmt3(1e-9), "0.000");
        assert_eq!(fmt3(-1.2345), "-1.234");
        assert_eq!(fmt3(1e7), "10000000.000");
    }

    #[test]
    fn a_continued_strip_has_no_travel_and_a_turn_does() {
        let text = gcode_text(&schedule(&[[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])).unwrap();
        assert_eq!(text.matches("; lift").count(), 1, "{text}");
        // Level first: no turn from home. Then one turn, with the tool point above the
        // printed strand (z = 0) by the turn clearance at least, and one back to level
        // after the last strand.
        let text = gcode_text(&schedule(&[[0.0, 0.0, 1.0], [0.5, 0.0, 0.866]])).unwrap();
        assert_eq!(text.matches("; lift").count(), 2, "{text}");
        assert_eq!(text.matches("; turn the platform").count(), 2, "{text}");
        let last_turn = text.lines().rfind(|l| l.ends_with("; turn the platform")).unwrap();
        assert!(last_turn.starts_with("G0 B0.000 C"), "{text}");
        let lines: Vec<&str> = text.lines().collect();
        let turn = lines.iter().position(|l| l.ends_with("; turn the platform")).unwrap();
        let z_at_turn = lines[..turn].iter().rev().find_map(|l| l.split_whitespace().find_map(|w| w.strip_prefix('Z'))).unwrap();
        assert!(z_at_turn.parse::<f64>().unwrap() >= crate::tolerance::TURN_CLEARANCE_MM, "{text}");
    }

    #[test]
    fn beyond_limits_names_the_step() {
        let mut s = schedule(&[[0.0, 0.0, 1.0], [0.9, 0.0, 0.1]]);
        s.printer.kinematics.b_min_deg = -30.0;
        s.printer.kinematics.b_max_deg = 30.0;
        let e = gcode_text(&s).unwrap_err().to_string();
        assert!(e.starts_with("step 1 (edge 1): a tilt of 83.660°"), "{e}");
    }

    #[test]
    fn start_block_codes_are_not_repeated() {
        let text = gcode_text(&schedule(&[[0.0, 0.0, 1.0]])).unwrap();
        assert_eq!(text.lines().filter(|l| l.starts_with("M83")).count(), 1);
        let mut s = schedule(&[[0.0, 0.0, 1.0]]);
        s.printer.gcode.start = "G28".into();
        let text = gcode_text(&s).unwrap();
        assert!(text.contains("\nG90 ; absolute positions\nM83 ; relative extrusion\nM109 S210 ; heat the hotend and wait\n"), "{text}");
        // A start block that heats is left to do so.
        s.printer.gcode.start = "G28\nM104 S200".into();
        let text = gcode_text(&s).unwrap();
        assert!(!text.contains("M109"), "{text}");
    }
}
