//! The machine's moves between strands: lift, platform turn, travel and approach, chosen so
//! that the nozzle never meets a printed strand or goes below the platform plane while the
//! firmware interpolates X Y Z B C linearly, and as short as the checks allow. Orders no
//! strands, chooses no orientations (the steps' platform poses are given) and writes no
//! text: `output::gcode_text` prints what this module decides.
//!
//! # The moves
//!
//! After strand i the tip rests on its end vertex v, in the pose P_i of that strand; strand
//! j = i + 1 starts at vertex u in pose P_j. When u = v and P_j = P_i the strip goes on and
//! nothing moves. Otherwise (machine coordinates, the head vertical, every move at one
//! pose or one pure turn):
//!
//! - **lift**: the tip straight up (machine +Z, which is ω_i) from v;
//! - **turn** (only when P_j ≠ P_i): B and C together, the tool point fixed;
//! - **travel**: one straight move at a fixed pose, level or descending, to a point above u;
//! - **approach**: straight down (ω_j) onto u.
//!
//! Every candidate sequence of these is tested against the strands printed so far, the
//! cheapest safe one wins (time at the profile's feeds: mm/min for X Y Z, deg/min for B C),
//! and a step that needs the tool point above `kinematics.z_max_mm` is an error.
//!
//! # Why each move is safe
//!
//! Tests use the planner's conservative kernels (`geom`), with the nozzle grown by the
//! planning margin, against every printed strand (a broad phase skips strands wholly below
//! the tool point, since every nozzle point is at or above the tip, and strands
//! horizontally out of reach of the nozzle's widest radius).
//!
//! - *Lift and approach* are swept-nozzle tests along the vertical segment, with the tip
//!   clearance ball. They pass whenever the pose at the vertex is collision-free (the
//!   strand's own check) and `head_radius ≥ cone_length·tan(half_angle)`: the nozzle raised
//!   by λ along its axis lies inside the nozzle at the vertex and the head cylinder extended
//!   upward by λ, so nothing new can enter but through the top of the head. A point within
//!   the tip clearance of the moving tip is then within it of the vertex too, so the moving
//!   ball forgives exactly what the fixed ball at the vertex forgives.
//! - *Travel* is the swept-nozzle test along the straight segment with no clearance ball: it
//!   starts and ends at least [`min_lift`] above a vertex, where the cone's apex is above
//!   the vertex's clearance ball. A level travel above the highest printed point in the
//!   current pose is always safe (every nozzle point is at or above the tip), so that height
//!   is the fallback.
//! - *Turn*: the tool point stays fixed while the platform turns, so a printed point p moves
//!   on the orbit `pivot + R_B(b)·R_C(c)·p`. With q = R_C(c)·p, its machine height is
//!   `pivot_z − q_x·sin b + p_z·cos b ≤ pivot_z + ρ·|sin b| + p_z·cos b` (ρ = |p_xy|), whose
//!   maximum over the B interval of the turn has a closed form; the turn is safe when the tip
//!   is above the highest such bound of every printed vertex by [`TURN_CLEARANCE_MM`]
//!   (a segment's points are convex combinations of its ends and the bound is convex in p).
//!   The platform plane during the turn is sampled finely enough that the nozzle's lowest
//!   point cannot move by more than [`PLATFORM_SAMPLE_MM`] between samples, and each sample
//!   must clear the plane by that much.

use glam::DVec3;
use rayon::prelude::*;

use crate::geom::{collides_nozzle_platform, collides_swept_nozzle_segment, distance_segment_segment, DirFrame, NozzleShape};
use crate::machine::Pose;
use crate::printer::Printer;
use crate::schedule::Schedule;
use crate::tolerance::{MAX_MODEL_RADIUS_MM, PLATFORM_SAMPLE_MM, POSE_UP, TURN_CLEARANCE_MM, TURN_STAGE_DEG};

