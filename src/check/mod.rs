//! `check`: an independent re-simulation of a [`Schedule`], step by step, against the rules
//! of ARCHITECTURE.md ("Printing frame and nozzle"): every edge printed once, `from`/`to` matching the edge, support, a unit
//! orientation within the tilt limit, and no collision of the nozzle with earlier strands,
//! with the strand being drawn, or with the platform, tested exactly (not sampled) with
//! its own geometry ([`geometry`](self) module docs: the forgiven nozzle and the exactness
//! argument). It shares no code with the planner (`geom`, `collide`), never plans or
//! repairs, reads no files and never panics: any schedule gets a [`CheckReport`].

pub(crate) mod geometry;
pub mod stiffness;

use glam::DVec3;
use serde::Serialize;

use crate::schedule::{Schedule, Status};
use crate::tolerance::{TILT_SLACK_DEG, UNIT_VECTOR};
use geometry::ForgivenNozzle;

/// What rule a [`Violation`] breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum ViolationKind {
    /// The schedule's indices or numbers are refused by [`Schedule::validate`].
    InvalidSchedule,
    /// The printer profile in the schedule is out of range; collisions were not tested.
    BadPrinter,
    /// A vertex lies below the platform by more than the platform tolerance.
    BelowPlatform,
    /// A step prints an edge printed by an earlier step.
    PrintedTwice,
    /// A step's `from`/`to` are not the two vertices of its edge.
    FromToMismatch,
    /// A step starts at a vertex neither on the platform nor on an earlier printed edge.
    Unsupported,
    /// A step's orientation is not a unit vector.
    BadOrientation,
    /// A step's orientation tilts farther from +z than the printer allows.
    TiltExceeded,
    /// The nozzle reaches an edge printed by an earlier step.
    CollisionEdge,
    /// The nozzle reaches the part of the edge already drawn.
    CollisionSelf,
    /// The nozzle reaches below the platform plane z = 0.
    CollisionPlatform,
    /// An edge is never printed although the status is complete, or is neither printed
    /// nor listed in `unprinted`.
    MissingEdge,
    /// The status or the `unprinted` list contradicts the steps.
    StatusMismatch,
    /// The schedule's `stiffness` figures differ from those `check` computes itself.
    StiffnessMismatch,
}

impl ViolationKind {
    /// The snake_case name, as in the JSON.
    pub fn name(self) -> &'static str {
        match self {
            ViolationKind::InvalidSchedule => "invalid_schedule",
            ViolationKind::BadPrinter => "bad_printer",
            ViolationKind::BelowPlatform => "below_platform",
            ViolationKind::PrintedTwice => "printed_twice",
            ViolationKind::FromToMismatch => "from_to_mismatch",
            ViolationKind::Unsupported => "unsupported",
            ViolationKind::BadOrientation => "bad_orientation",
            ViolationKind::TiltExceeded => "tilt_exceeded",
            ViolationKind::CollisionEdge => "collision_edge",
            ViolationKind::CollisionSelf => "collision_self",
            ViolationKind::CollisionPlatform => "collision_platform",
            ViolationKind::MissingEdge => "missing_edge",
            ViolationKind::StatusMismatch => "status_mismatch",
            ViolationKind::StiffnessMismatch => "stiffness_mismatch",
        }
    }
}

impl std::fmt::Display for ViolationKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One broken rule, with where it happens.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Violation {
    /// The step (index into `steps`), when the rule is about a step.
    pub step: Option<usize>,
    /// The edge concerned.
    pub edge: Option<usize>,
    /// Which rule.
    pub kind: ViolationKind,
    /// What and where, for a person.
    pub message: String,
    /// The other edge of a collision with an earlier edge.
    pub other_edge: Option<usize>,
    /// For collisions: the tip parameter along the step's edge (0 at `from`, 1 at `to`).
    pub tip_parameter: Option<f64>,
    /// For collisions: the point reached (printing frame, mm).
    pub point: Option<[f64; 3]>,
}

