//! The dependency rule of ARCHITECTURE.md, enforced on `cargo metadata`:
//! `model <- log <- record | replay | analyze <- graspcue <- graspcue-python`, replay never
//! depends on record, nothing depends on the Python bindings (and only they on pyo3), and
//! `model` pulls in no I/O, format or UI crates.

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

fn metadata() -> Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--locked"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON")
}

/// Normal (non-dev, non-build) dependencies of every package in the dependency graph.
fn graph(meta: &Value) -> BTreeMap<String, BTreeSet<String>> {
    let names: BTreeMap<&str, &str> = meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p["id"].as_str().unwrap(), p["name"].as_str().unwrap()))
        .collect();
    let mut g = BTreeMap::new();
    for node in meta["resolve"]["nodes"].as_array().unwrap() {
        let name = names[node["id"].as_str().unwrap()].to_string();
        let deps: BTreeSet<String> = node["deps"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|d| {
                d["dep_kinds"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|k| k["kind"].is_null())
            })
            .map(|d| names[d["pkg"].as_str().unwrap()].to_string())
            .collect();
        g.entry(name).or_insert_with(BTreeSet::new).extend(deps);
    }
    g
}

fn closure(g: &BTreeMap<String, BTreeSet<String>>, root: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut stack = vec![root.to_string()];
    while let Some(n) = stack.pop() {
        for d in g.get(&n).into_iter().flatten() {
            if seen.insert(d.clone()) {
                stack.push(d.clone());
            }
        }
    }
    seen
}

#[test]
fn workspace_dependencies_point_one_way() {
    let g = graph(&metadata());
    let ours = |deps: &BTreeSet<String>| -> BTreeSet<String> {
        deps.iter()
            .filter(|d| d.starts_with("graspcue"))
            .cloned()
            .collect()
    };
    let allowed: BTreeMap<&str, &[&str]> = BTreeMap::from([
        ("graspcue-model", &[][..]),
        // What a session is (the scenario and its grasp plan): domain, no file format.
        ("graspcue-scenario", &["graspcue-model"][..]),
        // Every file format; no scenario (the scenario text is metadata to it).
        ("graspcue-log", &["graspcue-model"][..]),
        (
            "graspcue-record",
            &["graspcue-model", "graspcue-scenario", "graspcue-log"][..],
        ),
        (
            "graspcue-replay",
            &["graspcue-model", "graspcue-scenario", "graspcue-log"][..],
        ),
        (
            "graspcue-analyze",
            &["graspcue-model", "graspcue-scenario", "graspcue-log"][..],
        ),
        (
            "graspcue",
            &[
                "graspcue-model",
                "graspcue-scenario",
                "graspcue-log",
                "graspcue-record",
                "graspcue-replay",
                "graspcue-analyze",
            ][..],
        ),
        // The bindings call `graspcue::api` only, never the crates behind it.
        ("graspcue-python", &["graspcue"][..]),
    ]);
    for (krate, ok) in &allowed {
        let deps = ours(
            g.get(*krate)
                .unwrap_or_else(|| panic!("{krate} is in the workspace")),
        );
        let ok: BTreeSet<String> = ok.iter().map(|s| s.to_string()).collect();
        let bad: Vec<_> = deps.difference(&ok).collect();
        assert!(
            bad.is_empty(),
            "{krate} depends on {bad:?}, against the rule"
        );
    }
    assert!(!closure(&g, "graspcue-replay").contains("graspcue-record"));
    for (krate, deps) in &g {
        assert!(
            !deps.contains("graspcue-python"),
            "{krate} depends on the Python bindings"
        );
    }
    assert!(
        !closure(&g, "graspcue").contains("pyo3"),
        "pyo3 outside the Python bindings"
    );
    assert!(closure(&g, "graspcue-python").contains("pyo3"));
}

/// The crates `graspcue-model` builds with on its own (`cargo tree -p`, its own features: the
/// workspace's unified resolve would also show features other crates turn on in shared
/// dependencies, e.g. polars enabling `hashbrown/serde`, which model's code cannot reach).
fn model_tree() -> BTreeSet<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "tree",
            "-p",
            "graspcue-model",
            "-e",
            "normal",
            "--target",
            "all",
            "--prefix",
            "none",
            "--format",
            "{p}",
            "--locked",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|n| n != "graspcue-model")
        .collect()
}

#[test]
fn model_pulls_in_no_io_crates() {
    let all = model_tree();
    assert!(
        all.contains("nalgebra") && all.contains("parry3d-f64"),
        "{all:?}"
    );
    let forbidden = [
        "mcap",
        "serde",
        "serde_json",
        "toml",
        "clap",
        "polars",
        "rerun",
        "re_sdk",
        "plotters",
        "zstd",
        "lz4",
    ];
    let found: Vec<_> = forbidden.iter().filter(|f| all.contains(**f)).collect();
    assert!(found.is_empty(), "graspcue-model pulls in {found:?}");
}

/// The scenario crate is domain, not format: no MCAP, compression, tables, plots or viewers
/// in what it pulls in; and the format crate no longer reads scenario TOML.
#[test]
fn scenario_is_domain_and_log_is_formats() {
    let g = graph(&metadata());
    let scenario = closure(&g, "graspcue-scenario");
    assert!(scenario.contains("toml") && scenario.contains("graspcue-model"));
    let forbidden = [
        "mcap",
        "serde_json",
        "clap",
        "polars",
        "rerun",
        "plotters",
        "zstd",
        "lz4",
    ];
    let found: Vec<_> = forbidden
        .iter()
        .filter(|f| scenario.contains(**f))
        .collect();
    assert!(found.is_empty(), "graspcue-scenario pulls in {found:?}");
    let log = &g["graspcue-log"];
    for f in ["toml", "toml_edit", "graspcue-scenario"] {
        assert!(!log.contains(f), "graspcue-log depends on {f}");
    }
}

/// The code map names every source file: each `*.rs` under a crate's `src/` appears in
/// ARCHITECTURE.md by its name in backticks (a `mod.rs` or `lib.rs` by its directory), so a
/// file added without a line in the map fails here.
#[test]
fn the_code_map_names_every_source_file() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let map = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        let mut entries: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|e| e == "rs") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    for krate in [
        ".", "model", "scenario", "log", "record", "replay", "analyze", "python",
    ] {
        walk(&root.join(krate).join("src"), &mut files);
    }
    assert!(files.len() > 100, "{} source files", files.len());
    let mut missing = Vec::new();
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        let dir = f
            .parent()
            .and_then(|d| d.file_name())
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let named = match name.as_str() {
            // A crate root or a module directory's root: the directory names it.
            "lib.rs" | "main.rs" => true,
            "mod.rs" => map.contains(&format!("`{dir}/`")) || map.contains(&format!("{dir}/`")),
            _ => {
                map.contains(&format!("`{name}`"))
                    || map.contains(&format!("{name}`"))
                    || map.contains(&format!("`{dir}/{name}`"))
            }
        };
        if !named {
            missing.push(f.strip_prefix(root).unwrap().display().to_string());
        }
    }
    assert!(
        missing.is_empty(),
        "ARCHITECTURE.md does not name {missing:?}"
    );
}