/// One non-extruding move; positions are the tool point (nozzle tip) in machine
/// coordinates, mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Move {
    /// Straight up (machine +Z) to this position.
    Lift(DVec3),
    /// The platform to this pose, the tool point fixed.
    Turn(Pose),
    /// Straight to this position at a fixed pose.
    Travel(DVec3),
    /// Straight down onto the next strand's start vertex.
    Approach(DVec3),
}

/// The moves of a whole schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionPlan {
    /// The platform pose of each step (`steps[k].platform`).
    pub poses: Vec<Pose>,
    /// The moves before each step; empty where the strip goes on without lifting.
    pub before: Vec<Vec<Move>>,
    /// The moves after the last strand: a lift clear of the print and, when the last pose
    /// is tilted, a safe turn back to level (B = 0).
    pub after: Vec<Move>,
}

/// Totals of a motion plan, at the profile's feeds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotionTotals {
    /// Extruding moves that follow a non-extruding one.
    pub starts: usize,
    /// Upward tool-point travel of the non-extruding moves, mm.
    pub lift_mm: f64,
    /// Tool-point path length of the non-extruding moves, mm.
    pub travel_mm: f64,
    /// Platform rotation, degrees (|ΔB| and |ΔC| combined per turn as the firmware's feed
    /// sees them: the length of the (ΔB, ΔC) vector).
    pub rotation_deg: f64,
    /// Time of the non-extruding moves, s.
    pub motion_s: f64,
    /// Time extruding strands, s.
    pub extrude_s: f64,
    /// Cooling dwells, s.
    pub dwell_s: f64,
}

impl MotionTotals {
    /// The whole estimated print time, s.
    pub fn total_s(&self) -> f64 {
        self.motion_s + self.extrude_s + self.dwell_s
    }
}

/// Why no safe motion was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
#[allow(missing_docs)] // variant fields are described by the messages
pub enum MotionError {
    /// A step's pose is not one that brings its orientation to machine +Z.
    #[error("step {step} (edge {edge}): its platform pose (B {b_deg:.3}°, C {c_deg:.3}°) does not bring its orientation to machine +Z")]
    PoseMismatch { step: usize, edge: usize, b_deg: f64, c_deg: f64 },
    /// Every safe way to the step needs the tool point higher than the machine goes.
    #[error("step {step} (edge {edge}): the safe move to its start needs the tool point at Z {needed_mm:.3} mm, above kinematics.z_max_mm = {z_max_mm:.3}")]
    TooHigh { step: usize, edge: usize, needed_mm: f64, z_max_mm: f64 },
    /// A printed vertex lies beyond any machine's reach.
    #[error("step {step} (edge {edge}): vertex {vertex} lies {distance_mm:.6e} mm from the platform's centre, beyond {limit_mm} mm, which no machine reaches (is the schedule in millimetres?)")]
    TooFar { step: usize, edge: usize, vertex: usize, distance_mm: f64, limit_mm: f64 },
    /// Levelling the platform after the last strand needs the tool point higher than the
    /// machine goes.
    #[error("after the last step: levelling the platform safely needs the tool point at Z {needed_mm:.3} mm, above kinematics.z_max_mm = {z_max_mm:.3}")]
    LevelTooHigh { needed_mm: f64, z_max_mm: f64 },
    /// Not even the always-safe way is free: the plan itself is not collision-free there.
    #[error("step {step} (edge {edge}): no safe way from vertex {vertex}: even a level travel above the print is blocked at its {blocked} (is the plan checked?)")]
    NoExit { step: usize, edge: usize, vertex: usize, blocked: &'static str },
}

/// The shortest lift before a travel, mm: the profile's `lift_mm`, and at least twice the tip
/// clearance so that a travel starts and ends with the cone's apex above the vertex's
/// clearance ball.
pub fn min_lift(p: &Printer) -> f64 {
    p.gcode.lift_mm.max(2.0 * p.nozzle.tip_clearance_mm).max(0.5)
}

/// The printed strands and the geometry the tests share.
struct Scene<'a> {
    s: &'a Schedule,
    pivot: DVec3,
    /// The planning nozzle with its tip clearance (lift, approach).
    shape: NozzleShape,
    /// The planning nozzle without clearance (travel).
    bare: NozzleShape,
    /// Widest horizontal reach of the nozzle from its axis, with the margin.
    reach_xy: f64,
    lift: f64,
    z_max: f64,
}