/// The outcome of [`check_schedule`]: the verdict, figures, and every violation in step
/// order (schedule-wide ones first, missing edges last).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckReport {
    /// No violation at all. A valid plan may still be incomplete (see `complete`).
    pub valid: bool,
    /// Valid, status `complete`, and every edge printed.
    pub complete: bool,
    /// The schedule's status.
    pub status: Status,
    /// Edges in the mesh.
    pub edges: usize,
    /// Steps in the schedule.
    pub steps: usize,
    /// Distinct edges printed by steps whose edge and `from`/`to` are consistent.
    pub printed: usize,
    /// Edges never printed.
    pub missing: usize,
    /// Entries of the `unprinted` list.
    pub unprinted_listed: usize,
    /// Steps with at least one collision (edge, self or platform).
    pub collisions: usize,
    /// Collision violations in all (one per step and earlier edge, plus self and platform).
    pub collision_pairs: usize,
    /// Steps starting at an unsupported vertex.
    pub unsupported: usize,
    /// Steps whose orientation is not a unit vector or tilts too far.
    pub bad_orientations: usize,
    /// Strips: maximal runs of steps where each starts where the previous one ended.
    pub strips: usize,
    /// Sum of the angles between consecutive steps' orientations, degrees.
    pub total_rotation_deg: f64,
    /// Step-and-earlier-edge pairs tested exactly (the rest were farther than the nozzle
    /// reaches).
    pub pairs_tested: usize,
    /// The nozzle actually tested, after forgiving grazing contact.
    pub forgiven_nozzle: ForgivenFigures,
    /// Every violation.
    pub violations: Vec<Violation>,
}

/// The forgiven nozzle's dimensions (geometry module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ForgivenFigures {
    /// Cone half-angle, degrees.
    pub cone_half_angle_deg: f64,
    /// Cone length, mm.
    pub cone_length_mm: f64,
    /// Head radius, mm.
    pub head_radius_mm: f64,
    /// Head axial range from the tip, mm.
    pub head_axial_mm: [f64; 2],
    /// Tip clearance, mm.
    pub tip_clearance_mm: f64,
}

/// A strand already drawn: edge, step, ends, and its bounding box.
struct Drawn {
    edge: usize,
    step: usize,
    a: DVec3,
    b: DVec3,
    lo: DVec3,
    hi: DVec3,
}

