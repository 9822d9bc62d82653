//! A simulated, calibrated pinhole depth camera that ray-casts the scene (SPEC.md "Camera").
//!
//! Optical frame convention (`world_from_camera`): `+z` forward along the optical axis, `+x`
//! right in the image, `+y` down. Pixel `(u, v)` (column, row; integers are pixel centres, the
//! OpenCV convention) sees along the ray `((u − cx)/fx, (v − cy)/fy, 1)` in the camera frame.
//!
//! Each pixel's ray is cast against every [`SceneShape`] (parry3d, `cast_ray_and_get_normal`)
//! and the optional table half-space `z ≤ table_z`; the nearest hit within the depth range
//! becomes a point with the surface unit normal (flipped, if needed, to face the camera) and
//! the label of what it hit. Depth noise is Gaussian along the optical axis (the depth `z_c`
//! of the hit is perturbed; the point moves along its pixel ray; the normal is the true
//! surface normal), drawn from the caller's RNG in pixel order, so a seed fixes the cloud.

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::SharedShape;

use crate::locomo::cloud::{voxel_downsample, Label, PointCloud};

/// Pinhole intrinsics in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
}

impl Intrinsics {
    /// Square pixels, principal point at the image centre, horizontal field of view `hfov_rad`.
    pub fn from_fov(width: u32, height: u32, hfov_rad: f64) -> Self {
        let fx = 0.5 * width as f64 / (0.5 * hfov_rad).tan();
        Intrinsics {
            fx,
            fy: fx,
            cx: 0.5 * (width as f64 - 1.0),
            cy: 0.5 * (height as f64 - 1.0),
            width,
            height,
        }
    }
}

/// A depth camera: intrinsics, pose, depth range, noise and post-processing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthCamera {
    pub intrinsics: Intrinsics,
    /// Pose of the optical frame in the world.
    pub world_from_camera: Isometry3<f64>,
    /// Valid depth (optical-axis distance) range, metres.
    pub min_depth_m: f64,
    pub max_depth_m: f64,
    /// Standard deviation of the Gaussian depth noise; 0 for exact points.
    pub noise_sigma_m: f64,
    /// Voxel downsampling of this view's cloud (see [`voxel_downsample`]); `None` keeps every
    /// pixel's point.
    pub voxel_size_m: Option<f64>,
    /// Keep the points on the table plane. When false they are dropped, together with any
    /// point less than `table_crop_m` above the table.
    pub keep_table: bool,
    pub table_crop_m: f64,
}

impl DepthCamera {
    /// A camera with no noise, no downsampling, table dropped, depth range 0.1–3 m.
    pub fn new(intrinsics: Intrinsics, world_from_camera: Isometry3<f64>) -> Self {
        DepthCamera {
            intrinsics,
            world_from_camera,
            min_depth_m: 0.1,
            max_depth_m: 3.0,
            noise_sigma_m: 0.0,
            voxel_size_m: None,
            keep_table: false,
            table_crop_m: 0.0,
        }
    }
}

/// A shape of the scene, posed in the world. `object_id: Some(id)` for graspable objects
/// (points get [`Label::Object`]), `None` for obstacles ([`Label::Obstacle`]).
#[derive(Clone)]
pub struct SceneShape {
    pub object_id: Option<usize>,
    pub world_from_shape: Isometry3<f64>,
    pub shape: SharedShape,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    #[error("invalid camera: {0}")]
    InvalidCamera(&'static str),
    #[error("table_z must be finite")]
    InvalidTable,
}

fn check(camera: &DepthCamera) -> Result<(), CameraError> {
    let k = &camera.intrinsics;
    let pos = |v: f64| v.is_finite() && v > 0.0;
    if !(pos(k.fx) && pos(k.fy) && k.cx.is_finite() && k.cy.is_finite()) {
        return Err(CameraError::InvalidCamera(
            "fx, fy must be > 0 and cx, cy finite",
        ));
    }
    if k.width == 0 || k.height == 0 {
        return Err(CameraError::InvalidCamera("image must be at least 1 × 1"));
    }
    if !(camera.min_depth_m.is_finite()
        && camera.min_depth_m >= 0.0
        && camera.max_depth_m.is_finite()
        && camera.max_depth_m > camera.min_depth_m)
    {
        return Err(CameraError::InvalidCamera(
            "need 0 <= min_depth < max_depth, finite",
        ));
    }
    if !(camera.noise_sigma_m.is_finite() && camera.noise_sigma_m >= 0.0) {
        return Err(CameraError::InvalidCamera("noise_sigma_m must be >= 0"));
    }
    if let Some(v) = camera.voxel_size_m {
        if !pos(v) {
            return Err(CameraError::InvalidCamera("voxel_size_m must be > 0"));
        }
    }
    if !camera.table_crop_m.is_finite() {
        return Err(CameraError::InvalidCamera("table_crop_m must be finite"));
    }
    let t = &camera.world_from_camera;
    if !(t.translation.vector.iter().all(|v| v.is_finite())
        && t.rotation.coords.iter().all(|v| v.is_finite()))
    {
        return Err(CameraError::InvalidCamera("pose must be finite"));
    }
    Ok(())
}

/// A standard normal sample by Box–Muller from two uniform draws.
fn standard_normal<R: rand::Rng + ?Sized>(rng: &mut R) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The pixel coordinates `(u, v)` of a world point, or `None` when it is behind the camera
/// (`z_c ≤ 0`). The result may lie outside the image.
pub fn project(camera: &DepthCamera, world_point: &Point3<f64>) -> Option<(f64, f64)> {
    let p = camera
        .world_from_camera
        .inverse_transform_point(world_point);
    if p.z.is_nan() || p.z <= 0.0 {
        return None;
    }
    let k = &camera.intrinsics;
    Some((k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy))
}

/// A camera pose looking from `eye` at `target`, with the image "up" (`-y` of the optical
/// frame) as close to `up` as possible. `None` when `eye == target` or the view direction is
/// parallel to `up`.
pub fn look_at(
    eye: &Point3<f64>,
    target: &Point3<f64>,
    up: &Vector3<f64>,
) -> Option<Isometry3<f64>> {
    let z = (target - eye).try_normalize(1e-12)?;
    let x = z.cross(up).try_normalize(1e-9)?; // right = forward × up
    let y = z.cross(&x); // down
    let rot =
        nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, y, z]));
    Some(Isometry3::from_parts(
        nalgebra::Translation3::from(eye.coords),
        nalgebra::UnitQuaternion::from_rotation_matrix(&rot),
    ))
}

