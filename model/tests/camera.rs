//! Camera tests: ray-cast points lie on the shapes, normals face the camera, pixels project
//! back into the image, table crop, labels, view merging, noise and determinism.

use graspcue_model::camera::{
    capture, capture_views, look_at, project, CameraError, DepthCamera, Intrinsics, SceneShape,
};
use graspcue_model::locomo::{voxel_downsample, Label};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::shape::SharedShape;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const HALF: [f64; 3] = [0.05, 0.08, 0.03];

fn box_pose() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.1, -0.05, 0.03),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.4),
    )
}

fn scene() -> Vec<SceneShape> {
    vec![SceneShape {
        object_id: Some(4),
        world_from_shape: box_pose(),
        shape: SharedShape::cuboid(HALF[0], HALF[1], HALF[2]),
    }]
}

fn camera_at(eye: Point3<f64>, target: Point3<f64>) -> DepthCamera {
    let pose = look_at(&eye, &target, &Vector3::z()).unwrap();
    DepthCamera::new(Intrinsics::from_fov(160, 120, 1.0), pose)
}

fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

#[test]
fn ray_cast_box_points_lie_on_faces_and_face_the_camera() {
    let target = Point3::new(0.1, -0.05, 0.03);
    let cam = camera_at(Point3::new(0.5, 0.3, 0.5), target);
    let cloud = capture(&cam, &scene(), None, &mut rng(0)).unwrap();
    assert!(cloud.len() > 500, "{} points", cloud.len());
    let eye = Point3::from(cam.world_from_camera.translation.vector);
    let k = cam.intrinsics;
    let pose = box_pose();
    for ((p, n), l) in cloud.points.iter().zip(&cloud.normals).zip(&cloud.labels) {
        assert_eq!(*l, Label::Object(4));
        // On the surface: inside the box (with tolerance) and on at least one face plane.
        let local = pose.inverse_transform_point(p);
        let gaps: Vec<f64> = (0..3).map(|a| HALF[a] - local[a].abs()).collect();
        assert!(gaps.iter().all(|&g| g > -1e-9), "outside: {local:?}");
        let face = (0..3)
            .min_by(|&a, &b| gaps[a].abs().total_cmp(&gaps[b].abs()))
            .unwrap();
        assert!(gaps[face].abs() < 1e-9, "not on a face: {local:?}");
        // Unit normal, along the face's axis, toward the camera.
        assert!((n.norm() - 1.0).abs() < 1e-9);
        let mut axis = Vector3::zeros();
        axis[face] = local[face].signum();
        let world_axis = pose.rotation * axis;
        assert!(
            (n - world_axis).norm() < 1e-9,
            "normal {n:?} vs face {world_axis:?}"
        );
        assert!(n.dot(&(eye - p)) > 0.0);
        // Projects back onto a pixel centre inside the image.
        let (u, v) = project(&cam, p).unwrap();
        assert!(u > -0.5 && u < k.width as f64 - 0.5 && v > -0.5 && v < k.height as f64 - 0.5);
        assert!((u - u.round()).abs() < 1e-6 && (v - v.round()).abs() < 1e-6);
    }
    // The camera sits on the +x, +y, +z side of the box: the top face is seen.
    assert!(cloud
        .points
        .iter()
        .any(|p| (pose.inverse_transform_point(p).z - HALF[2]).abs() < 1e-9));
}