/// Re-simulates `s` step by step and reports every broken rule (module docs).
///
/// ```
/// use wireplan::{check_schedule, Printer, Schedule, Status, Step};
/// let mut s = Schedule::new(Status::Complete, Printer::default(), vec![[0.0; 3], [0.0, 0.0, 10.0]], vec![[0, 1]], vec![]);
/// let up = [0.0, 0.0, 1.0];
/// s.steps.push(Step { edge: 0, from: 0, to: 1, orientation: up, strip: 0, platform: Default::default() });
/// let report = check_schedule(&s);
/// assert!(report.valid && report.complete, "{:?}", report.violations);
/// ```
pub fn check_schedule(s: &Schedule) -> CheckReport {
    let nozzle = ForgivenNozzle::new(&s.printer.nozzle);
    let mut r = CheckReport {
        valid: false,
        complete: false,
        status: s.status,
        edges: s.edges.len(),
        steps: s.steps.len(),
        printed: 0,
        missing: 0,
        unprinted_listed: s.unprinted.len(),
        collisions: 0,
        collision_pairs: 0,
        unsupported: 0,
        bad_orientations: 0,
        strips: 0,
        total_rotation_deg: 0.0,
        pairs_tested: 0,
        forgiven_nozzle: figures_of(&nozzle, &s.printer.nozzle),
        violations: Vec::new(),
    };
    if let Err(e) = s.validate() {
        r.violations.push(violation(None, None, ViolationKind::InvalidSchedule, format!("the schedule is refused: {e}")));
        return r;
    }
    let geometry_ok = match s.printer.validate() {
        Ok(()) => true,
        Err(e) => {
            r.violations.push(violation(None, None, ViolationKind::BadPrinter, format!("the printer profile is refused ({e}); collisions were not tested")));
            false
        }
    };
    let tol = s.printer.platform_tolerance_mm;
    let verts: Vec<DVec3> = s.vertices.iter().map(|&v| DVec3::from(v)).collect();
    for (i, v) in verts.iter().enumerate() {
        if v.z < -tol {
            r.violations.push(violation(None, None, ViolationKind::BelowPlatform, format!("vertex {i} at z = {:.4} lies below the platform (tolerance {tol} mm)", v.z)));
        }
    }
    let mut printed_at: Vec<Option<usize>> = vec![None; s.edges.len()];
    let mut supported: Vec<bool> = verts.iter().map(|v| v.z <= tol).collect();
    let mut drawn: Vec<Drawn> = Vec::new();
    let mut prev: Option<(usize, Option<DVec3>)> = None; // (to, orientation) of the last step
    for (i, st) in s.steps.iter().enumerate() {
        let Some(&[ea, eb]) = s.edges.get(st.edge) else { continue };
        let (Some(&p), Some(&q)) = (verts.get(st.from), verts.get(st.to)) else { continue };
        let e = st.edge;
        let name = format!("step {i}: edge {e} (v{}→v{})", st.from, st.to);
        if let Some(j) = printed_at.get(e).copied().flatten() {
            r.violations.push(violation(Some(i), Some(e), ViolationKind::PrintedTwice, format!("{name} was already printed at step {j}")));
            continue;
        }
        if !((st.from == ea && st.to == eb) || (st.from == eb && st.to == ea)) {
            r.violations.push(violation(Some(i), Some(e), ViolationKind::FromToMismatch, format!("step {i}: from v{} to v{} does not match edge {e}, which joins v{ea} and v{eb}", st.from, st.to)));
            continue;
        }
        // Orientation.
        let w_raw = DVec3::from(st.orientation);
        let len = w_raw.length();
        let mut bad_orientation = false;
        let unit = (len - 1.0).abs() <= UNIT_VECTOR;
        if !unit {
            bad_orientation = true;
            r.violations.push(violation(Some(i), Some(e), ViolationKind::BadOrientation, format!("{name}: orientation ({:.6}, {:.6}, {:.6}) has length {len:.6}, not 1", w_raw.x, w_raw.y, w_raw.z)));
        }
        let w = (len > 1e-12 && len.is_finite()).then(|| w_raw / len);
        if let Some(w) = w {
            let tilt = w.z.clamp(-1.0, 1.0).acos().to_degrees();
            if tilt > s.printer.max_tilt_deg + TILT_SLACK_DEG {
                bad_orientation = true;
                r.violations.push(violation(Some(i), Some(e), ViolationKind::TiltExceeded, format!("{name}: tilt {tilt:.4}° exceeds the printer's {}°", s.printer.max_tilt_deg)));
            }
        }
        r.bad_orientations += usize::from(bad_orientation);
        // Support.
        if !supported.get(st.from).copied().unwrap_or(false) {
            r.unsupported += 1;
            r.violations.push(violation(Some(i), Some(e), ViolationKind::Unsupported, format!("{name} starts at v{}, which is neither on the platform (z = {:.4} > {tol} mm) nor a vertex of an edge printed before", st.from, p.z)));
        }
        // Collisions.
        if let (true, Some(w)) = (geometry_ok, w) {
            let before = r.collision_pairs;
            collide_step(&nozzle, i, e, &name, w, p, q, &drawn, &mut r);
            r.collisions += usize::from(r.collision_pairs > before);
        }
        // Figures along the order.
        match prev {
            Some((to, pw)) => {
                if to != st.from {
                    r.strips += 1;
                }
                if let (Some(a), Some(b)) = (pw, w) {
                    r.total_rotation_deg += a.dot(b).clamp(-1.0, 1.0).acos().to_degrees();
                }
            }
            None => r.strips += 1,
        }
        prev = Some((st.to, w));
        // The strand is drawn.
        if let Some(slot) = printed_at.get_mut(e) {
            *slot = Some(i);
        }
        for v in [st.from, st.to] {
            if let Some(sv) = supported.get_mut(v) {
                *sv = true;
            }
        }
        drawn.push(Drawn { edge: e, step: i, a: p, b: q, lo: p.min(q), hi: p.max(q) });
    }
    // Completeness and the unprinted list.
    r.printed = printed_at.iter().filter(|p| p.is_some()).count();
    r.missing = s.edges.len() - r.printed;
    let mut listed = vec![false; s.edges.len()];
    for u in &s.unprinted {
        if let Some(l) = listed.get_mut(u.edge) {
            *l = true;
        }
        if let Some(j) = printed_at.get(u.edge).copied().flatten() {
            r.violations.push(violation(Some(j), Some(u.edge), ViolationKind::StatusMismatch, format!("edge {} is listed as unprinted ({}) but is printed at step {j}", u.edge, u.reason)));
        }
    }
    match s.status {
        Status::Complete => {
            if !s.unprinted.is_empty() {
                r.violations.push(violation(None, None, ViolationKind::StatusMismatch, format!("status is complete but {} edge(s) are listed as unprinted", s.unprinted.len())));
            }
            for (k, (p, [a, b])) in printed_at.iter().zip(&s.edges).enumerate() {
                if p.is_none() {
                    r.violations.push(violation(None, Some(k), ViolationKind::MissingEdge, format!("edge {k} (v{a}–v{b}) is never printed, but the status is complete")));
                }
            }
        }
        status => {
            if r.missing == 0 {
                r.violations.push(violation(None, None, ViolationKind::StatusMismatch, format!("status is {status} but every edge is printed")));
            }
            for (k, ((p, [a, b]), l)) in printed_at.iter().zip(&s.edges).zip(&listed).enumerate() {
                if p.is_none() && !l {
                    r.violations.push(violation(None, Some(k), ViolationKind::MissingEdge, format!("edge {k} (v{a}–v{b}) is neither printed nor listed as unprinted (status {status})")));
                }
            }
        }
    }
    // Stiffness: recomputed by check's own assembly (stiffness.rs), only when the schedule
    // carries figures and its steps are sound enough to analyse.
    if r.violations.is_empty() {
        for (step, msg) in stiffness::mismatches(s, 20) {
            r.violations.push(violation(step, step.map(|k| s.steps[k].edge), ViolationKind::StiffnessMismatch, msg));
        }
    }
    r.valid = r.violations.is_empty();
    r.complete = r.valid && s.status == Status::Complete && r.missing == 0;
    r
}

