//! A graspcue log's run metadata, read back typed: the metadata records `graspcue`
//! ([`METADATA_RUN`], written from [`crate::mcap_write::RunMetadata`]) and `scenario`
//! ([`METADATA_SCENARIO`], the scenario file's name and text).
//!
//! [`LogMeta::from_records`] takes the first record of each name (as
//! [`crate::mcap_read::LogIndex::metadata_named`] does); a log without them (another recorder's)
//! has `run` and `scenario` both `None`. Reading never fails: an entry that is absent, or a
//! seed that is not a `u64`, is `None`, and the caller says what it needed.

use std::collections::BTreeMap;

use crate::mcap_read::MetadataRecord;
pub use crate::mcap_write::{METADATA_RUN, METADATA_SCENARIO};

/// Run metadata key of the RNG seed.
pub const SEED: &str = "seed";
/// Run metadata key of the policy id (`P1` ... `P9`, empty for a grasp log).
pub const POLICY: &str = "policy";
/// Run metadata key of the version of the tool that wrote the file.
pub const TOOL_VERSION: &str = "tool_version";
/// Run metadata key of the command that wrote the log (`grasps`, `record`, `cues`).
pub const COMMAND: &str = "command";
/// Run metadata key of the master device (`panda` or `impedance`).
pub const MASTER: &str = "master";
/// Run metadata key of the URI prefix of the mesh visuals in `/robot_description`.
pub const URDF_MESHES: &str = "urdf_meshes";
/// Scenario metadata key of the scenario file's name.
pub const SCENARIO_NAME: &str = "name";
/// Scenario metadata key of the scenario file's text.
pub const SCENARIO_TEXT: &str = "text";
/// The scenario file name used when the log does not record one.
pub const DEFAULT_SCENARIO_FILE: &str = "scenario.toml";

/// Prefix of every run-metadata key of a sweep point (`graspcue study --sweep`).
pub const SWEEP_PREFIX: &str = "sweep.";
/// Run metadata key of a sweep point's index.
pub const SWEEP_POINT: &str = "sweep.point";
/// Run metadata key of the sweep's design (`one_at_a_time`, `grid`, `latin_hypercube`).
pub const SWEEP_DESIGN: &str = "sweep.design";
/// Run metadata key of the keys a point moves from the baseline, comma-separated (empty: the
/// baseline of a one-at-a-time sweep).
pub const SWEEP_VARIED: &str = "sweep.varied";
/// Run metadata key of the swept keys in the order given, comma-separated.
pub const SWEEP_AXES: &str = "sweep.axes";
/// Prefix of each axis's value at the point (`sweep.value.operator.cue_compliance`;
/// `baseline` when the value is not known).
pub const SWEEP_VALUE_PREFIX: &str = "sweep.value.";

/// A sweep point's entries of the record `graspcue`, typed (written by the recorder's sweep,
/// read by the analysis).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SweepMeta {
    pub index: usize,
    pub design: String,
    /// The keys this point moves from the baseline (none: the baseline).
    pub varied: Vec<String>,
    /// Every axis's value at the point, as written (`baseline` when unknown).
    pub values: BTreeMap<String, String>,
    /// The swept keys, in the order given.
    pub axes: Vec<String>,
}

fn split_list(s: Option<&String>) -> Vec<String> {
    s.map(|s| {
        s.split(',')
            .filter(|k| !k.is_empty())
            .map(String::from)
            .collect()
    })
    .unwrap_or_default()
}

impl SweepMeta {
    /// The point of a log's run-metadata entries; `None` outside a sweep (no `sweep.point`,
    /// or one that is not a count).
    pub fn from_entries(entries: &BTreeMap<String, String>) -> Option<SweepMeta> {
        Some(SweepMeta {
            index: entries.get(SWEEP_POINT)?.parse().ok()?,
            design: entries.get(SWEEP_DESIGN).cloned().unwrap_or_default(),
            varied: split_list(entries.get(SWEEP_VARIED)),
            values: entries
                .iter()
                .filter_map(|(k, v)| {
                    Some((k.strip_prefix(SWEEP_VALUE_PREFIX)?.to_string(), v.clone()))
                })
                .collect(),
            axes: split_list(entries.get(SWEEP_AXES)),
        })
    }

