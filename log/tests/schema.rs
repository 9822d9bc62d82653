//! Schemas: every definition is complete and matches its struct; the topic table is consistent
//! with the types and the documentation.

mod common;

use std::collections::BTreeSet;

use graspcue_log::fields::{field_list, FieldValue};
use graspcue_log::msgs::{definition_of, ALL_DEFINITIONS, ALL_TYPE_NAMES};
use graspcue_log::schema::{parse_definition, short_name, ArrayKind, PRIMITIVES, SEPARATOR};
use graspcue_log::topics::{self, Durability, TOPICS};

#[test]
fn every_definition_is_complete_and_in_the_standard_form() {
    assert_eq!(SEPARATOR.len(), 80);
    assert!(SEPARATOR.bytes().all(|b| b == b'='));
    for (name, def) in ALL_DEFINITIONS {
        let parts: Vec<&str> = name.split('/').collect();
        assert_eq!(parts.len(), 3, "{name}");
        assert_eq!(parts[1], "msg", "{name}");
        // Separator and MSG lines in the exact form.
        let lines: Vec<&str> = def.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            if l.starts_with("===") {
                assert_eq!(*l, SEPARATOR, "{name}: separator line {i}");
                let next = lines.get(i + 1).copied().unwrap_or("");
                let dep = next
                    .strip_prefix("MSG: ")
                    .unwrap_or_else(|| panic!("{name}: line {} is {next:?}", i + 2));
                assert_eq!(
                    dep.split('/').count(),
                    2,
                    "{name}: dependency {dep} must be pkg/Type"
                );
            }
        }
        assert!(def.ends_with('\n'), "{name}");
        let sections = parse_definition(name, def).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(sections[0].name, short_name(name));
        let defined: Vec<&str> = sections.iter().map(|s| s.name.as_str()).collect();
        let unique: BTreeSet<&str> = defined.iter().copied().collect();
        assert_eq!(
            unique.len(),
            defined.len(),
            "{name}: duplicate sections {defined:?}"
        );
        // Every referenced complex type has a section, and every section is referenced.
        let mut referenced = BTreeSet::new();
        for s in &sections {
            for f in &s.fields {
                if !PRIMITIVES.contains(&f.type_name.as_str()) {
                    assert!(
                        unique.contains(f.type_name.as_str()),
                        "{name}: {}.{} has type {} without a section",
                        s.name,
                        f.name,
                        f.type_name
                    );
                    referenced.insert(f.type_name.as_str());
                }
            }
        }
        for s in &sections[1..] {
            assert!(
                referenced.contains(s.name.as_str()),
                "{name}: section {} is not used",
                s.name
            );
        }
        // Each dependency section is the same text as that type's own definition.
        for s in &sections[1..] {
            let (pkg, ty) = s.name.split_once('/').unwrap();
            let own = definition_of(&format!("{pkg}/msg/{ty}"))
                .unwrap_or_else(|| panic!("{name}: no type {}", s.name));
            let own_first = &parse_definition(&format!("{pkg}/msg/{ty}"), own).unwrap()[0];
            assert_eq!(own_first.fields, s.fields, "{name}: section {}", s.name);
            assert_eq!(
                own_first.constants, s.constants,
                "{name}: section {}",
                s.name
            );
        }
        // ROS 2 field names: lower case, digits, underscores.
        for s in &sections {
            for f in &s.fields {
                let ok = f
                    .name
                    .chars()
                    .next()
                    .is_some_and(|c| c.is_ascii_lowercase())
                    && f.name
                        .chars()
                        .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
                    && !f.name.contains("__")
                    && !f.name.ends_with('_');
                assert!(
                    ok,
                    "{name}: field name {:?} is not a valid ROS 2 name",
                    f.name
                );
            }
        }
    }
}

