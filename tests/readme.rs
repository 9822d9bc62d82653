//! The README's topic table is the log crate's topic table.

#[test]
fn readme_lists_every_topic() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    for t in graspcue_log::topics::TOPICS {
        let row = readme
            .lines()
            .find(|l| l.starts_with(&format!("| `{}", t.name)));
        let row = row.unwrap_or_else(|| panic!("README lists no topic {}", t.name));
        assert!(
            row.contains(t.type_name),
            "{row} should name {}",
            t.type_name
        );
    }
}

#[test]
fn readme_topic_table_is_the_generated_one() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let table = graspcue_log::topics::topic_table_markdown();
    assert!(
        readme.contains(&table),
        "README's topic table differs from graspcue_log::topics; paste this:\n{table}"
    );
}