/// Renders one view into a cloud in the world frame (see the module documentation).
///
/// Points come in pixel order (row-major) unless the camera downsamples, in which case they
/// come in voxel order. `table_z`: the table top, a half-space `z ≤ table_z` that hides what is
/// below it; `None` for no table.
pub fn capture<R: rand::Rng + ?Sized>(
    camera: &DepthCamera,
    shapes: &[SceneShape],
    table_z: Option<f64>,
    rng: &mut R,
) -> Result<PointCloud, CameraError> {
    check(camera)?;
    if let Some(z) = table_z {
        if !z.is_finite() {
            return Err(CameraError::InvalidTable);
        }
    }
    let k = camera.intrinsics;
    let pose = camera.world_from_camera;
    let origin = Point3::from(pose.translation.vector);
    // Skip shapes whose bounding box the camera could never see within range.
    let aabbs: Vec<_> = shapes
        .iter()
        .map(|s| s.shape.compute_aabb(&s.world_from_shape))
        .collect();
    let mut cloud = PointCloud::new();
    for v in 0..k.height {
        for u in 0..k.width {
            let dir_c = Vector3::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
            // Parametrise by camera depth: ray.point_at(t) has z_c = t.
            let dir_w = pose.rotation * dir_c;
            let ray = Ray::new(origin, dir_w);
            let max_t = camera.max_depth_m;
            let mut best: Option<(f64, Vector3<f64>, Label)> = None;
            for (s, aabb) in shapes.iter().zip(&aabbs) {
                let limit = best.as_ref().map_or(max_t, |b| b.0);
                if aabb.cast_local_ray(&ray, limit, true).is_none() {
                    continue;
                }
                if let Some(hit) =
                    s.shape
                        .cast_ray_and_get_normal(&s.world_from_shape, &ray, limit, true)
                {
                    let t = hit.time_of_impact;
                    if t > 0.0 && best.as_ref().is_none_or(|b| t < b.0) {
                        let label = match s.object_id {
                            Some(id) => Label::Object(id),
                            None => Label::Obstacle,
                        };
                        best = Some((t, hit.normal, label));
                    }
                }
            }
            if let Some(tz) = table_z {
                if origin.z > tz && dir_w.z < 0.0 {
                    let t = (tz - origin.z) / dir_w.z;
                    if t > 0.0 && best.as_ref().is_none_or(|b| t < b.0) && t <= max_t {
                        best = Some((t, Vector3::z(), Label::Table));
                    }
                }
            }
            let Some((t, normal, label)) = best else {
                continue;
            };
            let depth = if camera.noise_sigma_m > 0.0 {
                t + camera.noise_sigma_m * standard_normal(rng)
            } else {
                t
            };
            if depth < camera.min_depth_m || depth > camera.max_depth_m {
                continue;
            }
            let point = origin + dir_w * depth;
            let nn = normal.norm();
            if nn.is_nan() || nn <= 0.0 || !point.coords.iter().all(|c| c.is_finite()) {
                continue;
            }
            let mut n = normal / nn;
            if n.dot(&(origin - point)) < 0.0 {
                n = -n;
            }
            cloud.push(point, n, label);
        }
    }
    if let (false, Some(tz)) = (camera.keep_table, table_z) {
        let crop = camera.table_crop_m;
        cloud.retain(|p, l| l != Label::Table && p.z > tz + crop);
    }
    if let Some(v) = camera.voxel_size_m {
        cloud = voxel_downsample(&cloud, v);
    }
    Ok(cloud)
}

/// Renders several views and merges them into one cloud (views in order, each view's points
/// as [`capture`] gives them), then downsamples the merged cloud when `merge_voxel_m` is set
/// (overlapping views otherwise double the density where they overlap).
pub fn capture_views<R: rand::Rng + ?Sized>(
    cameras: &[DepthCamera],
    shapes: &[SceneShape],
    table_z: Option<f64>,
    merge_voxel_m: Option<f64>,
    rng: &mut R,
) -> Result<PointCloud, CameraError> {
    if let Some(v) = merge_voxel_m {
        if !(v.is_finite() && v > 0.0) {
            return Err(CameraError::InvalidCamera("merge_voxel_m must be > 0"));
        }
    }
    let mut all = PointCloud::new();
    for cam in cameras {
        let view = capture(cam, shapes, table_z, rng)?;
        all.extend_from(&view);
    }
    Ok(match merge_voxel_m {
        Some(v) => voxel_downsample(&all, v),
        None => all,
    })
}