impl Scene<'_> {
    fn model(&self, v: usize) -> DVec3 {
        DVec3::from(self.s.vertices[v])
    }

    fn strand(&self, k: usize) -> (DVec3, DVec3) {
        let st = &self.s.steps[k];
        (self.model(st.from), self.model(st.to))
    }

    /// Is the straight tool-point move `a → b` (machine) at `pose` clear of the first
    /// `printed` strands and of the platform?
    fn segment_clear(&self, pose: Pose, a: DVec3, b: DVec3, printed: usize, with_clearance: bool) -> bool {
        let rot = pose.rotation();
        let inv = rot.transpose();
        let w = inv * DVec3::Z;
        let shape = if with_clearance { &self.shape } else { &self.bare };
        let (ma, mb) = (inv * (a - self.pivot), inv * (b - self.pivot));
        if collides_nozzle_platform(shape, w, ma.z.min(mb.z)) {
            return false;
        }
        let frame = DirFrame::new(w);
        let z_lo = a.z.min(b.z) - 1e-3;
        let (a_xy, b_xy) = (a.with_z(0.0), b.with_z(0.0));
        (0..printed).all(|k| {
            let (p, q) = self.strand(k);
            let (pm, qm) = (self.pivot + rot * p, self.pivot + rot * q);
            if pm.z.max(qm.z) < z_lo {
                return true;
            }
            if distance_segment_segment(a_xy, b_xy, pm.with_z(0.0), qm.with_z(0.0)) > self.reach_xy {
                return true;
            }
            !collides_swept_nozzle_segment(shape, &frame, ma, mb, p, q)
        })
    }

    /// The highest machine Z of the printed points at `pose`.
    fn top(&self, pose: Pose, printed: usize) -> f64 {
        let rot = pose.rotation();
        (0..printed)
            .flat_map(|k| {
                let (p, q) = self.strand(k);
                [p, q]
            })
            .map(|p| (self.pivot + rot * p).z)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The lowest tool-point Z at which turning from `from` to `to` is safe from the first
    /// `printed` strands (the closed-form bound of the module docs).
    fn turn_height(&self, from: Pose, to: Pose, printed: usize) -> f64 {
        let (b0, b1) = (from.b_deg.min(to.b_deg).to_radians(), from.b_deg.max(to.b_deg).to_radians());
        let mut top = f64::NEG_INFINITY;
        for k in 0..printed {
            let (p, q) = self.strand(k);
            for v in [p, q] {
                top = top.max(highest_on_tilt(v.x.hypot(v.y), v.z, b0, b1));
            }
        }
        self.pivot.z + top + TURN_CLEARANCE_MM
    }

    /// Where the tool point waits while the platform turns from `from` to `to`, in stages of
    /// at most [`TURN_STAGE_DEG`] of B: for each stage, a point on the bisector of the
    /// platform normals `n(b) = R_B(b)·Z` at its two ends, far enough from the pivot that the
    /// nozzle (every point at or above the tip, within `reach_xy` of its axis) stays on the
    /// platform's side of its plane for every B of the stage, since `n(b)·Z = cos b ≥ 0`.
    /// Returns (station, the pose at the end of its stage).
    fn turn_stations(&self, from: Pose, to: Pose) -> Vec<(DVec3, Pose)> {
        let stages = ((to.b_deg - from.b_deg).abs() / TURN_STAGE_DEG).ceil().max(1.0) as usize;
        let normal = |b: f64| DVec3::new(b.to_radians().sin(), 0.0, b.to_radians().cos());
        (1..=stages)
            .map(|i| {
                let f0 = (i - 1) as f64 / stages as f64;
                let f1 = i as f64 / stages as f64;
                let b0 = from.b_deg + f0 * (to.b_deg - from.b_deg);
                let b1 = from.b_deg + f1 * (to.b_deg - from.b_deg);
                let u = (normal(b0) + normal(b1)).normalize();
                let half = ((b1 - b0).abs() / 2.0).to_radians();
                let d = (self.reach_xy + TURN_CLEARANCE_MM + PLATFORM_SAMPLE_MM) / half.cos() + self.lift;
                (self.pivot + u * d, Pose { b_deg: b1, c_deg: from.c_deg + f1 * (to.c_deg - from.c_deg) })
            })
            .collect()
    }

    /// The way round that is safe by the rules alone: from `v` a lift to a level at least
    /// `base_z` and above every station, then at that level to each station of
    /// `stations` ([`Scene::turn_stations`]) and its stage of the turn. Returns the moves,
    /// the tool point they end at and the length of its path.
    fn turn_beside(&self, v: DVec3, base_z: f64, stations: &[(DVec3, Pose)]) -> (Vec<Move>, DVec3, f64) {
        let z = stations.iter().map(|(t, _)| t.z).fold(base_z, f64::max);
        let mut moves = vec![Move::Lift(v.with_z(z))];
        let mut at = v.with_z(z);
        let mut path = z - v.z;
        for (t, pose) in stations {
            let t = t.with_z(z);
            path += at.distance(t);
            moves.extend([Move::Travel(t), Move::Turn(*pose)]);
            at = t;
        }
        (moves, at, path)
    }

    /// Is the turn `from → to` with the tool point fixed at `tool` clear of the platform?
    fn turn_platform_clear(&self, from: Pose, to: Pose, tool: DVec3) -> bool {
        let rel = tool - self.pivot;
        let reach = rel.length() + self.shape.reach();
        let sweep = (to.b_deg - from.b_deg).abs().to_radians() + (to.c_deg - from.c_deg).abs().to_radians();
        let n = ((reach * sweep / PLATFORM_SAMPLE_MM).ceil() as usize).clamp(1, 1_000_000);
        (0..=n).all(|i| {
            let t = i as f64 / n as f64;
            let pose = Pose { b_deg: from.b_deg + t * (to.b_deg - from.b_deg), c_deg: from.c_deg + t * (to.c_deg - from.c_deg) };
            let inv = pose.rotation().transpose();
            !collides_nozzle_platform(&self.shape, inv * DVec3::Z, (inv * rel).z - PLATFORM_SAMPLE_MM)
        })
    }
}

