//! Rigid transforms.
//!
//! [`Transform`] is the rotation-matrix form used inside the kinematics and dynamics recursions
//! (composition is 27 multiply-adds, no normalisation). Poses that leave a module are
//! `nalgebra::Isometry3<f64>`; [`Transform::to_isometry`] and [`Transform::from_isometry`]
//! convert at the boundary.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// A rigid transform `a_from_b`: `p_a = rotation · p_b + translation`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    pub const IDENTITY: Transform = Transform {
        rotation: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        translation: Vector3::new(0.0, 0.0, 0.0),
    };

    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    pub fn from_translation(translation: Vector3<f64>) -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation,
        }
    }

    pub fn rot_z(angle_rad: f64) -> Self {
        Self {
            rotation: rot_z(angle_rad),
            translation: Vector3::zeros(),
        }
    }

    /// `self · other` (`a_from_b · b_from_c = a_from_c`).
    #[inline]
    pub fn compose(&self, other: &Transform) -> Transform {
        Transform {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    #[inline]
    pub fn inverse(&self) -> Transform {
        let rt = self.rotation.transpose();
        Transform {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    #[inline]
    pub fn transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }

    pub fn to_isometry(&self) -> Isometry3<f64> {
        let rot =
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(self.rotation));
        Isometry3::from_parts(Translation3::from(self.translation), rot)
    }

    pub fn from_isometry(iso: &Isometry3<f64>) -> Transform {
        Transform {
            rotation: *iso.rotation.to_rotation_matrix().matrix(),
            translation: iso.translation.vector,
        }
    }
}

#[inline]
pub fn rot_x(angle_rad: f64) -> Matrix3<f64> {
    let (s, c) = angle_rad.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

#[inline]
pub fn rot_z(angle_rad: f64) -> Matrix3<f64> {
    let (s, c) = angle_rad.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// The skew-symmetric matrix `[v]×` with `[v]× w = v × w`.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The rotation vector (axis · angle, radians) of a rotation matrix: the SO(3) log map.
/// Accurate near 0 and near pi.
pub fn rotation_log(r: &Matrix3<f64>) -> Vector3<f64> {
    // v = vee(R - Rᵀ) / 2 = sin(θ) · axis; cos(θ) = (tr R - 1) / 2. atan2 keeps full precision
    // for small angles, where acos would lose half the digits.
    let v = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let cos = (r.trace() - 1.0) * 0.5;
    let sin = v.norm();
    if cos > -0.9 {
        let angle = sin.atan2(cos);
        if sin < 1e-300 {
            return v;
        }
        v * (angle / sin)
    } else {
        // Near pi the skew part vanishes; take the axis from the symmetric part.
        Rotation3::from_matrix_unchecked(*r).scaled_axis()
    }
}

/// The orientation error `log(target · current^T)` as a world-frame rotation vector, the
/// quantity damped least squares drives to zero.
pub fn orientation_error(target: &Matrix3<f64>, current: &Matrix3<f64>) -> Vector3<f64> {
    rotation_log(&(target * current.transpose()))
}

/// Geodesic angle between two rotations, radians.
pub fn rotation_distance(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    orientation_error(a, b).norm()
}
