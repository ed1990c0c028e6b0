//! Every numeric tolerance of wireplan in one place. Holds constants only; no logic.
//!
//! Lengths are millimetres in the printing frame, angles radians unless the name says
//! degrees. The planner side (`geom`, `collide`) is *conservative*: touching counts as a
//! collision. The checking side (`check`) *forgives* grazing contact by
//! [`CHECK_GRAZE_MM`] / [`CHECK_GRAZE_DEG`], so that an exact planner always passes its own
//! check and a wrong one does not.

/// Relative tolerance for welding vertices: two positions closer than this times the
/// bounding-box diagonal become one vertex.
pub const WELD_RELATIVE: f64 = 1e-7;

/// Largest placed model, mm, along any axis: beyond it the input's units are surely wrong
/// and the single-precision broad phase of the collision graph would lose all precision.
pub const MAX_EXTENT_MM: f64 = 1e6;

/// A vertex the source marks as grounded (frame JSON `is_grounded`) that placement leaves
/// at most this high, mm, is put onto the platform (z = 0) and reported; a higher one stays
/// where it is and is not taken as resting on the platform (a warning says so). The shared
/// frames are off by up to 3.2 mm (bunny) and 0.1 mm (Klein bottle).
pub const GROUNDED_SNAP_MM: f64 = 5.0;

/// A vertex closer than this times the bounding-box diagonal to the inside of an edge it
/// is not an end of is a T-junction (reported, not changed).
pub const T_JUNCTION_RELATIVE: f64 = 1e-6;

/// Faces whose area is below this times the squared bounding-box diagonal are degenerate.
pub const DEGENERATE_AREA_RELATIVE: f64 = 1e-12;

/// How far the collision graph's culling widens a bound that must hold every colliding
/// orientation, against rounding: radians for angles, absolute for cosines, relative for
/// distances. Wider only sends more orientations to the exact tests.
pub const CULL_WIDEN: f64 = 1e-6;

/// How far (relative) a lower bound of a squared distance must clear its threshold before
/// it stands in for the exact test it spares (`geom::FarHead`'s lanes): far above the
/// rounding of either, so both say the same.
pub const LANE_BOUND_RELATIVE: f64 = 1e-9;

/// How far, as a fraction of S² (S = |y0| + |u| + |v|, P's scale), a single-precision
/// corner value or tangent-plane bound of `geom::FarHead`'s wide lanes must clear its
/// threshold before it decides the lane; nearer, the `f64` test decides. Counting the
/// roundings (inputs rounded to `f32`, dot products within 5u of their vectors' lengths,
/// u = 2⁻²⁴, then the quadratic's coefficients and the corners' sums) bounds the `f32`
/// error by about 60u·S² ≈ 3.6e-6 S²; 2⁻¹⁶ S² is four times that, so an `f32` answer
/// is the `f64` one (`single_lanes_stay_within_their_margin` measures under 1e-6 S²).
pub const SINGLE_LANE_MARGIN: f64 = 1.0 / 65536.0;

/// The same for a length the wide lanes compare (an axial coordinate against the nozzle's
/// heights), as a fraction of the larger of S and the head's top: an `f32` dot product of
/// P's vectors with ω, and their sums, are within 7u·S of the `f64` ones, and a height
/// rounds by u of itself; 2⁻¹⁸ is eight times that.
pub const SINGLE_LENGTH_MARGIN: f64 = 1.0 / 262144.0;

/// The same for the wide lanes' cosine between ω and P's cone axis (both unit vectors:
/// an `f32` dot product is within 1e-6 of the `f64` one).
pub const SINGLE_COS_MARGIN: f64 = 1e-5;

/// The band (mm, and for the cone's angle test `z − cos α·|y|`, mm too) around the
/// nozzle's surface within which the sampled mode's closed forms leave an orientation to
/// the polygon kernel: grown by it they prove a miss, shrunk by it a hit. Wider than the
/// kernels' slack and rounding, so the sampled graph is the kernel's bit for bit; wider
/// only sends more orientations to the kernel.
pub const SAMPLED_BAND_MM: f64 = 1e-6;