/// The largest `ρ·|sin b| + z·cos b` over `b ∈ [b0, b1]` (radians, |b| ≤ π).
fn highest_on_tilt(rho: f64, z: f64, b0: f64, b1: f64) -> f64 {
    let f = |b: f64| rho * b.sin().abs() + z * b.cos();
    let theta = rho.atan2(z);
    let mut best = f(b0).max(f(b1));
    for b in [theta, -theta] {
        if b > b0 && b < b1 {
            best = best.max(f(b));
        }
    }
    best
}

/// One candidate way from the end of a strand to the start of the next.
#[derive(Debug, Clone)]
struct Candidate {
    moves: Vec<Move>,
    /// Time at the profile's feeds, s.
    cost: f64,
}

/// The motion of a whole schedule, its poses taken from `steps[k].platform`.
///
/// # Errors
/// A step whose pose does not bring its orientation up; a printed vertex farther than
/// [`MAX_MODEL_RADIUS_MM`] from the platform's centre; a step that needs the tool point
/// above `z_max_mm`; a vertex with no safe exit.
pub fn plan_motion(s: &Schedule) -> Result<MotionPlan, MotionError> {
    let p = &s.printer;
    for (i, st) in s.steps.iter().enumerate() {
        for v in [st.from, st.to] {
            let distance_mm = DVec3::from(s.vertices[v]).length();
            if distance_mm.is_nan() || distance_mm > MAX_MODEL_RADIUS_MM {
                return Err(MotionError::TooFar { step: i, edge: st.edge, vertex: v, distance_mm, limit_mm: MAX_MODEL_RADIUS_MM });
            }
        }
    }
    let poses: Vec<Pose> = s.steps.iter().map(|st| Pose { b_deg: st.platform.b_deg, c_deg: st.platform.c_deg }).collect();
    for (i, (st, pose)) in s.steps.iter().zip(&poses).enumerate() {
        let up = pose.rotation() * DVec3::from(st.orientation).normalize();
        let off = (up - DVec3::Z).length();
        if off.is_nan() || off >= POSE_UP {
            return Err(MotionError::PoseMismatch { step: i, edge: st.edge, b_deg: pose.b_deg, c_deg: pose.c_deg });
        }
    }
    let shape = NozzleShape::planning(&p.nozzle);
    let bare = NozzleShape { clearance: 0.0, ..shape };
    let scene = Scene {
        s,
        pivot: DVec3::from(p.kinematics.pivot_mm),
        shape,
        bare,
        reach_xy: shape.head_radius.max(shape.cone_len * shape.tan_a) + 1e-3,
        lift: min_lift(p),
        z_max: p.kinematics.z_max_mm,
    };
    let before: Vec<Vec<Move>> = (0..s.steps.len()).into_par_iter().map(|j| transition(&scene, &poses, j)).collect::<Result<_, _>>()?;
    let after = park(&scene, &poses)?;
    Ok(MotionPlan { poses, before, after })
}

