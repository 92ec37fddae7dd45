//! The engine's random numbers: which generator, how a scene's seed becomes its streams,
//! and the distributions drawn from them. Dimensionless.
//!
//! - **Generator**: xoshiro256++ (D. Blackman and S. Vigna, "Scrambled linear pseudorandom
//!   number generators", ACM Trans. Math. Softw. 47, 36 (2021)), as
//!   [`rand_xoshiro::Xoshiro256PlusPlus`] ([`SimRng`]). Its whole state is four `u64`
//!   words, serialised with serde (`{"s": [..]}`), so a checkpoint stores it exactly and a
//!   resumed run draws the very same numbers.
//! - **Seeding**: the scene's `seed` through SplitMix64
//!   ([`rand::SeedableRng::seed_from_u64`]), the seeding the generator's authors recommend.
//! - **Streams** ([`Stream`]): one per purpose, each [`Xoshiro256PlusPlus::jump`]ed
//!   (`2^128` draws) further along the seed's sequence than the one before. Streams never
//!   overlap, and how many numbers one stream draws never changes another: the kicks of a
//!   driven run are the same whether its disks were placed on a lattice or at random. The
//!   thermostat (velocity rescaling during equilibration) draws no random numbers, so it
//!   has no stream.
//! - **Distributions**: [`rand_distr`] ([`rand_distr::StandardNormal`] by the ziggurat
//!   method, [`rand_distr::Uniform`], [`rand_distr::StandardUniform`]), never by hand.
//!
//! Which crate versions keep the same streams (their value-stability policies, and the
//! pins in `Cargo.lock`) is in `docs/sim-engine.md`; the engine's code digest
//! ([`crate::version::ENGINE_CODE`]) covers those pins, so a checkpoint is never resumed by
//! a build that would draw other numbers.

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal, StandardUniform};
pub use rand_xoshiro::Xoshiro256PlusPlus;

/// The engine's generator.
pub type SimRng = Xoshiro256PlusPlus;

/// What a stream of a scene's seed is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// The initial state: random placement, Maxwellian velocities and spins, kick phases.
    Initial = 0,
    /// The white-noise kicks of a driven run.
    Kicks = 1,
}

/// The generator of `stream` for a scene's `seed`.
pub fn stream(seed: u64, stream: Stream) -> SimRng {
    let mut rng = SimRng::seed_from_u64(seed);
    for _ in 0..stream as u32 {
        rng.jump();
    }
    rng
}

/// Draws for tests, benchmarks and synthetic data (the engine samples its distributions
/// directly): for any generator of the rand family.
pub trait Draws: Rng {
    /// Uniform deviate in `[0, 1)` with 53 random bits ([`StandardUniform`]).
    #[inline]
    fn uniform(&mut self) -> f64 {
        StandardUniform.sample(self)
    }

    /// Two independent standard normal deviates ([`StandardNormal`], ziggurat).
    #[inline]
    fn normal_pair(&mut self) -> (f64, f64) {
        let a = StandardNormal.sample(self);
        (a, StandardNormal.sample(self))
    }
}

impl<R: Rng + ?Sized> Draws for R {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_of_normal_pairs() {
        let mut rng = SimRng::seed_from_u64(7);
        let n = 200_000;
        let (mut s1, mut s2, mut s4) = (0.0, 0.0, 0.0);
        for _ in 0..n / 2 {
            let (a, b) = rng.normal_pair();
            for v in [a, b] {
                s1 += v;
                s2 += v * v;
                s4 += v * v * v * v;
            }
        }
        let nf = n as f64;
        let mean = s1 / nf;
        let var = s2 / nf;
        let kurt = (s4 / nf) / (var * var);
        // Standard errors: mean 1/sqrt(n) = 0.0022, var sqrt(2/n) = 0.0032, kurtosis sqrt(24/n) = 0.011.
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.015, "var {var}");
        assert!((kurt - 3.0).abs() < 0.05, "kurtosis {kurt}");
    }

    /// The generator and its seeding are the published ones: the first outputs for seed 1
    /// are those of the reference `splitmix64.c` feeding `xoshiro256plusplus.c` (the
    /// values the engine's earlier own implementation of the same algorithms gave).
    #[test]
    fn initial_stream_is_reference_xoshiro256pp_seeded_by_splitmix64() {
        let mut rng = stream(1, Stream::Initial);
        let got: Vec<u64> = (0..4).map(|_| rng.next_u64()).collect();
        assert_eq!(
            got,
            [
                0xcfc5_d07f_6f03_c29b,
                0xbf42_4132_963f_e08d,
                0x19a3_7d57_57aa_f520,
                0xbf08_119f_05cd_56d6,
            ]
        );
    }

    /// Each stream starts where the one before it would be after `2^128` draws, so none
    /// overlaps another; distinct seeds give distinct streams; the same seed repeats.
    #[test]
    fn streams_are_jumps_apart_and_repeat() {
        let mut jumped = stream(9, Stream::Initial);
        jumped.jump();
        assert_eq!(stream(9, Stream::Kicks), jumped);
        assert_ne!(stream(9, Stream::Kicks), stream(9, Stream::Initial));
        assert_ne!(stream(9, Stream::Kicks), stream(10, Stream::Kicks));
        let mut a = stream(9, Stream::Kicks);
        let mut b = stream(9, Stream::Kicks);
        assert!((0..100).all(|_| a.next_u64() == b.next_u64()));
    }

    /// The two streams of one seed are uncorrelated: the sample correlation of their
    /// first 10^5 normal deviates is within 4 standard errors (`1/sqrt(n)`) of zero, for
    /// several seeds.
    #[test]
    fn streams_of_one_seed_are_uncorrelated() {
        let n = 100_000;
        for seed in [0u64, 1, 42, u64::MAX] {
            let mut a = stream(seed, Stream::Initial);
            let mut b = stream(seed, Stream::Kicks);
            let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
            for _ in 0..n {
                let (x, y): (f64, f64) = (a.normal_pair().0, b.normal_pair().0);
                sab += x * y;
                saa += x * x;
                sbb += y * y;
            }
            let r = sab / (saa * sbb).sqrt();
            assert!(r.abs() < 4.0 / (n as f64).sqrt(), "seed {seed}: r = {r}");
        }
    }

    #[test]
    fn state_round_trips_through_json_exactly() {
        let mut rng = stream(3, Stream::Kicks);
        rng.normal_pair();
        let text = serde_json::to_string(&rng).unwrap();
        assert!(text.starts_with("{\"s\":["), "{text}");
        let mut back: SimRng = serde_json::from_str(&text).unwrap();
        assert_eq!(back, rng);
        assert!((0..100).all(|_| back.next_u64() == rng.next_u64()));
    }
}
