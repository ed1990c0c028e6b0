//! Exact geometry kernels of the planner: the nozzle volume (ARCHITECTURE.md, "Printing
//! frame and nozzle") swept along a segment against another segment, against the edge's
//! own drawn part and against the platform, plus the culling bounds that decide whole
//! ranges of orientations at once.
//! Knows no meshes, graphs or files; `check` has its own, separate geometry.
//!
//! Kernels are named `[operation]_[shape1]_[shape2]` (parry's convention). Every kernel
//! works in the *nozzle frame* of an orientation ω: a right-handed orthonormal frame
//! ([`DirFrame`]) whose third axis is ω, so the nozzle is vertical with its tip at the
//! origin: the cone is `0 ≤ z ≤ L, |xy| ≤ z·tan α`, the head `L ≤ z ≤ L + H, |xy| ≤ R`,
//! and the clearance ball `|y| ≤ c` is never a collision.
//!
//! **Conservative:** closed sets and [`crate::tolerance::KERNEL_SLACK_MM`] make touching
//! count as a collision, so a plan built on these kernels passes `check`, which forgives
//! grazing contact.

mod cull;
mod far_head;
mod near_cone;
mod nozzle;
mod probe;
mod sampled;
mod segment;
mod simd;

pub use cull::{angular_reach, angular_reach_cone, angular_reach_head, inner_cap, CapSlice, DirBlock, DirIndex, DirectionCone, WideBlock, WideRun, WIDE_LANES};
pub use nozzle::{
    collides_nozzle_platform, collides_nozzle_polygon, collides_nozzle_polygon_parts, collides_swept_nozzle_segment_parts, collides_nozzle_segment, collides_swept_nozzle_segment,
    self_collides_nozzle_segment, NozzleShape,
};
pub use far_head::{AxisGram, FarHead};
pub use near_cone::{NearCone, TipSector};
pub use probe::{ProbeLanes, CONE_ON, HEAD_ON, PROBE_HIT};
pub use sampled::{SampledCount, SampledNozzle};
pub use segment::distance_segment_segment;

use glam::DVec3;

/// A right-handed orthonormal frame whose `w` axis is an orientation ω.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DirFrame {
    /// First axis perpendicular to `w`.
    pub e1: DVec3,
    /// Second axis, `w × e1`.
    pub e2: DVec3,
    /// The orientation.
    pub w: DVec3,
}

impl DirFrame {
    /// The frame of unit vector `w` (any perpendicular pair; deterministic).
    pub fn new(w: DVec3) -> DirFrame {
        let w = w.normalize();
        let helper = if w.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
        let e1 = (helper - w * helper.dot(w)).normalize();
        let e2 = w.cross(e1);
        DirFrame { e1, e2, w }
    }
    /// Coordinates of world vector `y` in this frame.
    #[inline]
    pub fn local(&self, y: DVec3) -> DVec3 {
        DVec3::new(y.dot(self.e1), y.dot(self.e2), y.dot(self.w))
    }
}