/// The moves after the last strand: a lift clear of the print, then, when the last pose is
/// tilted, the platform tilted back to level (B = 0, C kept) above the turn height (or at
/// the stations beside the platform, as the fallback between strands does). The profile's
/// end block then starts from a level platform with the head above the print.
fn park(sc: &Scene<'_>, poses: &[Pose]) -> Result<Vec<Move>, MotionError> {
    let s = sc.s;
    let Some(last) = s.steps.last() else {
        return Ok(Vec::new());
    };
    let n = s.steps.len();
    let pose = poses[n - 1];
    let v = pose.to_machine(&s.printer.kinematics, sc.model(last.to));
    let clear = (sc.top(pose, n) + sc.lift).max(v.z + sc.lift);
    // Level is B = 0; C stays where it is (it turns the platform in its own plane).
    let level = Pose { b_deg: 0.0, c_deg: pose.c_deg };
    if pose == level {
        return Ok(vec![Move::Lift(v.with_z(clear.min(sc.z_max.max(v.z))))]);
    }
    let z = clear.max(sc.turn_height(pose, level, n));
    let direct = vec![Move::Lift(v.with_z(z)), Move::Turn(level)];
    if z <= sc.z_max && safe(sc, &direct, pose, v, n).is_ok() {
        return Ok(direct);
    }
    let (moves, at, _) = sc.turn_beside(v, clear, &sc.turn_stations(pose, level));
    let z = at.z;
    match safe(sc, &moves, pose, v, n) {
        Err(blocked) => Err(MotionError::NoExit { step: n - 1, edge: last.edge, vertex: last.to, blocked }),
        Ok(()) if z > sc.z_max => Err(MotionError::LevelTooHigh { needed_mm: z, z_max_mm: sc.z_max }),
        Ok(()) => Ok(moves),
    }
}