/// How far (radians) [`crate::geom::TipSector`] widens the cone's half-angle before it
/// rejects an orientation for a pair that shares a vertex: far above the kernels' slack
/// and rounding seen from a point at least [`SECTOR_MIN_CLEARANCE_MM`] from the tip
/// (1e-7 mm there is 2e-6 rad), so a rejection is one the polygon kernel would make.
pub const SECTOR_WIDEN_RAD: f64 = 1e-3;

/// The least tip clearance (mm) for which [`crate::geom::TipSector`] rejects: the
/// kernel's points lie at least this far from the tip, where its slack is a small angle.
pub const SECTOR_MIN_CLEARANCE_MM: f64 = 0.05;

/// A 2×2 system whose determinant is below this times the product of its diagonal is
/// treated as singular (the far-pair quadratic then takes its minimum on the edges).
pub const SINGULAR_RELATIVE: f64 = 1e-12;

/// Geometric slack (mm) used by the collision kernels when deciding whether a candidate
/// point lies in a closed set. Positive slack makes the planner more conservative.
pub const KERNEL_SLACK_MM: f64 = 1e-7;

/// Safety margin of the planner (mm): it plans with the nozzle grown by this much on
/// every side and the tip clearance shrunk by it, so plans keep that distance from the
/// true nozzle. Larger than [`CHECK_GRAZE_MM`] and than the 0.05 mm that
/// `contract/check_plan.py` forgives, so plans pass both checkers.
pub const PLAN_MARGIN_MM: f64 = 0.1;

/// Safety margin of the planner on the cone half-angle, degrees.
pub const PLAN_MARGIN_DEG: f64 = 0.1;

/// Slack below the platform plane (mm) that still counts as "on" the platform for the
/// nozzle-versus-platform test.
pub const PLATFORM_SLACK_MM: f64 = 1e-6;

/// Grazing contact forgiven by `check`, in millimetres (nozzle shrunk, clearance grown).
pub const CHECK_GRAZE_MM: f64 = 0.01;

/// Grazing contact forgiven by `check`, in degrees (cone half-angle shrunk).
pub const CHECK_GRAZE_DEG: f64 = 0.01;

/// A step's orientation must be a unit vector within this.
pub const UNIT_VECTOR: f64 = 1e-6;

/// Slack (degrees) allowed on the tilt limit when checking a schedule.
pub const TILT_SLACK_DEG: f64 = 1e-6;

/// Rounding allowance (mm) of `check`'s closed-form geometry: a candidate point it
/// computed on a nozzle surface counts as inside that nozzle piece when it is outside by
/// no more than this. Makes `check` stricter by at most this much.
pub const CHECK_ROUNDING_MM: f64 = 1e-7;

/// Rounding allowance of `check` on segment parameters (dimensionless, 0..1): a candidate
/// this far outside its segment is clamped onto it, any farther is dropped.
pub const CHECK_ROUNDING_PARAM: f64 = 1e-12;

/// A nozzle orientation whose horizontal component (the sine of its tilt) is below this
/// counts as vertical for the machine kinematics: the platform keeps its previous C.
pub const VERTICAL_SINE: f64 = 1e-9;

/// Slack (degrees) on the profile's B limits when writing G-code, for rounding only.
pub const B_LIMIT_SLACK_DEG: f64 = 1e-9;

/// Mesh preparation: a vertex this close to a cut plane (mm) is put on it, so a cut never
/// makes a sliver edge shorter than this.
pub const PREP_SNAP_MM: f64 = 1e-6;

/// Mesh preparation: angular margin (radians) below which two edge directions around a
/// vertex count as the same in the face-recovery corner test.
pub const PREP_ANGLE_EPS_RAD: f64 = 1e-9;

