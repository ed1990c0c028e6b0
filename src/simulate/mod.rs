//! `simulate`: replays wireplan's G-code against its plan, move by move, as a 5-axis
//! machine without tool-centre-point control executes it, and reports every move whose
//! nozzle reaches a printed strand or the platform plane, with figures and a time
//! estimate. It trusts neither the writer's comments nor its motion planning: it shares no
//! code with `output::gcode`, `motion`, `machine` or the collision graph (`geom`, `collide`);
//! its geometry is `check`'s own (`check::geometry`). It reads the plan only to name
//! strands and to refuse G-code that draws something else; it repairs nothing, writes
//! nothing and never panics ([`simulate_text`] takes any text).
//!
//! # The replay
//!
//! - **Text.** `G0`/`G1` with X Y Z, the profile's rotary letters (`kinematics.b_axis`,
//!   `c_axis`), E and F; `G4 P<ms>`/`S<s>`; `G90`; `M83` (relative E) / `M82` (absolute E,
//!   the default) and `G92 E`; comments after `;`. Other codes (`G21`, `G28`, `M104`, …)
//!   are accepted and ignored, except that `G28` makes the X Y Z it names (all when it
//!   names none) unknown until given again: moves while the position is unknown are
//!   counted but not tested, and an extrusion then is refused. B and C start at 0.
//!   Refused, naming the line: text without a `; wireplan` header line before its first
//!   move, `G91`, `G20`, arcs, `G92` of an axis other than E, words that do not parse,
//!   letters the profile does not know, a move with no feed rate given yet, a move turning
//!   B or C by more than ten turns, a move carrying the nozzle more than 100 m about the
//!   print (its travel plus its turns times its distance from the pivot).
//! - **Kinematics** (README's convention, re-derived here): model point p sits at machine
//!   `pivot + R_B(b)·R_C(c)·p`, b = B / `b_sign`, c = C / `c_sign`, R_B right-handed about
//!   machine Y, R_C about model z. X Y Z is the nozzle tip and the nozzle axis is machine
//!   +Z, so in the model frame the tip is `Rᵀ·(XYZ − pivot)` and the axis ω = `Rᵀ·Z`.
//! - **Moves.** Each motion line that moves X, Y, Z, B or C is one move (E alone, a
//!   prime or a retraction, draws nothing), interpolated linearly in joint space
//!   (X Y Z B C together). Its kind comes from the motion alone: `extrude` (E > 0),
//!   `turn` (B or C changes), `lift` (only Z changes, upwards), `approach` (ends where the
//!   next extrusion starts, or only Z changes, downwards), `travel` (any other).
//! - **Plan.** Extruding move k draws strand k; its model-frame ends must lie within
//!   [`SIM_MATCH_MM`] of `vertices[from]` and `vertices[to]` of `steps[k]`, and the
//!   numbers of extrusions and steps must agree, or the G-code is refused ("does not match
//!   the plan"). An extruding move may not turn the platform.
//! - **Collision.** A move collides when some point of an already printed strand lies
//!   strictly inside the nozzle (design.md's cone and head; `check`'s forgiven nozzle, so
//!   grazing contact is not a collision) at some instant of the move, or the nozzle
//!   reaches below the platform plane (z < 0; reported as `platform`). An extruding move
//!   is judged by `check`'s own rule: the clearance ball moves with the tip, and the
//!   earlier strands, the drawn part and the platform are tested exactly, as `check` does.
//!   For the other moves the clearance ball is fixed in the model frame: the ball of the
//!   tip clearance (`check`'s, grown by its grazing allowance) around the vertex being
//!   left (the end of the previous extrusion) and around the vertex being approached (the
//!   start of the next); strands are clipped by those balls and the remaining pieces
//!   tested with a nozzle of zero clearance.
//! - **Exact and sampled.** A move at a fixed pose (B and C unchanged) translates the tip
//!   along a segment with a fixed ω: it is tested exactly by `check`'s swept-nozzle kernel.
//!   A move that turns the platform is sampled soundly: a printed point moves relative to
//!   the nozzle by at most |Δtip| + ρ·(|Δb| + |Δc|) over the move (radians, ρ its
//!   distance from the pivot), so each strand piece is revisited only after as much motion
//!   as a lower bound of its distance from the nozzle allows (its signed distance to the
//!   half-planes that hold the nozzle's profile: below the tip, beside the cone, beside or
//!   above the head); a piece that may be within [`SIM_STEP_MM`] is tested exactly at
//!   that instant and revisited after [`SIM_STEP_MM`] of relative motion, the move's end
//!   included. Every instant is then within `SIM_STEP_MM / 2` of relative motion of a
//!   tested one, so a penetration of the forgiven nozzle deeper than 0.01 mm (0.02 mm into
//!   the nozzle itself) is never missed. The platform is sampled the same way, with the speed bound
//!   of the nozzle's heights above it (C never changes them) and the same 0.01 mm.
//! - **Platform and the fixed balls.** Near a vertex the part of the nozzle within
//!   `r − δ` of the tip is excused (r the ball's radius, δ the tip's distance from the
//!   vertex): that ball lies inside the fixed one, so this is never laxer than the rule.
//!
//! # The report
//!
//! Moves by kind and colliding moves by kind; each colliding move with its line, kind and
//! what it hits first (the strand, as its plan step and edge, and/or the platform), the
//! instant (0 at the move's start, 1 at its end) and the point (model frame); extrusion
//! starts (an extruding move after a non-extruding one); the total lift (upward Z of the
//! non-extruding moves), the travel (their XYZ length), the rotation (Σ |ΔB| + |ΔC|) and
//! the estimated time: each move takes its XYZ length / F when it moves XYZ, else
//! hypot(ΔB, ΔC) / F (F is then degrees per minute), plus the dwells; F is modal.
//!
//! [`SIM_MATCH_MM`]: crate::tolerance::SIM_MATCH_MM
//! [`SIM_STEP_MM`]: crate::tolerance::SIM_STEP_MM

