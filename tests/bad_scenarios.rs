//! Malformed scenario files (syntax errors, missing fields, wrong types, out-of-range values,
//! unknown fields, NaN, an empty file, binary garbage, a path that does not exist): each one
//! gives exactly one line on stderr that names the file and the field (or the line), exit 1,
//! no panic, and nothing written.

mod common;
use common::*;
use std::path::PathBuf;

/// (case name, edit of Task II's text, a word the error must contain: the field or the
/// problem).
fn cases() -> Vec<(&'static str, Box<dyn Fn(&str) -> String>, &'static str)> {
    let replace = |from: &'static str, to: &'static str| -> Box<dyn Fn(&str) -> String> {
        Box::new(move |t: &str| {
            assert!(t.contains(from), "the scenario has {from:?}");
            t.replacen(from, to, 1)
        })
    };
    let fixed =
        |to: &'static str| -> Box<dyn Fn(&str) -> String> { Box::new(move |_| to.to_string()) };
    vec![
        // Syntax.
        ("unclosed_string", replace("name = \"task2\"", "name = \"task2"), "line"),
        ("unclosed_array", replace("size_xy_m = [0.9, 1.2]", "size_xy_m = [0.9, 1.2"), "line"),
        ("missing_equals", replace("height_m = 0.0", "height_m 0.0"), "line"),
        ("duplicate_key", replace("height_m = 0.0", "height_m = 0.0\nheight_m = 0.1"), "height_m"),
        ("duplicate_table", replace("[table]", "[table]\nheight_m = 0.0\n[table]"), "table"),
        ("bad_header", replace("[table]", "[table"), "line"),
        ("stray_bracket", replace("[cost]", "]]"), "line"),
        ("bad_number", replace("delta_m = 0.01", "delta_m = 0.0.1"), "line"),
        // Missing fields.
        ("no_name", replace("name = \"task2\"\n", ""), "name"),
        ("no_table_height", replace("height_m = 0.0\n", ""), "height_m"),
        ("no_object_position", replace("position_m = [0.60, -0.25, 0.02]\nrpy_rad = [0.0, 0.0, -1.5707963267948966]\n[[objects.parts]]", "rpy_rad = [0.0, 0.0, -1.5707963267948966]\n[[objects.parts]]"), "position_m"),
        ("no_part_size", replace("size_m = [0.03, 0.18, 0.04]", ""), "size_m"),
        ("no_waypoint_time", replace("time_secs = 0.8\n", ""), "time_secs"),
        ("no_grasp_name", replace("name = \"vertical_bar\"\n", ""), "name"),
        ("no_task_object", replace("[task]\nobject = \"h\"", "[task]"), "object"),
        ("no_view_look_at", replace("look_at_m = [0.5, 0.0, 0.0]\n[[camera.views]]", "[[camera.views]]"), "look_at_m"),
        // Wrong types.
        ("name_number", replace("name = \"task2\"", "name = 2"), "name"),
        ("height_string", replace("height_m = 0.0", "height_m = \"low\""), "height_m"),
        ("center_scalar", replace("center_xy_m = [0.5, 0.0]", "center_xy_m = 0.5"), "center_xy_m"),
        ("center_one", replace("center_xy_m = [0.5, 0.0]", "center_xy_m = [0.5]"), "center_xy_m"),
        ("center_three", replace("center_xy_m = [0.5, 0.0]", "center_xy_m = [0.5, 0.0, 1.0]"), "center_xy_m"),
        // Inside a tagged table (`kind = "box"`) toml can only point at the table.
        ("position_four", replace("center_m = [0.40, 0.15, 0.075]", "center_m = [0.40, 0.15, 0.075, 1.0]"), "obstacles"),
        ("q_start_six", replace("q_start_rad = [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]", "q_start_rad = [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796]"), "q_start_rad"),
        ("width_float", replace("width = 320", "width = 320.5"), "width"),
        ("keep_table_string", replace("keep_table = false", "keep_table = \"no\""), "keep_table"),
        ("obstacle_kind_unknown", replace("kind = \"box\"\ncenter_m = [0.40", "kind = \"sphere\"\ncenter_m = [0.40"), "sphere"),
        ("part_kind_number", replace("kind = \"box\"          # the vertical bar", "kind = 3"), "kind"),
        ("waypoints_table", replace("[[task.waypoints]]\ntime_secs = 0.0", "[task.waypoints]\ntime_secs = 0.0"), "waypoints"),
        ("top_k_negative", replace("top_k = 64", "top_k = -1"), "top_k"),
        ("intuitive_number", replace("intuitive_grasp = \"horizontal_bar\"", "intuitive_grasp = 1"), "intuitive_grasp"),
        // Out of range or meaningless values.
        ("depth_error_negative", replace("intuitive_grasp = \"horizontal_bar\"", "intuitive_grasp = \"horizontal_bar\"\ndepth_error_ratio = -0.1"), "depth_error_ratio"),
        ("depth_bias_too_negative", replace("intuitive_grasp = \"horizontal_bar\"", "intuitive_grasp = \"horizontal_bar\"\ndepth_bias_ratio = -1.0"), "depth_bias_ratio"),
        ("eye_nan", replace("intuitive_grasp = \"horizontal_bar\"", "intuitive_grasp = \"horizontal_bar\"\neye_m = [1.0, nan, 0.5]"), "eye_m"),
        ("eye_two", replace("intuitive_grasp = \"horizontal_bar\"", "intuitive_grasp = \"horizontal_bar\"\neye_m = [1.0, 0.5]"), "eye_m"),
        ("table_size_zero", replace("size_xy_m = [0.9, 1.2]", "size_xy_m = [0.0, 1.2]"), "size_xy_m"),
        ("table_size_negative", replace("size_xy_m = [0.9, 1.2]", "size_xy_m = [-0.9, 1.2]"), "size_xy_m"),
        ("half_extent_negative", replace("half_extents_m = [0.10, 0.03, 0.075]", "half_extents_m = [0.10, -0.03, 0.075]"), "half_extents_m"),
        ("part_size_zero", replace("size_m = [0.03, 0.18, 0.04]", "size_m = [0.03, 0.0, 0.04]"), "size_m"),
        ("delta_negative", replace("delta_m = 0.01", "delta_m = -0.01"), "delta_m"),
        ("dt_zero", replace("dt_secs = 0.05", "dt_secs = 0.0"), "dt_secs"),
        ("opening_too_wide", replace("opening_m = 0.03\n\n[[grasps]]", "opening_m = 0.5\n\n[[grasps]]"), "opening_m"),
        ("hfov_negative", replace("hfov_rad = 1.0", "hfov_rad = -1.0"), "hfov_rad"),
        ("noise_negative", replace("noise_sigma_m = 0.0005", "noise_sigma_m = -0.0005"), "noise_sigma_m"),
        ("width_zero", replace("width = 320", "width = 0"), "width"),
        ("voxel_zero", replace("merge_voxel_m = 0.004", "merge_voxel_m = 0.0"), "merge_voxel_m"),
        ("q_start_beyond_limit", replace("q_start_rad = [0.0, -0.785398", "q_start_rad = [9.0, -0.785398"), "q_start_rad"),
        ("waypoints_not_increasing", replace("time_secs = 0.8", "time_secs = 0.0"), "time"),
        ("task_object_unknown", replace("[task]\nobject = \"h\"", "[task]\nobject = \"ghost\""), "ghost"),
        ("grasp_object_unknown", replace("name = \"vertical_bar\"\nobject = \"h\"", "name = \"vertical_bar\"\nobject = \"ghost\""), "ghost"),
        ("intuitive_unknown", replace("intuitive_grasp = \"horizontal_bar\"", "intuitive_grasp = \"nowhere\""), "nowhere"),
        ("view_at_look_at", replace("position_m = [1.05, 0.0, 0.55]\nlook_at_m = [0.5, 0.0, 0.0]", "position_m = [0.5, 0.0, 0.0]\nlook_at_m = [0.5, 0.0, 0.0]"), "camera"),
        // NaN and infinity.
        ("nan_height", replace("height_m = 0.0", "height_m = nan"), "height_m"),
        ("nan_position", replace("position_m = [0.60, -0.25, 0.02]\nrpy_rad", "position_m = [nan, -0.25, 0.02]\nrpy_rad"), "position_m"),
        ("inf_delta", replace("delta_m = 0.01", "delta_m = inf"), "delta_m"),
        ("nan_rpy", replace("rpy_rad = [3.141592653589793, 0.0, 0.0]", "rpy_rad = [nan, 0.0, 0.0]"), "rpy_rad"),
        // Unknown fields.
        ("unknown_top", replace("name = \"task2\"", "name = \"task2\"\ncolour = \"red\""), "colour"),
        ("unknown_table", replace("height_m = 0.0", "height_m = 0.0\nlegs = 4"), "legs"),
        ("unknown_section", replace("[cost]", "[costs]"), "costs"),
        ("unknown_obstacle_field", replace("name = \"wall\"", "name = \"wall\"\nmass_kg = 3.0"), "mass_kg"),
        ("unknown_camera_field", replace("width = 320", "width = 320\nfps = 30"), "fps"),
        // Not a scenario at all.
        ("empty", fixed(""), "name"),
        ("only_comment", fixed("# nothing here\n"), "name"),
        ("binary", Box::new(|_| String::from_utf8_lossy(&[0xff, 0xfe, 0x00, 0x01, 0x80]).into_owned()), "line"),
        ("json", fixed("{\"name\": \"task2\"}"), "line"),
    ]
}

