//! The machine frame of a printer profile's kinematics: the platform pose (B about machine
//! Y, C about the platform normal) that brings a nozzle orientation to machine +Z, chosen
//! within the profile's B limits with the shortest C turn, and the map of model points to
//! machine coordinates. Writes no G-code and reads no files.
//!
//! Convention: a model point `p` goes to machine `pivot + R_B(b)·R_C(c)·p`, with `R_C`
//! the rotation about model z and `R_B` the rotation about machine Y (both right-handed,
//! angles in degrees); the pose for orientation ω satisfies `R_B(b)·R_C(c)·ω = +Z`. The
//! G-code axis values are `b_sign·b` and `c_sign·c`; the B limits apply to the value
//! written. C is continuous (never wrapped to ±180°).

use glam::{DMat3, DVec3};

use crate::printer::Kinematics;
use crate::schedule::{PlatformAngles, Schedule};
use crate::tolerance::{B_LIMIT_SLACK_DEG, VERTICAL_SINE};

/// A platform pose, degrees, before the profile's signs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Tilt about machine Y.
    pub b_deg: f64,
    /// Rotation about the platform normal (continuous).
    pub c_deg: f64,
}

impl Pose {
    /// B = C = 0: the platform level, as homed.
    pub const HOME: Pose = Pose { b_deg: 0.0, c_deg: 0.0 };

    /// `R_B(b)·R_C(c)`: printing frame to machine frame, without the pivot.
    pub fn rotation(self) -> DMat3 {
        DMat3::from_rotation_y(self.b_deg.to_radians()) * DMat3::from_rotation_z(self.c_deg.to_radians())
    }

    /// The machine coordinates of model point `p`.
    pub fn to_machine(self, k: &Kinematics, p: DVec3) -> DVec3 {
        DVec3::from(k.pivot_mm) + self.rotation() * p
    }

    /// The axis values the G-code carries: (`b_sign·b`, `c_sign·c`).
    pub fn axis_values(self, k: &Kinematics) -> (f64, f64) {
        (k.b_sign * self.b_deg, k.c_sign * self.c_deg)
    }
}

impl From<Pose> for PlatformAngles {
    fn from(p: Pose) -> PlatformAngles {
        PlatformAngles { b_deg: p.b_deg, c_deg: p.c_deg }
    }
}

impl From<PlatformAngles> for Pose {
    fn from(p: PlatformAngles) -> Pose {
        Pose { b_deg: p.b_deg, c_deg: p.c_deg }
    }
}

/// Why no pose exists for an orientation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
#[allow(missing_docs)] // variant fields are described by the messages
pub enum MachineError {
    /// The orientation is zero or not finite.
    #[error("orientation {0:?} is not a direction")]
    NotADirection([f64; 3]),
    /// Both platform solutions need a B outside the profile's limits.
    #[error("a tilt of {tilt_deg:.3}° needs B = {b_first:.3} or {b_second:.3}, outside the profile's limits [{b_min:.3}, {b_max:.3}]")]
    BeyondLimits { tilt_deg: f64, b_first: f64, b_second: f64, b_min: f64, b_max: f64 },
}

/// Wraps an angle difference into (-180, 180].
fn wrap180(d: f64) -> f64 {
    let r = d.rem_euclid(360.0);
    if r > 180.0 {
        r - 360.0
    } else {
        r
    }
}

/// The pose that brings orientation `w` (printing frame) to machine +Z, starting from
/// `prev`.
///
/// A tilted `w` has two poses, (b = −tilt, c = −azimuth) and (b = +tilt, c = 180° −
/// azimuth), each with C unwrapped to the nearest turn from `prev.c_deg`. Of those whose
/// written B lies within the profile's limits, the one moving least (|ΔB| + |ΔC|) wins,
/// the first on a tie. A vertical `w` keeps `prev`'s C with B = 0.
///
/// # Errors
/// A zero or non-finite `w`; a tilt that neither pose can reach within the B limits.
pub fn pose_for(k: &Kinematics, w: [f64; 3], prev: Pose) -> Result<Pose, MachineError> {
    let v = DVec3::from(w);
    let len = v.length();
    if !len.is_finite() || len == 0.0 {
        return Err(MachineError::NotADirection(w));
    }
    let v = v / len;
    let h = v.x.hypot(v.y);
    let (tilt, candidates) = if h < VERTICAL_SINE {
        (0.0, vec![Pose { b_deg: 0.0, c_deg: prev.c_deg }])
    } else {
        let tilt = h.atan2(v.z).to_degrees();
        let azimuth = v.y.atan2(v.x).to_degrees();
        let unwrap = |c: f64| prev.c_deg + wrap180(c - prev.c_deg);
        (tilt, vec![Pose { b_deg: -tilt, c_deg: unwrap(-azimuth) }, Pose { b_deg: tilt, c_deg: unwrap(180.0 - azimuth) }])
    };
    let within = |p: &Pose| within_limits(k, *p);
    let cost = |p: &Pose| (p.b_deg - prev.b_deg).abs() + (p.c_deg - prev.c_deg).abs();
    let mut best: Option<Pose> = None;
    for p in candidates.iter().filter(|p| within(p)) {
        if best.is_none_or(|b| cost(p) < cost(&b)) {
            best = Some(*p);
        }
    }
    best.ok_or(MachineError::BeyondLimits {
        tilt_deg: tilt,
        b_first: -k.b_sign * tilt,
        b_second: k.b_sign * tilt,
        b_min: k.b_min_deg,
        b_max: k.b_max_deg,
    })
}

