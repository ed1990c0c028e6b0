//! The one AVX2 dispatch of the lane kernels (`FarHead::mark_hits`,
//! `NearCone::mark_hits`, `ProbeLanes::classify`): the same Rust code, compiled once with
//! AVX2 enabled and once without, chosen at run time by the CPU's feature flags. Holds no
//! intrinsics: the lanes are plain loops the compiler vectorises, without fused
//! multiply-add, so both builds give bit-identical results.

/// Runs `lanes` compiled with AVX2 enabled where the CPU has it, and as ordinary code
/// elsewhere (other CPUs, other architectures).
///
/// The AVX2 code is generated only if `lanes` is inlined into the `#[target_feature]`
/// function below: mark the closure `#[inline(always)]`, and the lane method it calls as
/// well, e.g. `with_avx2(#[inline(always)] move || self.mark_hits_lanes(cap, bits))`.
#[inline(always)]
pub(super) fn with_avx2<R>(lanes: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { run_avx2(lanes) };
        }
    }
    lanes()
}

/// `lanes` with AVX2 enabled.
///
/// # Safety
///
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<R>(lanes: impl FnOnce() -> R) -> R {
    lanes()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both paths run the closure exactly once and pass its value through.
    #[test]
    fn runs_the_closure_once_and_returns_its_value() {
        let mut calls = 0;
        let got = with_avx2(
            #[inline(always)]
            || {
                calls += 1;
                (0..8u32).map(|k| k as f64 * 0.5).sum::<f64>()
            },
        );
        assert_eq!((got, calls), (14.0, 1));
    }
}
