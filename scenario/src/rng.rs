//! The run's one RNG, by named stream.
//!
//! A run has one seed (the scenario's `seed`, or the study's per-trial seed). Each consumer
//! draws from its own ChaCha8 stream of that seed, so adding draws to one never shifts another:
//! the cameras' depth noise ([`Stream::Plan`], everything [`crate::plan::plan_grasps`] draws),
//! the operator's motor noise and reaction times in a trial ([`Stream::Trial`]), and the Latin
//! hypercube of a sweep ([`Stream::Sweep`], from the study's first seed).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A named stream of the run's seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stream {
    /// The grasp plan: camera noise (stream 0, ChaCha's default stream).
    Plan,
    /// One trial's operator (stream 1).
    Trial,
    /// A sweep's Latin hypercube (stream `0x5357_4545_50`, "SWEEP").
    Sweep,
}

impl Stream {
    /// The ChaCha stream number.
    pub const fn number(self) -> u64 {
        match self {
            Stream::Plan => 0,
            Stream::Trial => 1,
            Stream::Sweep => 0x5357_4545_50,
        }
    }
}

/// The RNG of `stream` for `seed`.
pub fn rng(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream.number());
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn the_plan_stream_is_chachas_default_and_streams_differ() {
        // Stream 0 is what `seed_from_u64` alone gives: logs recorded before the streams were
        // named draw the same camera noise.
        let mut plain = ChaCha8Rng::seed_from_u64(7);
        let mut plan = rng(7, Stream::Plan);
        let a: Vec<u64> = (0..4).map(|_| plain.random()).collect();
        let b: Vec<u64> = (0..4).map(|_| plan.random()).collect();
        assert_eq!(a, b);
        let mut firsts: Vec<u64> = [Stream::Plan, Stream::Trial, Stream::Sweep]
            .iter()
            .map(|s| rng(7, *s).random())
            .collect();
        firsts.sort_unstable();
        firsts.dedup();
        assert_eq!(firsts.len(), 3);
    }
}