#[test]
fn every_malformed_scenario_gives_one_line_naming_the_file_and_field() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bad_scenarios");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(scenario_path("task2.toml")).unwrap();
    let cases = cases();
    assert!(cases.len() >= 55, "{} cases", cases.len());
    let mut failures = Vec::new();
    for (name, edit, word) in &cases {
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, edit(&text)).unwrap();
        let out = dir.join(format!("{name}.mcap"));
        for args in [
            vec![
                "record",
                "--scenario",
                file.to_str().unwrap(),
                "--policy",
                "P1",
                "--out",
                out.to_str().unwrap(),
            ],
            vec![
                "grasps",
                "--scenario",
                file.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        ] {
            let (code, _, err) = graspcue(&args);
            let ok = code == 1
                && err.trim().lines().count() == 1
                && err.contains(file.to_str().unwrap())
                && err.contains(word)
                && !err.contains("panicked")
                && !out.exists();
            if !ok {
                failures.push(format!("{name} ({}): exit {code}: {err}", args[0]));
            }
        }
    }
    // Raw bytes that are not UTF-8 at all.
    let garbage = dir.join("garbage.toml");
    std::fs::write(&garbage, [0xff_u8, 0x00, 0xc3, 0x28, 0x9f]).unwrap();
    let missing = dir.join("does-not-exist.toml");
    for file in [&garbage, &missing] {
        let (code, _, err) = graspcue(&[
            "record",
            "--scenario",
            file.to_str().unwrap(),
            "--policy",
            "P1",
        ]);
        if code != 1 || err.trim().lines().count() != 1 || !err.contains(file.to_str().unwrap()) {
            failures.push(format!("{}: exit {code}: {err}", file.display()));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases:\n{}",
        failures.len(),
        cases.len() + 2,
        failures.join("\n")
    );
}