#[test]
fn table_is_kept_or_cropped() {
    let target = Point3::new(0.1, -0.05, 0.03);
    let mut cam = camera_at(Point3::new(0.4, 0.3, 0.6), target);
    // The box rests on the table: its bottom at z = 0.
    cam.keep_table = true;
    let with = capture(&cam, &scene(), Some(0.0), &mut rng(0)).unwrap();
    let table: Vec<_> = with
        .points
        .iter()
        .zip(&with.labels)
        .filter(|(_, &l)| l == Label::Table)
        .collect();
    assert!(table.len() > 1000);
    for (i, (p, _)) in table.iter().enumerate() {
        assert!(p.z.abs() < 1e-9);
        let n = with.normals[with.points.iter().position(|q| q == *p).unwrap()];
        assert!((n - Vector3::z()).norm() < 1e-12, "{i}");
    }
    cam.keep_table = false;
    let without = capture(&cam, &scene(), Some(0.0), &mut rng(0)).unwrap();
    assert!(without.labels.iter().all(|&l| l == Label::Object(4)));
    assert!(without.points.iter().all(|p| p.z > 0.0));
    assert_eq!(without.len(), with.len() - table.len());
    // A crop height also removes object points near the table.
    cam.table_crop_m = 0.02;
    let cropped = capture(&cam, &scene(), Some(0.0), &mut rng(0)).unwrap();
    assert!(cropped.len() < without.len());
    assert!(cropped.points.iter().all(|p| p.z > 0.02));
}

#[test]
fn table_hides_what_is_below_it() {
    let target = Point3::new(0.1, -0.05, 0.0);
    let mut cam = camera_at(Point3::new(0.4, 0.3, 0.6), target);
    cam.keep_table = true;
    // Sink the box halfway into the table.
    let mut shapes = scene();
    shapes[0].world_from_shape.translation.vector.z = 0.0;
    let cloud = capture(&cam, &shapes, Some(0.0), &mut rng(0)).unwrap();
    for (p, l) in cloud.points.iter().zip(&cloud.labels) {
        if *l == Label::Object(4) {
            assert!(p.z >= -1e-9);
        }
    }
}

#[test]
fn two_views_merge() {
    let target = Point3::new(0.1, -0.05, 0.03);
    let a = camera_at(Point3::new(0.6, -0.05, 0.3), target); // sees the +x side
    let b = camera_at(Point3::new(-0.4, -0.05, 0.3), target); // sees the -x side
    let shapes = scene();
    let ca = capture(&a, &shapes, None, &mut rng(0)).unwrap();
    let cb = capture(&b, &shapes, None, &mut rng(0)).unwrap();
    let merged = capture_views(&[a, b], &shapes, None, None, &mut rng(0)).unwrap();
    assert_eq!(merged.len(), ca.len() + cb.len());
    assert_eq!(&merged.points[..ca.len()], &ca.points[..]);
    // Opposite side faces (local ±x of the box are not axis-aligned in the world, so test by
    // the normal's sign along the box's x axis) both appear only in the merge.
    let bx = box_pose().rotation * Vector3::x();
    let sides = |c: &graspcue_model::locomo::PointCloud| {
        (
            c.normals.iter().any(|n| n.dot(&bx) > 0.99),
            c.normals.iter().any(|n| n.dot(&bx) < -0.99),
        )
    };
    assert_eq!(sides(&ca), (true, false));
    assert_eq!(sides(&cb), (false, true));
    assert_eq!(sides(&merged), (true, true));
    // Downsampled merge: fewer points, one per (voxel, label), unit normals.
    let down = capture_views(&[a, b], &shapes, None, Some(0.01), &mut rng(0)).unwrap();
    assert!(
        down.len() < merged.len() / 2 && !down.is_empty(),
        "{} of {}",
        down.len(),
        merged.len()
    );
    assert_eq!(down, voxel_downsample(&merged, 0.01));
    let mut keys: Vec<_> = down
        .points
        .iter()
        .map(|p| {
            [
                (p.x / 0.01).floor() as i64,
                (p.y / 0.01).floor() as i64,
                (p.z / 0.01).floor() as i64,
            ]
        })
        .collect();
    let n = keys.len();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), n, "one mean point per voxel");
    assert!(down.normals.iter().all(|n| (n.norm() - 1.0).abs() < 1e-9));
}