mod parse;
mod sweep;

use std::fmt;
use std::path::Path;

use glam::DVec3;
use serde::Serialize;

use crate::check::geometry::ForgivenNozzle;
use crate::io::{self, ReadLimits};
use crate::schedule::Schedule;
use crate::tolerance::SIM_MATCH_MM;
use parse::Command;
use sweep::{Contact, Dims, Found, Joint, Strand};

/// The largest turn of B or C one move may make, degrees: beyond it the text is not a
/// print, and sampling it would take without end.
const MAX_TURN_DEG: f64 = 3600.0;

/// The most one move may carry the nozzle about the print, mm: its travel plus its turns
/// (radians) times its farthest distance from the pivot. Beyond it (100 m) the text is not
/// a print, and sampling it every `tolerance::SIM_STEP_MM` near the platform would take
/// without end (a fuzzed travel of 2,000 km took 30 s).
const MAX_MOVE_SWEEP_MM: f64 = 100_000.0;

/// How a move moves (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MoveKind {
    /// E > 0: a strand.
    Extrude,
    /// B or C changes.
    Turn,
    /// Only Z changes, upwards.
    Lift,
    /// Ends where the next extrusion starts, or only Z changes, downwards.
    Approach,
    /// Any other non-extruding move.
    Travel,
}

impl MoveKind {
    /// The snake_case name, as in the JSON.
    pub fn name(self) -> &'static str {
        match self {
            MoveKind::Extrude => "extrude",
            MoveKind::Turn => "turn",
            MoveKind::Lift => "lift",
            MoveKind::Approach => "approach",
            MoveKind::Travel => "travel",
        }
    }
}

/// A count per kind of move.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct KindCounts {
    /// Extruding moves.
    pub extrude: usize,
    /// Turns of the platform.
    pub turn: usize,
    /// Lifts.
    pub lift: usize,
    /// Approaches.
    pub approach: usize,
    /// Travel.
    pub travel: usize,
}

impl KindCounts {
    fn add(&mut self, k: MoveKind) {
        *match k {
            MoveKind::Extrude => &mut self.extrude,
            MoveKind::Turn => &mut self.turn,
            MoveKind::Lift => &mut self.lift,
            MoveKind::Approach => &mut self.approach,
            MoveKind::Travel => &mut self.travel,
        } += 1;
    }