/// Motion between strands: a platform turn is safe when the tool point is this far (mm)
/// above the highest point any printed vertex can reach during the turn.
pub const TURN_CLEARANCE_MM: f64 = 0.5;

/// Motion between strands: the farthest a printed vertex may lie from the printing frame's
/// origin (the platform's centre), mm. No 5-axis wire printer has a platform near this
/// size; a schedule beyond it (another unit, a corrupt file) is refused by the motion
/// planner at once instead of sampling turns kilometres wide.
pub const MAX_MODEL_RADIUS_MM: f64 = 1000.0;

/// Motion between strands: the platform plane is tested along a turn at poses close enough
/// that the nozzle's lowest point moves by at most this much (mm) between them, and each
/// tested pose must clear the plane by as much.
pub const PLATFORM_SAMPLE_MM: f64 = 0.05;

/// Motion between strands: a platform turn that tilts B by more than this (degrees) is
/// made in stages, each with the tool point at a station beside the platform where the
/// nozzle stays on the platform's side of its plane throughout the stage.
pub const TURN_STAGE_DEG: f64 = 80.0;

/// A step's platform pose must bring its orientation to machine +Z within this (the length
/// of the difference of unit vectors) for the G-code to drive it.
pub const POSE_UP: f64 = 1e-6;

/// `simulate`: an extruding move matches its plan step when its two ends, mapped into the
/// model frame, lie within this of the step's `from` and `to` vertices (mm). Covers the
/// G-code's three decimals on X Y Z and on the rotary axes at the size of a print.
pub const SIM_MATCH_MM: f64 = 0.02;

/// `simulate`: while a printed strand may be within reach of a turning nozzle, it is
/// tested exactly after at most this much motion relative to the nozzle (mm), so no
/// penetration deeper than half of it into the forgiven nozzle can pass between two
/// samples. The platform plane is sampled likewise.
pub const SIM_STEP_MM: f64 = 0.02;

/// Stiffness analysis: a strand shorter than this (mm) has no beam stiffness; a schedule
/// with one is refused by the analysis, naming the step.
pub const STIFFNESS_MIN_STRAND_MM: f64 = 1e-9;

/// Stiffness analysis: two consecutive steps whose platform angles differ by more than this
/// (degrees, B or C) change the pose, so the second starts its strand anew.
pub const STIFFNESS_POSE_DEG: f64 = 1e-9;

/// `check`: its own stiffness figures agree with the schedule's when they differ by at
/// most this fraction of the larger, or by [`STIFFNESS_CHECK_ABSOLUTE`].
pub const STIFFNESS_CHECK_RELATIVE: f64 = 1e-6;

/// `check`: absolute agreement of stiffness figures (mm, or mm/N).
pub const STIFFNESS_CHECK_ABSOLUTE: f64 = 1e-9;

/// Long strip rule (issue 15): the most free strands in a row a strip may hang one from
/// another (a strand whose far end joins nothing yet, printed from the free tip of
/// another). One is the paper's usual case: a strand out of a held vertex.
pub const STRIP_MAX_CHAIN: usize = 2;

/// Long strip rule: a free strand hung from another's free tip must rise within this many
/// degrees of vertical, so the tip below is loaded along its strand, not bent.
pub const STRIP_CHAIN_MAX_TILT_DEG: f64 = 45.0;

/// Long strip rule: the weight (radians of rotation) of an orientation change inside a
/// strip when orientations are chosen, above any rotation it could save (π), so a strip
/// keeps one platform pose wherever its open sets share one.
pub const STRIP_POSE_WEIGHT: f64 = 2.0 * std::f64::consts::PI;

/// Long strip rule: a platform turn counted as this much travel (mm) per degree when the
/// next strip's start is chosen near the last strip's end.
pub const STRIP_TURN_MM_PER_DEG: f64 = 1.0;

/// Long strip rule: the largest total rotation allowed, as a multiple of the paper's
/// strips' on the same mesh; the long strips that would turn more are not used.
pub const STRIP_ROTATION_BUDGET: f64 = 1.2;