    /// The run-metadata entries of this point.
    pub fn to_entries(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert(SWEEP_DESIGN.into(), self.design.clone());
        m.insert(SWEEP_POINT.into(), self.index.to_string());
        m.insert(SWEEP_VARIED.into(), self.varied.join(","));
        m.insert(SWEEP_AXES.into(), self.axes.join(","));
        for (k, v) in &self.values {
            m.insert(format!("{SWEEP_VALUE_PREFIX}{k}"), v.clone());
        }
        m
    }

    /// The value of `key` at this point, as a number (`None` when unknown).
    pub fn value(&self, key: &str) -> Option<f64> {
        self.values.get(key)?.parse().ok()
    }
}

/// The record `graspcue`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RunMeta {
    /// The RNG seed (`None` when absent or not a `u64`).
    pub seed: Option<u64>,
    /// The policy id.
    pub policy: Option<String>,
    /// The command that wrote the log.
    pub command: Option<String>,
    /// The master device.
    pub master: Option<String>,
    /// The version of the tool that wrote the file.
    pub tool_version: Option<String>,
    /// The URI prefix of the mesh visuals, when the recording asked for them.
    pub urdf_meshes: Option<String>,
    /// Every other entry (task, repetition, source, ...), and a seed that is not a `u64`.
    pub extra: BTreeMap<String, String>,
}

impl RunMeta {
    /// The typed view of the record's entries.
    pub fn from_entries(entries: &BTreeMap<String, String>) -> RunMeta {
        let mut extra = entries.clone();
        let seed = match extra.get(SEED).map(|s| s.parse::<u64>()) {
            Some(Ok(seed)) => {
                extra.remove(SEED);
                Some(seed)
            }
            _ => None,
        };
        RunMeta {
            seed,
            policy: extra.remove(POLICY),
            command: extra.remove(COMMAND),
            master: extra.remove(MASTER),
            tool_version: extra.remove(TOOL_VERSION),
            urdf_meshes: extra.remove(URDF_MESHES),
            extra,
        }
    }
}

/// The record `scenario`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ScenarioMeta {
    /// The scenario file's name.
    pub name: Option<String>,
    /// The scenario file's text.
    pub text: Option<String>,
}

impl ScenarioMeta {
    /// The typed view of the record's entries.
    pub fn from_entries(entries: &BTreeMap<String, String>) -> ScenarioMeta {
        ScenarioMeta {
            name: entries.get(SCENARIO_NAME).cloned(),
            text: entries.get(SCENARIO_TEXT).cloned(),
        }
    }

    /// The file name the scenario was loaded from ([`DEFAULT_SCENARIO_FILE`] when not recorded).
    pub fn file_name(&self) -> &str {
        self.name.as_deref().unwrap_or(DEFAULT_SCENARIO_FILE)
    }
}

/// Both records of a log, each `None` when the log has no record of that name.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LogMeta {
    pub run: Option<RunMeta>,
    pub scenario: Option<ScenarioMeta>,
}

impl LogMeta {
    /// The first record named [`METADATA_RUN`] and the first named [`METADATA_SCENARIO`].
    pub fn from_records(records: &[MetadataRecord]) -> LogMeta {
        let first = |name: &str| records.iter().find(|m| m.name == name);
        LogMeta {
            run: first(METADATA_RUN).map(|m| RunMeta::from_entries(&m.entries)),
            scenario: first(METADATA_SCENARIO).map(|m| ScenarioMeta::from_entries(&m.entries)),
        }
    }