/// The definition's fields are the struct's fields, in order, with the same array sizes.
#[test]
fn definitions_match_the_structs() {
    for s in common::samples(7) {
        let def = s.definition();
        let spec = &parse_definition(s.type_name(), def).unwrap()[0];
        let fl = field_list(&s);
        let mut top: Vec<String> = Vec::new();
        for (p, _) in &fl {
            let head = p.split(['.', '[']).next().unwrap().to_owned();
            if top.last() != Some(&head) {
                top.push(head);
            }
        }
        let names: Vec<String> = spec.fields.iter().map(|f| f.name.clone()).collect();
        assert_eq!(top, names, "{}", s.type_name());
        for f in &spec.fields {
            match f.array {
                ArrayKind::Fixed(n) => {
                    let len = fl
                        .iter()
                        .find(|(p, _)| *p == format!("{}.len", f.name))
                        .map(|(_, v)| *v);
                    assert_eq!(
                        len,
                        Some(FieldValue::Len(n)),
                        "{}.{}",
                        s.type_name(),
                        f.name
                    );
                }
                ArrayKind::Unbounded if f.type_name == "uint8" => {
                    assert!(fl
                        .iter()
                        .any(|(p, v)| *p == f.name && matches!(v, FieldValue::Bytes(_))));
                }
                _ => {}
            }
        }
    }
}

#[test]
fn humble_marker_has_texture_and_mesh_fields() {
    let def = definition_of("visualization_msgs/msg/Marker").unwrap();
    for needle in [
        "string texture_resource\n",
        "sensor_msgs/CompressedImage texture\n",
        "visualization_msgs/UVCoordinate[] uv_coordinates\n",
        "visualization_msgs/MeshFile mesh_file\n",
        "MSG: sensor_msgs/CompressedImage\n",
        "MSG: builtin_interfaces/Duration\n",
    ] {
        assert!(def.contains(needle), "{needle}");
    }
    assert!(!def.contains("ARROW_STRIP"), "Humble has no ARROW_STRIP");
}

#[test]
fn topic_table_is_consistent() {
    let names: BTreeSet<&str> = TOPICS.iter().map(|t| t.name).collect();
    assert_eq!(names.len(), TOPICS.len(), "duplicate topic names");
    for t in TOPICS {
        assert!(
            ALL_TYPE_NAMES.contains(&t.type_name),
            "{}: {}",
            t.name,
            t.type_name
        );
        assert!(t.name.starts_with('/'));
    }
    for required in [
        "/robot_description",
        "/tf_static",
        "/tf",
        "/slave/joint_states",
        "/master/joint_states",
        "/camera/points",
        "/grasps/candidates",
        "/grasps/ranking",
        "/scene/markers",
        "/cue",
        "/cue/wrench",
        "/cost",
        "/operator/intent",
        "/trial/events",
        "/series/",
    ] {
        assert!(names.contains(required), "{required}");
    }
    assert_eq!(
        topics::ROBOT_DESCRIPTION.durability(),
        Durability::TransientLocal
    );
    assert_eq!(topics::TF_STATIC.durability(), Durability::TransientLocal);
    assert_eq!(topics::TF.durability(), Durability::Volatile);
    assert!(topics::ROBOT_DESCRIPTION
        .qos_yaml()
        .contains("durability: 1"));
    assert!(topics::CUE.qos_yaml().contains("durability: 2"));
    assert_eq!(topics::CUE.type_name(), "graspcue_msgs/msg/Cue");
    let s = topics::series("cost_h");
    assert_eq!(s.name(), "/series/cost_h");
    assert_eq!(
        topics::topic_info("/series/cost_h").unwrap().type_name,
        "std_msgs/msg/Float64MultiArray"
    );
    assert_eq!(
        topics::topic_info("/cue").unwrap().type_name,
        "graspcue_msgs/msg/Cue"
    );
    assert!(topics::topic_info("/nope").is_none());
}

/// The table in the crate and module docs is the one generated from `TOPICS`.
#[test]
fn documented_topic_table_matches_the_code() {
    let table = topics::topic_table_markdown();
    for doc in [
        include_str!("../src/topics.rs"),
        include_str!("../src/lib.rs"),
    ] {
        let documented: Vec<&str> = doc
            .lines()
            .filter_map(|l| l.strip_prefix("//! |"))
            .collect();
        let generated: Vec<&str> = table.lines().filter_map(|l| l.strip_prefix('|')).collect();
        assert_eq!(documented, generated);
    }
}
