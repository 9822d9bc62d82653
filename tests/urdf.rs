//! The committed URDF equals what the model generates, and it describes the model.

use graspcue_model::panda::Model;

#[test]
fn committed_urdf_is_up_to_date() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/robots/panda.urdf");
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
