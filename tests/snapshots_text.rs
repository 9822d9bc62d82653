//! Text outputs under insta snapshots (reviewed by eye when they change; CI runs with
//! `INSTA_UPDATE=no`, so a difference fails): `robot` at `q_ready`, and `cost` of Task II's
//! intuitive and vertical-bar grasps.

mod common;
use common::*;

#[test]
fn robot_text_at_q_ready() {
    let (code, out, _) = graspcue(&[
        "robot",
        "--q",
        "0,-0.7853981633974483,0,-2.356194490192345,0,1.5707963267948966,0.7853981633974483",
        "--qd",
        "0.1,0,0,0,0,0,0",
    ]);
    assert_eq!(code, 0);
    insta::assert_snapshot!(out);
}

#[test]
fn cost_text_of_task2_grasps() {
    let path = scenario_path("task2.toml");
    let (code, h, _) = graspcue(&[
        "cost",
        "--scenario",
        &path,
        "--grasp",
        "0.0418,-0.0193,0,1,0,0,0",
        "--opening",
        "0.03",
    ]);
    assert_eq!(code, 0);
    let (code, v, _) = graspcue(&[
        "cost",
        "--scenario",
        &path,
        "--grasp",
        "-0.0232,0.0107,0,0.70710678,0.70710678,0,0",
        "--opening",
        "0.03",
    ]);
    assert_eq!(code, 0);
    // The scenario path differs between machines; the report does not print it.
    insta::assert_snapshot!(format!(
        "horizontal bar (intuitive):\n{h}\nvertical bar:\n{v}"
    ));
}
