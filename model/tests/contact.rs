//! Ground-truth contact (parry3d) cross-checked against sampled geometry, and the post-grasp
//! path's branch-jump detection.

use graspcue_model::contact::check_path;
use graspcue_model::panda::{fk, Data, Model};
use graspcue_model::post_grasp::{post_grasp_path, PathIssue, PathOptions};
use graspcue_model::scene::trajectory::{Trajectory, Waypoint};
use graspcue_model::scene::{Obstacle, Polytope, Scene, Table};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

fn scene_with(obstacles: Vec<(&str, Polytope)>) -> Scene {
    Scene {
        table: Table {
            height_m: 0.0,
            center_xy_m: [0.5, 0.0],
            size_xy_m: [1.0, 1.0],
        },
        obstacles: obstacles
            .into_iter()
            .map(|(n, p)| Obstacle {
                name: n.into(),
                polytope: p,
            })
            .collect(),
        objects: vec![],
    }
}

/// The smallest distance from any link capsule to the polytope, by sampling each capsule's
/// axis densely and subtracting the radius (exact for a convex obstacle up to the sampling).
fn sampled_distance(model: &Model, data: &Data, poly: &Polytope) -> f64 {
    let mut best = f64::INFINITY;
    for cap in &model.link_capsules {
        let t = data.world_from_link(cap.link);
        let (a, b) = (t.transform_point(&cap.a_m), t.transform_point(&cap.b_m));
        for k in 0..=400 {
            let p = a + (b - a) * (k as f64 / 400.0);
            best = best.min(poly.distance(&p) - cap.radius_m);
        }
    }
    best
}

#[test]
fn contact_distances_agree_with_sampled_capsules() {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let q = Model::q_ready();
    fk(&model, &mut data, &q);
    // A box beside the elbow, 3 cm clear of its capsule surface along +y... and one through it.
    let elbow = data.world_from_link(4).translation;
    let near = Polytope::from_box(
        &Isometry3::translation(elbow.x, elbow.y + 0.2, elbow.z),
        &Vector3::new(0.05, 0.05, 0.05),
    )
    .unwrap();
    let through = Polytope::from_box(
        &Isometry3::translation(elbow.x, elbow.y, elbow.z),
        &Vector3::new(0.03, 0.03, 0.03),
    )
    .unwrap();
    // Only the arm: hand boxes far from both boxes are checked too, but the nearest is a capsule.
    let scene = scene_with(vec![("near", near.clone()), ("through", through)]);
    let report = check_path(&model, &mut data, &scene, None, &[0.0], &[q], &[], 0.04);
    fk(&model, &mut data, &q);
    let sampled = sampled_distance(&model, &data, &near);
    assert!(sampled > 0.01, "the near box is clear: {sampled}");
    assert!(
        (report.nearest_m[0] - sampled).abs() < 1e-4,
        "parry {} vs sampled {sampled}",
        report.nearest_m[0]
    );
    let first = report
        .first
        .expect("the box through the elbow is a contact");
    assert_eq!(first.obstacle, "through");
    assert!(
        first.link.starts_with("panda_link3") || first.link.starts_with("panda_link4"),
        "{}",
        first.link
    );
    assert!(first.depth_m > 0.03, "depth {}", first.depth_m);
    assert_eq!(report.nearest_m[1], 0.0);
}

#[test]
fn table_contact_is_reported_when_the_hand_goes_below_it() {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let scene = scene_with(vec![]);
    // Straight down from the ready pose: the TCP at z = 0.4869 - dz.
    let q0 = Model::q_ready();
    fk(&model, &mut data, &q0);
    let start = data
        .world_from(graspcue_model::panda::FrameId::Tcp)
        .to_isometry();
    let wp = |t: f64, dz: f64| Waypoint {
        time_secs: t,
        world_from_com: Isometry3::translation(0.0, 0.0, -dz) * start,
    };
    let traj = Trajectory::new(vec![wp(0.0, 0.0), wp(2.0, 0.5)]).unwrap();
    let samples = traj.sample(0.05).unwrap();
    let path = post_grasp_path(
        &model,
        &mut data,
        &samples,
        &Isometry3::identity(),
        &q0,
        &PathOptions::default(),
    );
    assert!(path.reachable(), "{:?}", path.issues);
    let coms: Vec<_> = samples.iter().map(|s| s.world_from_com).collect();
    let report = check_path(
        &model,
        &mut data,
        &scene,
        None,
        &path.times_secs,
        &path.q,
        &coms,
        0.04,
    );
    let first = report.first.expect("the fingers reach the table");
    assert_eq!(first.obstacle, "table");
    assert!(first.link.starts_with("panda_hand"), "{}", first.link);
    // The fingertips end 0.0090 m below the TCP (finger box to z = 0.1124 in the hand frame):
    // they touch when the TCP is 0.009 m above the table.
    let tcp_z = path.world_from_tcp[first.sample].translation.z;
    let prev_z = path.world_from_tcp[first.sample - 1].translation.z;
    assert!(
        tcp_z <= 0.009 + 1e-9 && prev_z > 0.009,
        "contact at TCP z {tcp_z}, before {prev_z}"
    );
    assert!((first.depth_m - (0.009 - tcp_z)).abs() < 1e-6);
}

#[test]
fn branch_jumps_are_reported() {
    // Every step of a normal path exceeds a 0.1 mrad threshold, so each is flagged as a jump:
    // the detector compares consecutive solutions.
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let wp = |t: f64, y: f64| Waypoint {
        time_secs: t,
        world_from_com: Isometry3::from_parts(
            nalgebra::Translation3::new(0.5, y, 0.2),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        ),
    };
    let traj = Trajectory::new(vec![wp(0.0, -0.2), wp(1.0, 0.2)]).unwrap();
    let samples = traj.sample(0.1).unwrap();
    let strict = PathOptions {
        max_joint_step_rad: 1e-4,
        ..PathOptions::default()
    };
    let path = post_grasp_path(
        &model,
        &mut data,
        &samples,
        &Isometry3::identity(),
        &Model::q_ready(),
        &strict,
    );
    let jumps: Vec<_> = path
        .issues
        .iter()
        .filter(|i| matches!(i, PathIssue::BranchJump { .. }))
        .collect();
    assert_eq!(jumps.len(), samples.len() - 1);
    let relaxed = post_grasp_path(
        &model,
        &mut data,
        &samples,
        &Isometry3::identity(),
        &Model::q_ready(),
        &PathOptions::default(),
    );
    assert!(relaxed.reachable());
}