#[test]
fn noise_is_seeded() {
    let target = Point3::new(0.1, -0.05, 0.03);
    let mut cam = camera_at(Point3::new(0.5, 0.3, 0.5), target);
    let exact = capture(&cam, &scene(), None, &mut rng(3)).unwrap();
    cam.noise_sigma_m = 0.002;
    let n1 = capture(&cam, &scene(), None, &mut rng(3)).unwrap();
    let n2 = capture(&cam, &scene(), None, &mut rng(3)).unwrap();
    let n3 = capture(&cam, &scene(), None, &mut rng(4)).unwrap();
    assert_eq!(n1, n2);
    assert_ne!(n1, n3);
    // Same pixels hit (the noise is small against the depth range): compare depth offsets.
    assert_eq!(n1.len(), exact.len());
    let offsets: Vec<f64> = n1
        .points
        .iter()
        .zip(&exact.points)
        .map(|(p, q)| {
            let zp = cam.world_from_camera.inverse_transform_point(p).z;
            let zq = cam.world_from_camera.inverse_transform_point(q).z;
            zp - zq
        })
        .collect();
    let mean = offsets.iter().sum::<f64>() / offsets.len() as f64;
    let sd =
        (offsets.iter().map(|o| (o - mean).powi(2)).sum::<f64>() / offsets.len() as f64).sqrt();
    assert!(mean.abs() < 0.0005, "mean {mean}");
    assert!((sd - 0.002).abs() < 0.0003, "sd {sd}");
    // Each noisy point stays on its pixel's ray.
    for (p, q) in n1.points.iter().zip(&exact.points) {
        let (u1, v1) = project(&cam, p).unwrap();
        let (u2, v2) = project(&cam, q).unwrap();
        assert!((u1 - u2).abs() < 1e-6 && (v1 - v2).abs() < 1e-6);
    }
}

#[test]
fn obstacles_are_labelled_and_nearest_hit_wins() {
    let target = Point3::new(0.1, -0.05, 0.03);
    let pose = look_at(&Point3::new(0.1, -0.05, 0.8), &target, &Vector3::y()).unwrap();
    let cam = DepthCamera::new(Intrinsics::from_fov(160, 120, 1.0), pose);
    // A thin plate obstacle above half of the box.
    let mut shapes = scene();
    shapes.push(SceneShape {
        object_id: None,
        world_from_shape: Isometry3::translation(0.15, -0.05, 0.2),
        shape: SharedShape::cuboid(0.05, 0.2, 0.005),
    });
    let cloud = capture(&cam, &shapes, None, &mut rng(0)).unwrap();
    let obstacle = cloud
        .labels
        .iter()
        .filter(|&&l| l == Label::Obstacle)
        .count();
    let object = cloud
        .labels
        .iter()
        .filter(|&&l| l == Label::Object(4))
        .count();
    assert!(obstacle > 100 && object > 100);
    for (p, l) in cloud.points.iter().zip(&cloud.labels) {
        if *l == Label::Obstacle {
            assert!((p.z - 0.205).abs() < 1e-9);
        } else {
            // Nothing of the object is seen through the plate.
            assert!(!(p.x > 0.1 + 1e-9 && p.x < 0.2 - 1e-9 && p.y.abs() < 0.25));
        }
    }
}

#[test]
fn invalid_camera_is_an_error() {
    let target = Point3::new(0.0, 0.0, 0.0);
    let mut cam = camera_at(Point3::new(0.5, 0.3, 0.5), target);
    cam.intrinsics.fx = 0.0;
    assert!(matches!(
        capture(&cam, &scene(), None, &mut rng(0)),
        Err(CameraError::InvalidCamera(_))
    ));
    let mut cam = camera_at(Point3::new(0.5, 0.3, 0.5), target);
    cam.max_depth_m = cam.min_depth_m;
    assert!(capture(&cam, &scene(), None, &mut rng(0)).is_err());
    let cam = camera_at(Point3::new(0.5, 0.3, 0.5), target);
    assert_eq!(
        capture(&cam, &scene(), Some(f64::INFINITY), &mut rng(0)),
        Err(CameraError::InvalidTable)
    );
    assert!(look_at(&target, &target, &Vector3::z()).is_none());
    // An empty scene is an empty cloud, not an error.
    assert!(capture(&cam, &[], None, &mut rng(0)).unwrap().is_empty());
}
