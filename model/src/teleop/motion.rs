//! Minimum-jerk submovements in SE(3) (Flash & Hogan 1985): the position moves along the
//! straight line and the rotation along the geodesic, both with `s(τ) = 10τ³ - 15τ⁴ + 6τ⁵`,
//! so velocity and acceleration start and end at zero.

use super::Vector6;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// `s(τ)`, `ds/dτ`, `d²s/dτ²` of the minimum-jerk law, τ clamped to [0, 1].
#[inline]
pub fn min_jerk_derivatives(tau: f64) -> (f64, f64, f64) {
    if tau <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    if tau >= 1.0 {
        return (1.0, 0.0, 0.0);
    }
    let t = tau;
    let t2 = t * t;
    (
        t2 * t * (10.0 + t * (-15.0 + 6.0 * t)),
        t2 * (30.0 + t * (-60.0 + 30.0 * t)),
        t * (60.0 + t * (-180.0 + 120.0 * t)),
    )
}

/// A pose, velocity and acceleration of a reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseReference {
    pub world_from_ref: Isometry3<f64>,
    /// Linear (m/s) then angular (rad/s, world frame).
    pub velocity: Vector6,
    /// Linear (m/s²) then angular (rad/s²).
    pub acceleration: Vector6,
}

impl PoseReference {
    /// At rest at `pose`.
    pub fn at_rest(pose: Isometry3<f64>) -> Self {
        PoseReference {
            world_from_ref: pose,
            velocity: Vector6::zeros(),
            acceleration: Vector6::zeros(),
        }
    }
}

/// One submovement from `start` to `end` over `[start_secs, start_secs + duration_secs]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Submovement {
    pub start: Isometry3<f64>,
    pub end: Isometry3<f64>,
    pub start_secs: f64,
    pub duration_secs: f64,
    /// Rotation vector of `end.rotation · start.rotation⁻¹` (world frame).
    rotation_vector: Vector3<f64>,
}

impl Submovement {
    pub fn new(
        start: Isometry3<f64>,
        end: Isometry3<f64>,
        start_secs: f64,
        duration_secs: f64,
    ) -> Self {
        let rotation_vector = (end.rotation * start.rotation.inverse()).scaled_axis();
        Submovement {
            start,
            end,
            start_secs,
            duration_secs: duration_secs.max(1e-3),
            rotation_vector,
        }
    }

    pub fn end_secs(&self) -> f64 {
        self.start_secs + self.duration_secs
    }

    /// The reference at `time_secs` (held at the ends outside the interval).
    pub fn at(&self, time_secs: f64) -> PoseReference {
        let tau = (time_secs - self.start_secs) / self.duration_secs;
        let (s, ds, dds) = min_jerk_derivatives(tau);
        let dp = self.end.translation.vector - self.start.translation.vector;
        let position = self.start.translation.vector + dp * s;
        let rotation =
            UnitQuaternion::from_scaled_axis(self.rotation_vector * s) * self.start.rotation;
        let t = self.duration_secs;
        let w = self.rotation_vector;
        let v = dp * (ds / t);
        let a = dp * (dds / (t * t));
        PoseReference {
            world_from_ref: Isometry3::from_parts(Translation3::from(position), rotation),
            velocity: Vector6::new(v.x, v.y, v.z, w.x * ds / t, w.y * ds / t, w.z * ds / t),
            acceleration: Vector6::new(
                a.x,
                a.y,
                a.z,
                w.x * dds / (t * t),
                w.y * dds / (t * t),
                w.z * dds / (t * t),
            ),
        }
    }
}

/// Fitts' law (Shannon form, MacKenzie 1992): `MT = a + b log2(D / W + 1)`.
pub fn fitts_duration_secs(a_secs: f64, b_secs_per_bit: f64, distance_m: f64, width_m: f64) -> f64 {
    a_secs + b_secs_per_bit * (distance_m.max(0.0) / width_m.max(1e-6) + 1.0).log2()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        for k in 1..20 {
            let t = k as f64 / 20.0;
            let h = 1e-6;
            let (s0, ds, dds) = min_jerk_derivatives(t);
            let (sp, dsp, _) = min_jerk_derivatives(t + h);
            let (sm, dsm, _) = min_jerk_derivatives(t - h);
            assert!(((sp - sm) / (2.0 * h) - ds).abs() < 1e-6);
            assert!(((dsp - dsm) / (2.0 * h) - dds).abs() < 1e-5);
            assert!((s0 - crate::scene::trajectory::min_jerk(t)).abs() < 1e-15);
        }
    }

    #[test]
    fn submovement_velocity_is_the_derivative_of_the_pose() {
        let a = Isometry3::new(Vector3::new(0.3, 0.0, 0.5), Vector3::new(3.0, 0.0, 0.0));
        let b = Isometry3::new(Vector3::new(0.6, -0.2, 0.1), Vector3::new(2.8, 0.3, 0.5));
        let m = Submovement::new(a, b, 1.0, 0.8);
        assert!(
            (m.at(0.5).world_from_ref.translation.vector - a.translation.vector).norm() < 1e-15
        );
        assert!(
            (m.at(2.0).world_from_ref.translation.vector - b.translation.vector).norm() < 1e-12
        );
        assert!(m.at(2.0).world_from_ref.rotation.angle_to(&b.rotation) < 1e-9);
        let h = 1e-6;
        for k in 1..10 {
            let t = 1.0 + 0.8 * k as f64 / 10.0;
            let (p, pp, pm) = (m.at(t), m.at(t + h), m.at(t - h));
            let v = (pp.world_from_ref.translation.vector - pm.world_from_ref.translation.vector)
                / (2.0 * h);
            let w = (pp.world_from_ref.rotation * pm.world_from_ref.rotation.inverse())
                .scaled_axis()
                / (2.0 * h);
            assert!((v - p.velocity.fixed_rows::<3>(0)).norm() < 1e-6);
            assert!((w - p.velocity.fixed_rows::<3>(3)).norm() < 1e-6);
            let acc = (pp.velocity - pm.velocity) / (2.0 * h);
            assert!((acc - p.acceleration).norm() < 1e-4);
        }
    }

    #[test]
    fn fitts_grows_with_difficulty() {
        let t1 = fitts_duration_secs(0.2, 0.2, 0.1, 0.02);
        let t2 = fitts_duration_secs(0.2, 0.2, 0.4, 0.02);
        // log2(6) and log2(21) bits.
        assert!((t1 - (0.2 + 0.2 * 6f64.log2())).abs() < 1e-12);
        assert!((t2 - (0.2 + 0.2 * 21f64.log2())).abs() < 1e-12);
    }
}
