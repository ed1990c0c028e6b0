//! The AVX2 dispatch of the lane kernels the compiler vectorises (`NearCone::mark_hits`,
//! the sampled mode's): the same Rust code, compiled once with AVX2 enabled and once
//! without, chosen at run time by the CPU's feature flags. Holds no intrinsics: the lanes
//! are plain loops the compiler vectorises, without fused multiply-add, so both builds
//! give bit-identical results. (`FarHead::mark_hits` and `ProbeLanes::classify`, the
//! hottest, have their AVX2 versions written in `f32` intrinsics and dispatch themselves;
//! what they share, P's vectors rounded to `f32`, is [`SingleP`] here.)

/// Defines a method that runs a lane method compiled with AVX2 where the CPU has it, and
/// as ordinary code elsewhere (other CPUs, other architectures):
///
/// ```ignore
/// avx2_dispatch! {
///     /// Docs of the public method.
///     pub fn mark_hits(&self, cap: &CapSlice<'_>, bits: &mut [u64]) -> (u64, bool);
///     avx2: mark_hits_avx2, lanes: mark_hits_lanes
/// }
/// ```
///
/// defines `mark_hits`, which checks the CPU once per call, and the private
/// `#[target_feature(enable = "avx2")]` method `mark_hits_avx2`; both call the lane method
/// `mark_hits_lanes`, which must be `#[inline(always)]` so it is compiled inside each.
///
/// A macro rather than a function taking a closure: the `#[target_feature]` method gets
/// the lane method's own arguments, so the compiler still knows that `&mut` outputs
/// alias nothing the lanes read. Through a closure's captures it does not, reloads the
/// inputs after every store and vectorises less (ProbeLanes' lanes stayed scalar, and
/// `wireplan collide` took 5% longer).
macro_rules! avx2_dispatch {
    (
        $(#[$doc:meta])*
        $vis:vis fn $name:ident(&self $(, $arg:ident: $ty:ty)* $(,)?) $(-> $ret:ty)?;
        avx2: $avx2:ident, lanes: $lanes:ident
    ) => {
        $(#[$doc])*
        $vis fn $name(&self $(, $arg: $ty)*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU has AVX2, checked just above.
                    return unsafe { self.$avx2($($arg),*) };
                }
            }
            self.$lanes($($arg),*)
        }

        /// The lanes compiled with AVX2.
        ///
        /// # Safety
        ///
        /// The CPU must have AVX2.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        unsafe fn $avx2(&self $(, $arg: $ty)*) $(-> $ret)? {
            self.$lanes($($arg),*)
        }
    };
}

pub(super) use avx2_dispatch;

/// P's vectors (P = {y0 + s·u + t·v}) and a unit axis rounded to `f32` for the `f32` lanes
/// (`FarHead`'s, `ProbeLanes`'), with P's scale S = |y0| + |u| + |v|, which bounds every
/// axial coordinate of P and which their margins are measured against.
#[derive(Debug, Clone, Copy)]
pub(super) struct SingleP {
    pub y0: [f32; 3],
    pub u: [f32; 3],
    pub v: [f32; 3],
    pub axis: [f32; 3],
    pub scale: f64,
}

impl SingleP {
    pub(super) fn new(y0: glam::DVec3, u: glam::DVec3, v: glam::DVec3, axis: glam::DVec3) -> SingleP {
        let f = |p: glam::DVec3| [p.x as f32, p.y as f32, p.z as f32];
        SingleP { y0: f(y0), u: f(u), v: f(v), axis: f(axis), scale: y0.length() + u.length() + v.length() }
    }

    /// ω · axis, ω · y0, ω · u and ω · v in `f32`, for unit ω, in the AVX2 lanes' order of
    /// operations.
    #[inline(always)]
    pub(super) fn dots(&self, w: [f32; 3]) -> [f32; 4] {
        let dot = |p: [f32; 3]| p[0] * w[0] + p[1] * w[1] + p[2] * w[2];
        [dot(self.axis), dot(self.y0), dot(self.u), dot(self.v)]
    }
}

#[cfg(test)]
mod tests {
    /// Sums lanes; `sum` dispatches, `sum_lanes` is the plain code.
    struct Lanes(Vec<f64>);

    impl Lanes {
        avx2_dispatch! {
            /// The sum of the lanes times `scale`, into `out`.
            fn sum(&self, scale: f64, out: &mut f64) -> usize;
            avx2: sum_avx2, lanes: sum_lanes
        }

        #[inline(always)]
        fn sum_lanes(&self, scale: f64, out: &mut f64) -> usize {
            *out = self.0.iter().map(|x| x * scale).sum();
            self.0.len()
        }
    }

    /// The dispatch passes the arguments through and returns the lanes' value, with and
    /// without AVX2.
    #[test]
    fn dispatch_runs_the_lanes() {
        let lanes = Lanes((0..8).map(f64::from).collect());
        let (mut fast, mut plain) = (0.0, 0.0);
        assert_eq!(lanes.sum(0.5, &mut fast), 8);
        assert_eq!(lanes.sum_lanes(0.5, &mut plain), 8);
        assert_eq!((fast, plain), (14.0, 14.0));
    }
}