/// The collision tests of one step: platform, self, then every earlier strand in order.
#[allow(clippy::too_many_arguments)]
fn collide_step(nozzle: &ForgivenNozzle, i: usize, e: usize, name: &str, w: DVec3, p: DVec3, q: DVec3, drawn: &[Drawn], r: &mut CheckReport) {
    let fmt = |v: DVec3| format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z);
    // Platform: the lowest tip is an end of the strand.
    if let Some((dz, y, piece)) = nozzle.lowest_point(w) {
        let (tip, s_tip, v_tip) = if p.z <= q.z { (p, 0.0, "from") } else { (q, 1.0, "to") };
        if tip.z + dz < 0.0 {
            let x = tip + y;
            r.collision_pairs += 1;
            r.violations.push(Violation {
                tip_parameter: Some(s_tip),
                point: Some(x.to_array()),
                ..violation(Some(i), Some(e), ViolationKind::CollisionPlatform, format!("{name}: the nozzle {} goes below the platform, to z = {:.3}, with the tip at its {v_tip} end (tip parameter {s_tip}), point {}", piece.name(), x.z, fmt(x)))
            });
        }
    }
    // Self: the drawn part [p, t], worst at t = q.
    if let Some(hit) = nozzle.reach_self(w, p, q) {
        let x = q + hit.y;
        r.collision_pairs += 1;
        r.violations.push(Violation {
            tip_parameter: Some(1.0),
            point: Some(x.to_array()),
            ..violation(Some(i), Some(e), ViolationKind::CollisionSelf, format!("{name} collides with itself: at tip parameter 1 the nozzle {} reaches the drawn part at point {}", hit.piece.name(), fmt(x)))
        });
    }
    // Earlier strands within the swept nozzle's box.
    let (nlo, nhi) = nozzle.bounds(w);
    let (lo, hi) = (p.min(q) + nlo, p.max(q) + nhi);
    for d in drawn {
        if d.hi.x < lo.x || d.hi.y < lo.y || d.hi.z < lo.z || d.lo.x > hi.x || d.lo.y > hi.y || d.lo.z > hi.z {
            continue;
        }
        r.pairs_tested += 1;
        if let Some(hit) = nozzle.reach_segment(w, p, q, d.a, d.b) {
            let x = d.a + (d.b - d.a) * hit.u;
            r.collision_pairs += 1;
            r.violations.push(Violation {
                other_edge: Some(d.edge),
                tip_parameter: Some(hit.s),
                point: Some(x.to_array()),
                ..violation(Some(i), Some(e), ViolationKind::CollisionEdge, format!("{name} collides with edge {} printed at step {}: the nozzle {} reaches it at tip parameter {:.3}, point {}", d.edge, d.step, hit.piece.name(), hit.s, fmt(x)))
            });
        }
    }
}

fn violation(step: Option<usize>, edge: Option<usize>, kind: ViolationKind, message: String) -> Violation {
    Violation { step, edge, kind, message, other_edge: None, tip_parameter: None, point: None }
}

fn figures_of(n: &ForgivenNozzle, orig: &crate::printer::Nozzle) -> ForgivenFigures {
    use crate::tolerance::{CHECK_GRAZE_DEG, CHECK_GRAZE_MM};
    let head = n.pieces.iter().find(|p| p.kind == geometry::PieceKind::Head);
    ForgivenFigures {
        cone_half_angle_deg: orig.cone_half_angle_deg - CHECK_GRAZE_DEG,
        cone_length_mm: orig.cone_length_mm - CHECK_GRAZE_MM,
        head_radius_mm: head.and_then(|h| h.radius).unwrap_or(0.0),
        head_axial_mm: head.map_or([0.0, 0.0], |h| [h.a_lo, h.a_hi]),
        tip_clearance_mm: n.clearance,
    }
}
