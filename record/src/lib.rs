//! graspcue record: the world in motion.
//!
//! This crate will hold the simulated RGB-D camera driver loop, the operator model (seeded,
//! stochastic: intuitive first target, minimum-jerk reaching with Fitts'-law timing, hand
//! impedance, reaction delay, motor noise, re-targeting), the master devices (second Panda,
//! 6-DoF impedance device), the trial loop at 1 kHz sim time, and the study runner
//! (tasks × policies × repetitions). It writes MCAP through `graspcue-log`.
//!
//! Invariant: sim time is the only clock; one seeded RNG is passed explicitly.