    /// The count of one kind.
    pub fn get(&self, k: MoveKind) -> usize {
        match k {
            MoveKind::Extrude => self.extrude,
            MoveKind::Turn => self.turn,
            MoveKind::Lift => self.lift,
            MoveKind::Approach => self.approach,
            MoveKind::Travel => self.travel,
        }
    }
}

impl fmt::Display for KindCounts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} extrude, {} turn, {} lift, {} approach, {} travel", self.extrude, self.turn, self.lift, self.approach, self.travel)
    }
}

/// What a colliding move reaches.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "with", rename_all = "snake_case")]
pub enum Hit {
    /// A printed strand (the move's earliest one), named by the plan step that printed it
    /// and its edge; for an extruding move possibly its own strand.
    Strand {
        /// Index into the plan's `steps`.
        step: usize,
        /// The step's edge.
        edge: usize,
        /// When, along the move (0 at its start, 1 at its end).
        instant: f64,
        /// The strand's point reached, model frame, mm.
        point: [f64; 3],
    },
    /// Below the platform plane.
    Platform {
        /// When, along the move.
        instant: f64,
        /// The nozzle's point below the plane, model frame, mm.
        point: [f64; 3],
    },
}

/// One colliding move.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MoveCollision {
    /// Its line in the G-code (1-based).
    pub line: usize,
    /// Its kind.
    pub kind: MoveKind,
    /// What it reaches: the earliest strand, then the platform, when it reaches them.
    pub hits: Vec<Hit>,
}

/// The outcome of a replay (module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimReport {
    /// Motion lines that move (X Y Z B C change, or E extrudes).
    pub moves: usize,
    /// Moves by kind.
    pub by_kind: KindCounts,
    /// Moves that reach a strand or the platform.
    pub colliding_moves: usize,
    /// Colliding moves by kind.
    pub colliding_by_kind: KindCounts,
    /// Moves that reach below the platform plane (counted among the colliding ones too).
    pub platform_collisions: usize,
    /// Every colliding move, in G-code order.
    pub collisions: Vec<MoveCollision>,
    /// Extruding moves (= the plan's steps).
    pub extrusions: usize,
    /// Extruding moves after a non-extruding one (or first).
    pub extrusion_starts: usize,
    /// Moves made while the position was unknown (before X, Y and Z were all given, at the
    /// start or after `G28`): counted, not tested.
    pub untested_moves: usize,
    /// Sum of the upward Z of the non-extruding moves, mm.
    pub lift_mm: f64,
    /// XYZ length of the non-extruding moves, mm.
    pub travel_mm: f64,
    /// Σ |ΔB| + |ΔC| over the moves, degrees (the values written).
    pub rotation_deg: f64,
    /// Dwells (`G4`), seconds.
    pub dwell_s: f64,
    /// Estimated time: moves at their feed plus dwells, seconds.
    pub print_time_s: f64,
    /// The sampling's work: distance bounds evaluated and exact tests at sampled instants
    /// of turning moves.
    pub bound_evaluations: usize,
    /// See `bound_evaluations`.
    pub exact_tests: usize,
}

impl SimReport {
    /// The text `wireplan simulate` prints: a summary paragraph, the verdict, and one line
    /// per colliding move (at most `limit`, then a count of the rest).
    pub fn text(&self, name: &str, limit: usize) -> String {
        use fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{name}: {} moves ({}), {} extrusion starts; lift {:.1} mm, travel {:.1} mm, rotation {:.1}°; estimated time {:.1} min ({:.1} min of dwells){}.",
            self.moves,
            self.by_kind,
            self.extrusion_starts,
            self.lift_mm,
            self.travel_mm,
            self.rotation_deg,
            self.print_time_s / 60.0,
            self.dwell_s / 60.0,
            if self.untested_moves > 0 { format!("; {} move(s) made before the position was known not tested", self.untested_moves) } else { String::new() }
        );
        if self.colliding_moves == 0 {
            let _ = writeln!(s, "No move collides.");
        } else {
            let _ = writeln!(s, "{} moves collide ({}), {} of them below the platform:", self.colliding_moves, self.colliding_by_kind, self.platform_collisions);
        }
        let fmtp = |p: &[f64; 3]| format!("({:.3}, {:.3}, {:.3})", p[0], p[1], p[2]);
        for c in self.collisions.iter().take(limit) {
            let what: Vec<String> = c
                .hits
                .iter()
                .map(|h| match h {
                    Hit::Strand { step, edge, instant, point } => format!("hits the strand of step {step} (edge {edge}) at {:.0} % of the move, at {}", instant * 100.0, fmtp(point)),
                    Hit::Platform { instant, point } => format!("goes below the platform at {:.0} % of the move, to {}", instant * 100.0, fmtp(point)),
                })
                .collect();
            let _ = writeln!(s, "  line {}: {} {}", c.line, c.kind.name(), what.join("; "));
        }
        if self.collisions.len() > limit {
            let _ = writeln!(s, "  ... and {} more colliding moves (see --json)", self.collisions.len() - limit);
        }
        s
    }
}

