//! The committed URDF equals what the model generates, and it describes the model.

use graspcue_model::panda::Model;

#[test]
fn committed_urdf_is_up_to_date() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../datasets/robots/panda.urdf");
    let committed = std::fs::read_to_string(path).expect("datasets/robots/panda.urdf exists");
    let generated = graspcue_log::urdf::panda_urdf(&Model::panda_with_hand());
    assert!(
        committed == generated,
        "datasets/robots/panda.urdf is stale: run `cargo run --release -- urdf --out datasets/robots/panda.urdf`"
    );
}

#[test]
fn urdf_joints_follow_the_dh_table() {
    // Re-derive each joint origin from panda.md's table by hand: (a, -d sin(alpha), d cos(alpha)).
    let text = graspcue_log::urdf::panda_urdf(&Model::panda_with_hand());
    let expect = [
        ("panda_joint1", "0 0 0.333", "0 0 0"),
        ("panda_joint2", "0 0 0", "-1.570796327 0 0"),
        ("panda_joint3", "0 -0.316 0", "1.570796327 0 0"),
        ("panda_joint4", "0.0825 0 0", "1.570796327 0 0"),
        ("panda_joint5", "-0.0825 0.384 0", "-1.570796327 0 0"),
        ("panda_joint6", "0 0 0", "1.570796327 0 0"),
        ("panda_joint7", "0.088 0 0", "1.570796327 0 0"),
    ];
    for (joint, xyz, rpy) in expect {
        let start = text.find(&format!("<joint name=\"{joint}\"")).expect(joint);
        let block = &text[start..start + text[start..].find("</joint>").unwrap()];
        assert!(
            block.contains(&format!("<origin xyz=\"{xyz}\" rpy=\"{rpy}\"/>")),
            "{joint}: {block}"
        );
        assert!(block.contains("type=\"revolute\""));
    }
    assert!(text.contains("<joint name=\"panda_joint8\" type=\"fixed\">"));
    assert_eq!(text.matches("<link name=").count(), 13);
}

/// Forward kinematics read from the URDF text alone (joint origins as xyz + rpy, revolute axes),
/// against the model's modified-DH FK: two independent constructions of every link frame.
#[test]
fn urdf_kinematics_match_the_model_at_random_configurations() {
    use graspcue_model::panda::{fk, Data, FrameId, JointVector};
    use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
    use rand::{Rng, SeedableRng};
    use std::collections::BTreeMap;

    let text = graspcue_log::urdf::panda_urdf(&Model::panda_with_hand());
    let doc = roxmltree::Document::parse(&text).expect("the URDF is well-formed XML");
    let robot = doc.root_element();
    assert_eq!(robot.tag_name().name(), "robot");
    let nums = |s: &str| -> Vec<f64> { s.split_whitespace().map(|x| x.parse().unwrap()).collect() };
    // child link -> (parent link, joint origin, axis, joint name)
    let mut joints: BTreeMap<String, (String, Isometry3<f64>, Option<Vector3<f64>>, String)> =
        BTreeMap::new();
    for j in robot.children().filter(|n| n.has_tag_name("joint")) {
        let child = |tag: &str| j.children().find(|n| n.has_tag_name(tag));
        let origin = child("origin").unwrap();
        let xyz = nums(origin.attribute("xyz").unwrap());
        let rpy = nums(origin.attribute("rpy").unwrap());
        let pose = Isometry3::from_parts(
            Translation3::new(xyz[0], xyz[1], xyz[2]),
            UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
        );
        let axis = (j.attribute("type") == Some("revolute"))
            .then(|| Vector3::from_vec(nums(child("axis").unwrap().attribute("xyz").unwrap())));
        joints.insert(
            child("child")
                .unwrap()
                .attribute("link")
                .unwrap()
                .to_string(),
            (
                child("parent")
                    .unwrap()
                    .attribute("link")
                    .unwrap()
                    .to_string(),
                pose,
                axis,
                j.attribute("name").unwrap().to_string(),
            ),
        );
    }
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for _ in 0..50 {
        let q =
            JointVector::from_fn(|i, _| rng.random_range(model.q_min_rad[i]..model.q_max_rad[i]));
        let angle: BTreeMap<String, f64> = (0..7)
            .map(|i| (format!("panda_joint{}", i + 1), q[i]))
            .collect();
        let world_from = |link: &str| -> Isometry3<f64> {
            let mut chain = Vec::new();
            let mut cur = link.to_string();
            while let Some((parent, origin, axis, name)) = joints.get(&cur) {
                let motion = match axis {
                    Some(a) => Isometry3::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_axis_angle(&Unit::new_normalize(*a), angle[name]),
                    ),
                    None => Isometry3::identity(),
                };
                chain.push(origin * motion);
                cur = parent.clone();
            }
            assert_eq!(cur, "panda_link0");
            chain
                .iter()
                .rev()
                .fold(Isometry3::identity(), |acc, t| acc * t)
        };
        fk(&model, &mut data, &q);
        for frame in FrameId::ALL {
            let want = data.world_from(frame).to_isometry();
            let got = world_from(&frame.name());
            assert!(
                (got.translation.vector - want.translation.vector).norm() < 1e-8,
                "{frame:?}"
            );
            assert!(got.rotation.angle_to(&want.rotation) < 1e-8, "{frame:?}");
        }
    }
}