/// The moves before step `j`.
fn transition(sc: &Scene<'_>, poses: &[Pose], j: usize) -> Result<Vec<Move>, MotionError> {
    let s = sc.s;
    let k = &s.printer.kinematics;
    let g = &s.printer.gcode;
    let st = &s.steps[j];
    let pj = poses[j];
    let u = pj.to_machine(k, sc.model(st.from));
    let lin = |d: f64| d / g.travel_feed_mm_min * 60.0;
    if j == 0 {
        // From home: turn there (nothing is printed yet), then travel above the start and
        // come down. The start block is trusted to leave the head high.
        let above = u + DVec3::Z * sc.lift;
        let mut moves = Vec::new();
        if pj != Pose::HOME {
            moves.push(Move::Turn(pj));
        }
        moves.extend([Move::Travel(above), Move::Approach(u)]);
        return Ok(moves);
    }
    let prev = &s.steps[j - 1];
    let pi = poses[j - 1];
    if prev.to == st.from && pi == pj {
        return Ok(Vec::new());
    }
    let printed = j;
    let v = pi.to_machine(k, sc.model(prev.to));
    let lift = sc.lift;
    let turn = pi != pj;
    let turn_s = if turn { (pj.b_deg - pi.b_deg).hypot(pj.c_deg - pi.c_deg) / g.rotary_feed_deg_min * 60.0 } else { 0.0 };
    // The highest printed points in both poses and the turn bound, computed once here;
    // `safe` still checks each candidate's moves on its own.
    let top_i = sc.top(pi, printed) + lift;
    let top_j = if turn { sc.top(pj, printed) + lift } else { top_i };
    let zt = if turn { sc.turn_height(pi, pj, printed) } else { f64::NEG_INFINITY };
    let mut candidates: Vec<Candidate> = Vec::new();
    // Heights to try above the higher end: doubling from the minimum lift up to the level
    // that clears every printed point.
    let ladder = |base: f64, top: f64| -> Vec<f64> {
        let mut hs = Vec::new();
        let mut h = lift;
        while base + h < top {
            hs.push(base + h);
            h *= 2.0;
        }
        hs.push(top.max(base + lift));
        hs
    };
    // The way that is safe by the rules alone: level above everything printed in both
    // poses (and above the turn bound), turning at stations beside the platform (see
    // `turn_stations`); kept to say what blocks it when nothing is safe.
    let fallback = {
        let stations = if turn { sc.turn_stations(pi, pj) } else { Vec::new() };
        let (mut moves, at, path) = sc.turn_beside(v, top_i.max(top_j).max(zt).max(v.z + lift).max(u.z + lift), &stations);
        let z = at.z;
        let path = path + (z - u.z) + at.distance(u.with_z(z));
        moves.extend([Move::Travel(u.with_z(z)), Move::Approach(u)]);
        candidates.push(Candidate { moves: moves.clone(), cost: lin(path) + turn_s });
        moves
    };
    if !turn {
        let top = top_i;
        for z in ladder(v.z.max(u.z), top) {
            let a = v.with_z(z);
            let b = u.with_z(z);
            candidates.push(Candidate { moves: vec![Move::Lift(a), Move::Travel(b), Move::Approach(u)], cost: lin((z - v.z) + a.distance(b) + (z - u.z)) });
        }
        // Hops: lift by h, straight (perhaps sloping) travel, come down by h.
        let mut h = lift;
        while v.z.max(u.z) + h < top {
            let (a, b) = (v + DVec3::Z * h, u + DVec3::Z * h);
            candidates.push(Candidate { moves: vec![Move::Lift(a), Move::Travel(b), Move::Approach(u)], cost: lin(2.0 * h + a.distance(b)) });
            h *= 2.0;
        }
    } else {
        // Turn first, above v, then travel at the new pose.
        let turn_z = zt.max(v.z + lift);
        let a = v.with_z(turn_z);
        let mut zs = ladder(u.z, top_j);
        zs.push(turn_z);
        for z in zs {
            let b = u.with_z(z.max(u.z + lift));
            candidates.push(Candidate {
                moves: vec![Move::Lift(a), Move::Turn(pj), Move::Travel(b), Move::Approach(u)],
                cost: lin((turn_z - v.z) + a.distance(b) + (b.z - u.z)) + turn_s,
            });
        }
        // Travel first at the old pose, turn above u, then come down.
        let turn_z = zt.max(u.z + lift);
        let b = u.with_z(turn_z);
        let mut zs = ladder(v.z, top_i);
        zs.push(turn_z);
        for z in zs {
            let a = v.with_z(z.max(v.z + lift));
            candidates.push(Candidate {
                moves: vec![Move::Lift(a), Move::Travel(b), Move::Turn(pj), Move::Approach(u)],
                cost: lin((a.z - v.z) + a.distance(b) + (turn_z - u.z)) + turn_s,
            });
        }
    }
    candidates.sort_by(|a, b| a.cost.total_cmp(&b.cost));
    let mut needed = f64::INFINITY;
    for c in candidates {
        let high = highest(&c.moves, v);
        if high > sc.z_max {
            if high < needed && safe(sc, &c.moves, pi, v, printed).is_ok() {
                needed = high;
            }
        } else if safe(sc, &c.moves, pi, v, printed).is_ok() {
            return Ok(c.moves);
        }
    }
    if needed.is_finite() {
        return Err(MotionError::TooHigh { step: j, edge: st.edge, needed_mm: needed, z_max_mm: sc.z_max });
    }
    let blocked = safe(sc, &fallback, pi, v, printed).err().unwrap_or("moves");
    Err(MotionError::NoExit { step: j, edge: st.edge, vertex: prev.to, blocked })
}