    /// Whether the log has neither record (a log from another recorder).
    pub fn is_empty(&self) -> bool {
        self.run.is_none() && self.scenario.is_none()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mcap_write::RunMetadata;

    fn record(name: &str, entries: &[(&str, &str)]) -> MetadataRecord {
        MetadataRecord {
            name: name.into(),
            entries: entries
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
        }
    }

    #[test]
    fn the_written_run_metadata_reads_back() {
        let mut run = RunMetadata {
            seed: 18,
            policy: "P7".into(),
            tool_version: "0.1.0".into(),
            extra: BTreeMap::new(),
        };
        for (k, v) in [
            (COMMAND, "record"),
            (MASTER, "panda"),
            (URDF_MESHES, "package://franka_description"),
            ("task", "task1"),
        ] {
            run.extra.insert(k.into(), v.into());
        }
        let records = [
            MetadataRecord {
                name: METADATA_RUN.into(),
                entries: run.to_map(),
            },
            record(
                METADATA_SCENARIO,
                &[("name", "task1.toml"), ("text", "x = 1")],
            ),
        ];
        let meta = LogMeta::from_records(&records);
        assert_eq!(
            meta.run,
            Some(RunMeta {
                seed: Some(18),
                policy: Some("P7".into()),
                command: Some("record".into()),
                master: Some("panda".into()),
                tool_version: Some("0.1.0".into()),
                urdf_meshes: Some("package://franka_description".into()),
                extra: [("task".to_string(), "task1".to_string())].into(),
            })
        );
        let scenario = meta.scenario.unwrap();
        assert_eq!(scenario.file_name(), "task1.toml");
        assert_eq!(scenario.text.as_deref(), Some("x = 1"));
    }

    #[test]
    fn missing_records_and_entries_are_none() {
        let meta = LogMeta::from_records(&[record("other", &[("seed", "1")])]);
        assert!(meta.is_empty());
        let meta = LogMeta::from_records(&[
            record(METADATA_RUN, &[("seed", "-3")]),
            record(METADATA_SCENARIO, &[]),
            record(METADATA_RUN, &[("seed", "4")]),
        ]);
        assert!(!meta.is_empty());
        let run = meta.run.unwrap();
        // Not a u64: no seed, the text stays in `extra`; the first record of a name counts.
        assert_eq!(run.seed, None);
        assert_eq!(run.extra.get(SEED).map(String::as_str), Some("-3"));
        assert_eq!(run.policy, None);
        let scenario = meta.scenario.unwrap();
        assert_eq!(scenario.file_name(), DEFAULT_SCENARIO_FILE);
        assert_eq!(scenario.text, None);
    }

    #[test]
    fn a_sweep_point_reads_back_and_other_logs_have_none() {
        let m = SweepMeta {
            index: 3,
            design: "one_at_a_time".into(),
            varied: vec!["operator.cue_compliance".into()],
            values: BTreeMap::from([
                ("operator.cue_compliance".into(), "0.25".into()),
                ("policy.p7.kp_nm_per_rad".into(), "baseline".into()),
            ]),
            axes: vec![
                "operator.cue_compliance".into(),
                "policy.p7.kp_nm_per_rad".into(),
            ],
        };
        let entries = m.to_entries();
        assert!(entries.keys().all(|k| k.starts_with(SWEEP_PREFIX)));
        assert_eq!(entries[SWEEP_POINT], "3");
        assert_eq!(SweepMeta::from_entries(&entries), Some(m.clone()));
        assert_eq!(m.value("operator.cue_compliance"), Some(0.25));
        assert_eq!(m.value("policy.p7.kp_nm_per_rad"), None);
        let baseline = SweepMeta {
            varied: vec![],
            ..m
        };
        assert_eq!(
            SweepMeta::from_entries(&baseline.to_entries())
                .unwrap()
                .varied,
            Vec::<String>::new()
        );
        assert_eq!(SweepMeta::from_entries(&BTreeMap::new()), None);
        let bad = BTreeMap::from([(SWEEP_POINT.to_string(), "x".to_string())]);
        assert_eq!(SweepMeta::from_entries(&bad), None);
    }
}
