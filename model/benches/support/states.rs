//! The 1,000 seeded random states shared by the Pinocchio agreement test (`tests/pinocchio.rs`,
//! which includes this file), the criterion benches (`model/benches/panda.rs`) and the C++
//! benchmark (`bench/pinocchio/states.cpp`, the same generator line by line; the Python side of
//! the agreement test regenerates them too and checks they are the inputs it was given).
//!
//! Generator: splitmix64 from `STATES_SEED`, `u = (x >> 11) · 2⁻⁵³` in [0, 1); per state, in
//! order, 7 values each of `q = q_min + u (q_max - q_min)`, `qd = (2u - 1) dq_max`,
//! `qdd = (2u - 1) ddq_max`, `tau = (2u - 1) tau_max` (the Panda's limits of panda.md).

/// Seed of the shared states.
pub const STATES_SEED: u64 = 13;
/// Number of shared states.
pub const STATES_COUNT: usize = 1000;

/// One state: joint positions, velocities, accelerations and torques.
#[derive(Clone, Copy, Debug)]
pub struct State {
    pub q: [f64; 7],
    pub qd: [f64; 7],
    pub qdd: [f64; 7],
    pub tau: [f64; 7],
}

struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// The Panda's limits (panda.md), the same as `Model::panda_with_hand()`'s (the agreement test
/// checks it).
pub const Q_MIN: [f64; 7] = [
    -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
];
pub const Q_MAX: [f64; 7] = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973];
pub const DQ_MAX: [f64; 7] = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61];
pub const DDQ_MAX: [f64; 7] = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0];
pub const TAU_MAX: [f64; 7] = [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0];

/// The shared states (`STATES_COUNT` of them from `STATES_SEED`).
pub fn states() -> Vec<State> {
    let mut rng = SplitMix64(STATES_SEED);
    (0..STATES_COUNT)
        .map(|_| {
            let mut s = State {
                q: [0.0; 7],
                qd: [0.0; 7],
                qdd: [0.0; 7],
                tau: [0.0; 7],
            };
            for j in 0..7 {
                s.q[j] = Q_MIN[j] + rng.unit() * (Q_MAX[j] - Q_MIN[j]);
            }
            for j in 0..7 {
                s.qd[j] = (2.0 * rng.unit() - 1.0) * DQ_MAX[j];
            }
            for j in 0..7 {
                s.qdd[j] = (2.0 * rng.unit() - 1.0) * DDQ_MAX[j];
            }
            for j in 0..7 {
                s.tau[j] = (2.0 * rng.unit() - 1.0) * TAU_MAX[j];
            }
            s
        })
        .collect()
}