/// The poses of a sequence of orientations, each chosen by [`pose_for`] from the one
/// before (the first from [`Pose::HOME`]): the poses the G-code drives, which every
/// schedule carries as `steps[k].platform`. An orientation that no pose reaches within the
/// B limits gets the unlimited pose (b = −tilt), so that writing G-code names its step.
pub fn poses(k: &Kinematics, orientations: impl IntoIterator<Item = [f64; 3]>) -> Vec<Pose> {
    let unlimited = Kinematics { b_min_deg: f64::NEG_INFINITY, b_max_deg: f64::INFINITY, ..k.clone() };
    let mut prev = Pose::HOME;
    orientations
        .into_iter()
        .map(|w| {
            let p = pose_for(k, w, prev).or_else(|_| pose_for(&unlimited, w, prev)).unwrap_or(prev);
            prev = p;
            p
        })
        .collect()
}

/// Sets every `steps[k].platform` of `s` to the pose of [`poses`] under its profile.
pub fn assign_poses(s: &mut Schedule) {
    let ps = poses(&s.printer.kinematics, s.steps.iter().map(|st| st.orientation));
    for (st, p) in s.steps.iter_mut().zip(ps) {
        st.platform = p.into();
    }
}

/// Whether pose `p`'s written B lies within the profile's limits.
pub fn within_limits(k: &Kinematics, p: Pose) -> bool {
    let b = k.b_sign * p.b_deg;
    b >= k.b_min_deg - B_LIMIT_SLACK_DEG && b <= k.b_max_deg + B_LIMIT_SLACK_DEG
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::printer::Printer;

    #[test]
    fn poses_bring_orientation_up_and_turn_least() {
        let k = Printer::default().kinematics;
        let mut prev = Pose::HOME;
        for w in [[0.3, 0.4, 0.866], [-0.7, 0.1, 0.2], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-0.1, -0.0001, 0.9], [0.5, 0.5, 0.1]] {
            let p = pose_for(&k, w, prev).unwrap();
            let up = p.rotation() * DVec3::from(w).normalize();
            assert!((up - DVec3::Z).length() < 1e-9, "{w:?} -> {p:?}");
            assert!((p.c_deg - prev.c_deg).abs() <= 180.0 + 1e-9, "{prev:?} -> {p:?}");
            prev = p;
        }
        // Vertical keeps C.
        let p = pose_for(&k, [0.0, 0.0, 1.0], Pose { b_deg: -20.0, c_deg: 417.0 }).unwrap();
        assert_eq!(p, Pose { b_deg: 0.0, c_deg: 417.0 });
        // A tilt towards -x from home turns B the other way instead of spinning C by 180°.
        let p = pose_for(&k, [-0.5, 0.0, 0.866], Pose::HOME).unwrap();
        assert!(p.c_deg.abs() < 1e-9 && p.b_deg > 0.0, "{p:?}");
    }

    #[test]
    fn c_is_continuous_over_many_turns() {
        let k = Printer::default().kinematics;
        let mut prev = Pose::HOME;
        for i in 0..200 {
            let a = (i as f64 * 10.0).to_radians();
            let p = pose_for(&k, [0.5 * a.cos(), 0.5 * a.sin(), 0.866], prev).unwrap();
            assert!((p.c_deg - prev.c_deg).abs() <= 10.0 + 1e-9, "step {i}: {prev:?} -> {p:?}");
            prev = p;
        }
        assert!(prev.c_deg.abs() > 1000.0, "C wound up: {prev:?}");
    }

    #[test]
    fn limits_and_signs() {
        let mut k = Printer::default().kinematics;
        k.b_min_deg = 0.0;
        k.b_max_deg = 45.0;
        let w = [0.5, 0.0, 0.75f64.sqrt()];
        // Only the b = +tilt pose is allowed.
        let p = pose_for(&k, w, Pose::HOME).unwrap();
        assert!((p.b_deg - 30.0).abs() < 1e-6 && (p.c_deg.abs() - 180.0).abs() < 1e-6, "{p:?}");
        k.b_sign = -1.0;
        let p = pose_for(&k, w, Pose::HOME).unwrap();
        assert!((p.b_deg + 30.0).abs() < 1e-6 && p.c_deg.abs() < 1e-6, "{p:?}");
        assert!((p.axis_values(&k).0 - 30.0).abs() < 1e-6);
        let e = pose_for(&k, [1.0, 0.0, 0.1], Pose::HOME).unwrap_err();
        assert!(matches!(e, MachineError::BeyondLimits { .. }), "{e}");
        assert!(pose_for(&k, [0.0, 0.0, 0.0], Pose::HOME).is_err());
        assert!(pose_for(&k, [f64::NAN, 0.0, 1.0], Pose::HOME).is_err());
    }
}
