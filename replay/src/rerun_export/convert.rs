//! Conversions between graspcue's types (nalgebra, our messages) and Rerun's, colours, entity path parts.

use super::*;

pub(super) fn v3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

pub(super) fn quat(r: &UnitQuaternion<f64>) -> rerun::components::RotationQuat {
    let q = r.quaternion();
    rerun::components::RotationQuat(rerun::datatypes::Quaternion::from_xyzw([
        q.i as f32, q.j as f32, q.k as f32, q.w as f32,
    ]))
}

pub(super) fn transform_iso(t: &TransformStamped) -> Isometry3<f64> {
    let r = &t.transform.rotation;
    let q = Quaternion::new(r.w, r.x, r.y, r.z);
    let rotation = if q.norm() > 1e-9 {
        UnitQuaternion::from_quaternion(q)
    } else {
        UnitQuaternion::identity()
    };
    let p = &t.transform.translation;
    Isometry3::from_parts(Translation3::new(p.x, p.y, p.z), rotation)
}

pub(super) fn transform3d(iso: &Isometry3<f64>) -> rerun::Transform3D {
    rerun::Transform3D::from_translation(v3(&iso.translation.vector))
        .with_quaternion(quat(&iso.rotation))
}

pub(super) fn rgba(r: f32, g: f32, b: f32, a: f32) -> rerun::Color {
    let c = |x: f32| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    rerun::Color::from_unmultiplied_rgba(c(r), c(g), c(b), c(a))
}

/// Viridis, piecewise linear through five anchors, `x` in 0..1.
pub(super) fn viridis(x: f64) -> rerun::Color {
    const ANCHORS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let x = if x.is_finite() {
        x.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = x * (ANCHORS.len() - 1) as f64;
    let i = (s.floor() as usize).min(ANCHORS.len() - 2);
    let f = s - i as f64;
    let ch = |k: usize| (ANCHORS[i][k] + f * (ANCHORS[i + 1][k] - ANCHORS[i][k])).round() as u8;
    rerun::Color::from_rgb(ch(0), ch(1), ch(2))
}

pub(super) const GREY: (u8, u8, u8) = (150, 150, 150);
pub(super) const DESIRED: (u8, u8, u8) = (46, 204, 64);
pub(super) const UNDESIRED: (u8, u8, u8) = (230, 57, 70);

pub(super) fn finite_or_nan(x: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        f64::NAN
    }
}

/// An entity path part from free text (marker namespaces, object names).
pub(super) fn path_part(s: &str) -> String {
    let cleaned: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if cleaned.is_empty() {
        "_".into()
    } else {
        cleaned
    }
}

/// A namespace such as `obstacle/wall` as entity path parts.
pub(super) fn ns_path(ns: &str) -> String {
    let parts: Vec<String> = ns
        .split('/')
        .filter(|p| !p.is_empty())
        .map(path_part)
        .collect();
    if parts.is_empty() {
        "unnamed".into()
    } else {
        parts.join("/")
    }
}