/// The highest tool-point Z of a sequence starting at `start`.
fn highest(moves: &[Move], start: DVec3) -> f64 {
    moves
        .iter()
        .map(|m| match m {
            Move::Lift(p) | Move::Travel(p) | Move::Approach(p) => p.z,
            Move::Turn(_) => f64::NEG_INFINITY,
        })
        .fold(start.z, f64::max)
}

/// Is every move of the sequence safe, starting at tool point `start` in `pose`?
/// Whether every move of the sequence is safe, starting at tool point `start` in `pose`;
/// otherwise what blocks it first.
fn safe(sc: &Scene<'_>, moves: &[Move], mut pose: Pose, start: DVec3, printed: usize) -> Result<(), &'static str> {
    let mut at = start;
    for m in moves {
        let blocked = match *m {
            Move::Lift(p) => (!sc.segment_clear(pose, at, p, printed, true)).then_some("lift"),
            Move::Approach(p) => (!sc.segment_clear(pose, at, p, printed, true)).then_some("approach"),
            Move::Travel(p) => (!sc.segment_clear(pose, at, p, printed, false)).then_some("travel"),
            Move::Turn(to) => {
                if at.z < sc.turn_height(pose, to, printed) {
                    Some("turn (below the turn height)")
                } else if !sc.turn_platform_clear(pose, to, at) {
                    Some("turn (platform)")
                } else {
                    None
                }
            }
        };
        if let Some(b) = blocked {
            return Err(b);
        }
        match *m {
            Move::Lift(p) | Move::Approach(p) | Move::Travel(p) => at = p,
            Move::Turn(to) => pose = to,
        }
    }
    Ok(())
}

/// The tool point's path in the printing frame over the moves before each step, for
/// pictures: from the previous strand's end (for the first step, from above its start)
/// through every lift, turn (sampled along its arc: the tool point stands still while the
/// platform turns under it) and travel, down to the step's start. Empty where the strip
/// goes on.
pub fn model_paths(s: &Schedule, m: &MotionPlan) -> Vec<Vec<[f64; 3]>> {
    let k = &s.printer.kinematics;
    let pivot = DVec3::from(k.pivot_mm);
    let model = |pose: Pose, t: DVec3| (pose.rotation().transpose() * (t - pivot)).to_array();
    (0..s.steps.len())
        .map(|j| {
            let moves = &m.before[j];
            if moves.is_empty() {
                return Vec::new();
            }
            let (mut pose, mut at) = if j == 0 {
                (Pose::HOME, None)
            } else {
                let p = m.poses[j - 1];
                (p, Some(p.to_machine(k, DVec3::from(s.vertices[s.steps[j - 1].to]))))
            };
            let mut path: Vec<[f64; 3]> = at.iter().map(|&t| model(pose, t)).collect();
            for mv in moves {
                match *mv {
                    Move::Lift(p) | Move::Travel(p) | Move::Approach(p) => {
                        at = Some(p);
                        path.push(model(pose, p));
                    }
                    Move::Turn(to) => {
                        if let Some(t) = at {
                            for i in 1..=16 {
                                let f = i as f64 / 16.0;
                                path.push(model(Pose { b_deg: pose.b_deg + f * (to.b_deg - pose.b_deg), c_deg: pose.c_deg + f * (to.c_deg - pose.c_deg) }, t));
                            }
                        }
                        pose = to;
                    }
                }
            }
            path
        })
        .collect()
}

/// The totals of a motion plan for its schedule, at the profile's feeds.
pub fn totals(s: &Schedule, m: &MotionPlan) -> MotionTotals {
    let g = &s.printer.gcode;
    let k = &s.printer.kinematics;
    let mut t = MotionTotals::default();
    let mut at: Option<DVec3> = None;
    let mut pose = Pose::HOME;
    let account = |moves: &[Move], at: &mut Option<DVec3>, pose: &mut Pose, t: &mut MotionTotals| {
        for mv in moves {
            match *mv {
                Move::Lift(p) | Move::Travel(p) | Move::Approach(p) => {
                    if let Some(a) = *at {
                        let d = a.distance(p);
                        t.travel_mm += d;
                        t.lift_mm += (p.z - a.z).max(0.0);
                        t.motion_s += d / g.travel_feed_mm_min * 60.0;
                    }
                    *at = Some(p);
                }
                Move::Turn(to) => {
                    let d = (to.b_deg - pose.b_deg).hypot(to.c_deg - pose.c_deg);
                    t.rotation_deg += d;
                    t.motion_s += d / g.rotary_feed_deg_min * 60.0;
                    *pose = to;
                }
            }
        }
    };
    for (j, st) in s.steps.iter().enumerate() {
        if !m.before[j].is_empty() {
            t.starts += 1;
        }
        account(&m.before[j], &mut at, &mut pose, &mut t);
        pose = m.poses[j];
        let (p, q) = (DVec3::from(s.vertices[st.from]), DVec3::from(s.vertices[st.to]));
        t.extrude_s += p.distance(q) / g.wire_feed_mm_min * 60.0;
        t.dwell_s += g.dwell_ms / 1000.0;
        at = Some(pose.to_machine(k, q));
    }
    account(&m.after, &mut at, &mut pose, &mut t);
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tilt_bound_is_the_maximum_of_the_orbit_height() {
        // Dense sampling of the exact orbit height over B and C never exceeds the bound,
        // and comes within a hair of it.
        for &(px, py, pz) in &[(10.0, 0.0, 5.0), (-7.0, 3.0, 20.0), (0.0, 0.0, 30.0), (25.0, -25.0, 0.0)] {
            for &(b0, b1) in &[(-30.0f64, 10.0f64), (0.0, 0.0), (-90.0, 90.0), (20.0, 60.0)] {
                let bound = highest_on_tilt(f64::hypot(px, py), pz, b0.to_radians(), b1.to_radians());
                let mut best = f64::NEG_INFINITY;
                for i in 0..=200 {
                    let b = b0 + (b1 - b0) * i as f64 / 200.0;
                    for c in 0..360 {
                        let pose = Pose { b_deg: b, c_deg: c as f64 };
                        best = best.max((pose.rotation() * DVec3::new(px, py, pz)).z);
                    }
                }
                assert!(best <= bound + 1e-9, "{best} > {bound}");
                assert!(best >= bound - 0.05, "{best} << {bound}");
            }
        }
    }
}
