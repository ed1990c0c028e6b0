//! Helpers shared by the unit tests: [`Lcg`], the one deterministic random generator of
//! the randomised comparisons, and [`placed`], a generated mesh put on the platform.
//! Compiled for `cargo test` only; the integration tests in
//! `tests/` cannot see it.

use glam::DVec3;

use crate::mesh::WireMesh;
use crate::place::{place, PlaceOptions, UpAxis};
use crate::RawMesh;

/// `raw` (+z up, mm) validated and placed on the platform at its own size.
pub(crate) fn placed(raw: RawMesh) -> WireMesh {
    let (m, _) = WireMesh::try_new(raw).expect("a valid generated mesh");
    let opts = PlaceOptions { up: UpAxis::PosZ, extra_rotation: glam::DMat3::IDENTITY, unit_mm: 1.0, height_mm: None };
    place(&m, &opts).expect("a placeable mesh").0
}

/// A 64-bit linear congruential generator (Knuth's MMIX multiplier) whose floats come from
/// the state's high 53 bits: small, deterministic and the same on every platform, so a
/// failing random case can be replayed from its seed.
pub(crate) struct Lcg {
    state: u64,
    increment: u64,
}

impl Lcg {
    /// The multiplier of every test generator.
    const MULTIPLIER: u64 = 6364136223846793005;
    /// The increment unless a test fixes another one (MMIX's).
    const INCREMENT: u64 = 1442695040888963407;

    /// The generator started at `seed`.
    pub(crate) fn new(seed: u64) -> Lcg {
        Lcg { state: seed, increment: Lcg::INCREMENT }
    }

    /// The generator started at `seed` that adds `increment` (odd) each step, for tests
    /// whose cases were drawn from that sequence.
    pub(crate) fn with_increment(seed: u64, increment: u64) -> Lcg {
        debug_assert!(increment % 2 == 1, "an even increment shortens the period");
        Lcg { state: seed, increment }
    }

    /// Advances one step and returns the new state.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_mul(Lcg::MULTIPLIER).wrapping_add(self.increment);
        self.state
    }

    /// Uniform in [0, 1): the top 53 bits of the next state.
    pub(crate) fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [`lo`, `hi`).
    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// True with probability `p`.
    pub(crate) fn chance(&mut self, p: f64) -> bool {
        self.uniform() < p
    }

    /// A random unit vector: points of the cube [−1, 1]³ drawn until one lies in the
    /// shell 0.1 < |v| ≤ 1 (uniform directions), then normalised.
    pub(crate) fn direction(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0));
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sequence the tests' fixed cases were drawn from: the first states from seed 1.
    #[test]
    fn the_sequence_is_the_mmix_lcg() {
        let mut g = Lcg::new(1);
        let first = 6364136223846793005u64.wrapping_add(1442695040888963407);
        assert_eq!(g.next_u64(), first);
        assert_eq!(g.next_u64(), first.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407));
        let mut h = Lcg::with_increment(5, 1);
        assert_eq!(h.next_u64(), 5u64.wrapping_mul(6364136223846793005) + 1);
    }

    #[test]
    fn floats_stay_in_their_ranges_and_directions_are_unit() {
        let mut g = Lcg::new(9);
        for _ in 0..1000 {
            let u = g.uniform();
            assert!((0.0..1.0).contains(&u));
            let r = g.range(-3.0, 5.0);
            assert!((-3.0..5.0).contains(&r));
            assert!((g.direction().length() - 1.0).abs() < 1e-12);
        }
    }
}
