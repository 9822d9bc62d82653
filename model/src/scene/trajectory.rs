//! The object's post-grasp trajectory `^r x_c(t)`: SE(3) waypoints joined by minimum-jerk
//! segments. Within a segment the position moves along the straight line and the rotation
//! along the geodesic (slerp), both with the minimum-jerk time law
//! `s(τ) = 10τ³ - 15τ⁴ + 6τ⁵`, so velocity and acceleration are zero at every waypoint.

use super::SceneError;
use nalgebra::{Isometry3, Translation3};

/// A timed pose of the object's CoM frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Waypoint {
    pub time_secs: f64,
    pub world_from_com: Isometry3<f64>,
}

/// A trajectory through waypoints with strictly increasing times.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    waypoints: Vec<Waypoint>,
}

/// One sample of a trajectory.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    pub time_secs: f64,
    pub world_from_com: Isometry3<f64>,
}

/// The minimum-jerk time law on [0, 1].
#[inline]
pub fn min_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

impl Trajectory {
    /// At least two waypoints, times finite and strictly increasing.
    pub fn new(waypoints: Vec<Waypoint>) -> Result<Trajectory, SceneError> {
        let err = |p: String| SceneError::Invalid {
            what: "trajectory".into(),
            problem: p,
        };
        if waypoints.len() < 2 {
            return Err(err(format!(
                "needs at least 2 waypoints, got {}",
                waypoints.len()
            )));
        }
        for (i, w) in waypoints.iter().enumerate() {
            if !w.time_secs.is_finite() {
                return Err(err(format!("waypoint {i}: time is not finite")));
            }
            if i > 0 && w.time_secs <= waypoints[i - 1].time_secs {
                return Err(err(format!(
                    "waypoint {i}: time {} is not after the previous one",
                    w.time_secs
                )));
            }
        }
        Ok(Trajectory { waypoints })
    }

    pub fn waypoints(&self) -> &[Waypoint] {
        &self.waypoints
    }

    pub fn start_secs(&self) -> f64 {
        self.waypoints[0].time_secs
    }

    pub fn end_secs(&self) -> f64 {
        self.waypoints[self.waypoints.len() - 1].time_secs
    }

    /// `^r x_c(t)`, clamped to the first and last waypoints outside the time range.
    pub fn pose_at(&self, time_secs: f64) -> Isometry3<f64> {
        let w = &self.waypoints;
        if time_secs <= w[0].time_secs {
            return w[0].world_from_com;
        }
        let k = w.partition_point(|p| p.time_secs <= time_secs);
        if k >= w.len() {
            return w[w.len() - 1].world_from_com;
        }
        let (a, b) = (&w[k - 1], &w[k]);
        let s = min_jerk((time_secs - a.time_secs) / (b.time_secs - a.time_secs));
        let pa = a.world_from_com.translation.vector;
        let pb = b.world_from_com.translation.vector;
        let rot = a
            .world_from_com
            .rotation
            .try_slerp(&b.world_from_com.rotation, s, 1e-12)
            .unwrap_or(a.world_from_com.rotation);
        Isometry3::from_parts(Translation3::from(pa + (pb - pa) * s), rot)
    }

    /// Samples at `t0, t0 + dt, ...`, always including the final time.
    pub fn sample(&self, dt_secs: f64) -> Result<Vec<Sample>, SceneError> {
        if !(dt_secs.is_finite() && dt_secs > 0.0) {
            return Err(SceneError::Invalid {
                what: "trajectory".into(),
                problem: format!("sampling step {dt_secs} s must be positive"),
            });
        }
        let (t0, t1) = (self.start_secs(), self.end_secs());
        let n = ((t1 - t0) / dt_secs - 1e-9).ceil().max(1.0) as usize;
        Ok((0..=n)
            .map(|i| {
                let t = (t0 + i as f64 * dt_secs).min(t1);
                Sample {
                    time_secs: t,
                    world_from_com: self.pose_at(t),
                }
            })
            .collect())
    }
}