/// What refused a replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum SimErrorKind {
    /// A file could not be read.
    Read,
    /// The text is not wireplan's G-code (no header).
    NotWireplan,
    /// A line does not parse, or uses a letter the profile does not know.
    Syntax,
    /// Valid G-code that the replay does not support (G91, G20, arcs, G92 of an axis).
    Unsupported,
    /// A move that cannot be replayed (no feed, an extruding turn, unknown position).
    Motion,
    /// The G-code draws something else than the plan.
    Mismatch,
    /// The plan itself is invalid.
    Plan,
}

/// Why a replay was refused: the file and line when known, and what.
#[derive(Debug, Clone, PartialEq)]
pub struct SimError {
    /// The file, when read from one.
    pub file: Option<String>,
    /// The 1-based line, when the error is at one.
    pub line: Option<usize>,
    /// What kind of refusal.
    pub kind: SimErrorKind,
    /// What, for a person.
    pub message: String,
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(p) = &self.file {
            write!(f, "{p}: ")?;
        }
        if let Some(l) = self.line {
            write!(f, "line {l}: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for SimError {}

fn error(line: Option<usize>, kind: SimErrorKind, message: String) -> SimError {
    SimError { file: None, line, kind, message }
}

/// Reads the G-code at `gcode` and the plan at `plan` (JSON or annotated 3MF) and replays
/// the one against the other ([`simulate_text`]); errors name the file.
///
/// # Errors
/// A file that cannot be read; everything [`simulate_text`] refuses.
pub fn simulate_files(gcode: &Path, plan: &Path) -> Result<SimReport, SimError> {
    let read = |e: io::ReadError| error(None, SimErrorKind::Read, e.to_string());
    let bytes = io::read_bytes(gcode, &ReadLimits::default()).map_err(read)?;
    let name = gcode.display().to_string();
    let text = std::str::from_utf8(&bytes).map_err(|e| SimError { file: Some(name.clone()), ..error(None, SimErrorKind::Syntax, format!("not UTF-8 text ({e})")) })?;
    let schedule = io::read_schedule(plan).map_err(read)?;
    simulate_text(text, &schedule).map_err(|mut e| {
        if e.kind == SimErrorKind::Plan {
            e.file = Some(plan.display().to_string());
        } else {
            e.file = Some(name);
            if e.kind == SimErrorKind::Mismatch {
                e.message.push_str(&format!(" (plan {})", plan.display()));
            }
        }
        e
    })
}

/// One move as replayed: its line, joint states (machine XYZ when known; B and C as
/// written), whether it extrudes and its feed.
#[derive(Debug, Clone, Copy)]
struct Motion {
    line: usize,
    from: Option<DVec3>,
    to: Option<DVec3>,
    bc0: (f64, f64),
    bc1: (f64, f64),
    extrude: bool,
    feed: f64,
}

impl Motion {
    fn turns(&self) -> bool {
        self.bc0 != self.bc1
    }
}

/// The moves of the parsed text, and the dwell time.
fn motions(parsed: &parse::Parsed, b_letter: char, c_letter: char, pivot: DVec3) -> Result<(Vec<Motion>, f64), SimError> {
    let mut xyz: [Option<f64>; 3] = [None; 3];
    let (mut b, mut c) = (0.0, 0.0);
    let mut e_abs = 0.0;
    let mut relative = false;
    let mut feed: Option<f64> = None;
    let mut dwell = 0.0;
    let mut out = Vec::new();
    for l in &parsed.lines {
        let n = Some(l.number);
        match &l.command {
            Command::Move(words) => {
                let (old, oldbc) = (xyz, (b, c));
                let mut extruded = None;
                for &(letter, v) in words {
                    match letter {
                        'X' => xyz[0] = Some(v),
                        'Y' => xyz[1] = Some(v),
                        'Z' => xyz[2] = Some(v),
                        'E' => extruded = Some(v),
                        'F' => {
                            if v <= 0.0 {
                                return Err(error(n, SimErrorKind::Syntax, format!("the feed rate F{v} is not positive")));
                            }
                            feed = Some(v);
                        }
                        l if l == b_letter => b = v,
                        l if l == c_letter => c = v,
                        _ => {}
                    }
                }
                let amount = match extruded {
                    Some(v) if relative => v,
                    Some(v) => {
                        let d = v - e_abs;
                        e_abs = v;
                        d
                    }
                    None => 0.0,
                };
                let extrude = amount > 0.0;
                let moved = xyz != old || (b, c) != oldbc;
                if !moved {
                    // E alone (a prime or a retraction) or F alone: no move, no strand.
                    continue;
                }
                let known = |p: [Option<f64>; 3]| Some(DVec3::new(p[0]?, p[1]?, p[2]?));
                let (from, to) = (known(old), known(xyz));
                if (b - oldbc.0).abs() > MAX_TURN_DEG || (c - oldbc.1).abs() > MAX_TURN_DEG {
                    return Err(error(n, SimErrorKind::Unsupported, format!("a move turning the platform by more than {MAX_TURN_DEG}° (ten turns) is not supported")));
                }
                if let (Some(p), Some(q)) = (from, to) {
                    let turn = ((b - oldbc.0).abs() + (c - oldbc.1).abs()).to_radians();
                    let sweep = p.distance(q) + turn * (p - pivot).length().max((q - pivot).length());
                    if sweep.is_nan() || sweep > MAX_MOVE_SWEEP_MM {
                        return Err(error(n, SimErrorKind::Unsupported, format!("a move carrying the nozzle more than {} m about the print ({:.0} mm) is not supported", MAX_MOVE_SWEEP_MM / 1000.0, sweep)));
                    }
                }
                if extrude && (b, c) != oldbc {
                    return Err(error(n, SimErrorKind::Motion, "an extruding move turns the platform: a strand is drawn at one pose".into()));
                }
                if extrude && (from.is_none() || to.is_none()) {
                    return Err(error(n, SimErrorKind::Motion, "an extruding move before X, Y and Z are all known (at the start or after G28)".into()));
                }
                let Some(f) = feed else {
                    return Err(error(n, SimErrorKind::Motion, "a move with no feed rate: give F on it or before it".into()));
                };
                out.push(Motion { line: l.number, from, to, bc0: oldbc, bc1: (b, c), extrude, feed: f });
            }
            Command::Dwell(s) => dwell += s,
            Command::Home(letters) => {
                for (i, a) in ['X', 'Y', 'Z'].iter().enumerate() {
                    if letters.is_empty() || letters.contains(a) {
                        xyz[i] = None;
                    }
                }
            }
            Command::SetExtruder(e) => e_abs = *e,
            Command::RelativeExtrusion(r) => relative = *r,
            Command::Ignored => {}
        }
    }
    Ok((out, dwell))
}

/// The kind of every move (module docs).
fn kinds(ms: &[Motion]) -> Vec<MoveKind> {
    ms.iter()
        .enumerate()
        .map(|(i, m)| {
            if m.extrude {
                return MoveKind::Extrude;
            }
            if m.turns() {
                return MoveKind::Turn;
            }
            let (Some(a), Some(b)) = (m.from, m.to) else { return MoveKind::Travel };
            let d = b - a;
            if d.x == 0.0 && d.y == 0.0 && d.z > 0.0 {
                MoveKind::Lift
            } else if (d.x == 0.0 && d.y == 0.0 && d.z < 0.0) || ms.get(i + 1).is_some_and(|n| n.extrude) {
                MoveKind::Approach
            } else {
                MoveKind::Travel
            }
        })
        .collect()
}

/// Replays `gcode` against `plan` (module docs).
///
/// ```
/// use wireplan::{Printer, Schedule, Status, Step};
/// let mut s = Schedule::new(Status::Complete, Printer::default(), vec![[0.0; 3], [0.0, 0.0, 10.0]], vec![[0, 1]], vec![]);
/// let up = [0.0, 0.0, 1.0];
/// s.steps.push(Step { edge: 0, from: 0, to: 1, orientation: up, strip: 0, platform: Default::default() });
/// let g = "; wireplan\nG90\nM83\nG0 X0 Y0 Z2 F3000\nG0 Z0\nG1 X0 Y0 Z10 E0.5 F300\nG0 Z12\n";
/// let r = wireplan::simulate::simulate_text(g, &s).unwrap();
/// assert_eq!((r.moves, r.colliding_moves, r.by_kind.approach, r.by_kind.lift), (4, 0, 1, 1));
/// assert!(wireplan::simulate::simulate_text("G0 X1\n", &s).is_err());
/// ```
///
/// # Errors
/// Everything the module docs say is refused, with the line.
pub fn simulate_text(gcode: &str, plan: &Schedule) -> Result<SimReport, SimError> {
    let p = &plan.printer;
    p.validate().map_err(|e| error(None, SimErrorKind::Plan, format!("the plan's printer profile is refused: {e}")))?;
    plan.validate().map_err(|e| error(None, SimErrorKind::Plan, format!("the plan is refused: {e}")))?;
    let k = &p.kinematics;
    let letter = |s: &str| s.chars().next().unwrap_or('B');
    let (bl, cl) = (letter(&k.b_axis), letter(&k.c_axis));
    let parsed = parse::parse(gcode, &['X', 'Y', 'Z', 'E', 'F', bl, cl])?;
    let pivot = DVec3::from(k.pivot_mm);
    let (ms, dwell) = motions(&parsed, bl, cl, pivot)?;
    let kind = kinds(&ms);
    let joint = |m: DVec3, (b, c): (f64, f64)| Joint { m, b: (b / k.b_sign).to_radians(), c: (c / k.c_sign).to_radians() };

    // The extrusions in the model frame, matched against the plan's steps.
    let mut ext: Vec<(DVec3, DVec3, DVec3)> = Vec::new();
    for m in ms.iter().filter(|m| m.extrude) {
        let (Some(a), Some(b)) = (m.from, m.to) else { continue };
        let (p0, w) = joint(a, m.bc0).model(pivot);
        let (p1, _) = joint(b, m.bc1).model(pivot);
        let i = ext.len();
        let Some(st) = plan.steps.get(i) else {
            return Err(error(Some(m.line), SimErrorKind::Mismatch, format!("the G-code does not match the plan: extruding move {} has no step, the plan has {} steps", i + 1, plan.steps.len())));
        };
        let (v0, v1) = (DVec3::from(plan.vertices[st.from]), DVec3::from(plan.vertices[st.to]));
        if p0.distance(v0) > SIM_MATCH_MM || p1.distance(v1) > SIM_MATCH_MM {
            let f = |v: DVec3| format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z);
            return Err(error(
                Some(m.line),
                SimErrorKind::Mismatch,
                format!("the G-code does not match the plan: this extruding move draws {} → {} in the model frame, but step {i} draws edge {} from vertex {} {} to vertex {} {}", f(p0), f(p1), st.edge, st.from, f(v0), st.to, f(v1)),
            ));
        }
        ext.push((p0, p1, w));
    }
    if ext.len() != plan.steps.len() {
        return Err(error(None, SimErrorKind::Mismatch, format!("the G-code does not match the plan: it has {} extruding moves, the plan {} steps", ext.len(), plan.steps.len())));
    }

    let noz = ForgivenNozzle::new(&p.nozzle);
    let mut noz0 = noz.clone();
    noz0.clearance = 0.0;
    let ball_r = noz.clearance;
    let dims = Dims::new(&p.nozzle);
    let mut work = sweep::Work::default();
    let mut r = SimReport {
        moves: ms.len(),
        by_kind: KindCounts::default(),
        colliding_moves: 0,
        colliding_by_kind: KindCounts::default(),
        platform_collisions: 0,
        collisions: Vec::new(),
        extrusions: ext.len(),
        extrusion_starts: 0,
        untested_moves: 0,
        lift_mm: 0.0,
        travel_mm: 0.0,
        rotation_deg: 0.0,
        dwell_s: dwell,
        print_time_s: dwell,
        bound_evaluations: 0,
        exact_tests: 0,
    };
    let mut strands: Vec<Strand> = Vec::new();
    let mut pieces: (Option<usize>, Vec<sweep::Piece>) = (None, Vec::new());
    for (i, (m, &kd)) in ms.iter().zip(&kind).enumerate() {
        r.by_kind.add(kd);
        let dbc = ((m.bc1.0 - m.bc0.0).abs(), (m.bc1.1 - m.bc0.1).abs());
        r.rotation_deg += dbc.0 + dbc.1;
        let len = match (m.from, m.to) {
            (Some(a), Some(b)) => Some(a.distance(b)),
            _ => None,
        };
        let minutes = match len {
            Some(l) if l > 0.0 => l / m.feed,
            Some(_) => dbc.0.hypot(dbc.1) / m.feed,
            None => 0.0,
        };
        r.print_time_s += minutes * 60.0;
        if m.extrude && (i == 0 || !ms[i - 1].extrude) {
            r.extrusion_starts += 1;
        }
        let (Some(a), Some(b)) = (m.from, m.to) else {
            r.untested_moves += 1;
            continue;
        };
        let mut found: Vec<Found> = Vec::new();
        let k_done = strands.len();
        if m.extrude {
            let (p0, p1, w) = ext[k_done];
            found = sweep::extrude_hits(&noz, w, p0, p1, &strands);
            let st = &plan.steps[k_done];
            strands.push(Strand { step: k_done, edge: st.edge, a: p0, b: p1 });
        } else {
            r.travel_mm += a.distance(b);
            r.lift_mm += (b.z - a.z).max(0.0);
            let mut balls = Vec::with_capacity(2);
            if let Some(prev) = k_done.checked_sub(1) {
                balls.push(ext[prev].1);
            }
            if let Some(next) = ext.get(k_done) {
                balls.push(next.0);
            }
            if pieces.0 != Some(k_done) {
                pieces = (Some(k_done), sweep::clip(&strands, &balls, ball_r));
            }
            let (j0, j1) = (joint(a, m.bc0), joint(b, m.bc1));
            let strand_hit = if m.turns() {
                sweep::turn_hit(&noz0, &dims, pivot, j0, j1, &pieces.1, &mut work)
            } else {
                let ((t0, w), (t1, _)) = (j0.model(pivot), j1.model(pivot));
                sweep::fixed_hit(&noz0, w, t0, t1, &pieces.1)
            };
            found.extend(strand_hit);
            found.extend(sweep::platform_hit(&noz0, &dims, pivot, j0, j1, ball_r, &balls));
        }
        if found.is_empty() {
            continue;
        }
        let hits: Vec<Hit> = found
            .iter()
            .map(|f| {
                let point = f.point.to_array();
                let strand = match f.contact {
                    Contact::Platform => return Hit::Platform { instant: f.instant, point },
                    Contact::Drawn => &strands[k_done],
                    Contact::Strand(s) => &strands[s],
                };
                Hit::Strand { step: strand.step, edge: strand.edge, instant: f.instant, point }
            })
            .collect();
        r.colliding_moves += 1;
        r.colliding_by_kind.add(kd);
        if hits.iter().any(|h| matches!(h, Hit::Platform { .. })) {
            r.platform_collisions += 1;
        }
        r.collisions.push(MoveCollision { line: m.line, kind: kd, hits });
    }
    r.bound_evaluations = work.bounds;
    r.exact_tests = work.exact;
    Ok(r)
}

