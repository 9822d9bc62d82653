//! Scenario overrides by TOML path (`operator.cue_compliance`, `policy.p7.kp_nm_per_rad`,
//! `objects[0].position_m[2]`): the values of `graspcue study --sweep`.
//!
//! An override edits the scenario's text ([`set_number`], with `toml_edit`, so the file's
//! comments and layout survive) and the edited text is then loaded as any scenario is
//! ([`crate::scenario::Scenario::from_text`]): its validation decides whether the key exists and
//! the value is allowed, and the edited text is what the log records, so `verify` and
//! `golden` recompute a swept trial from the log alone. [`current_number`] reads a key's value in
//! the file, or the trial sections' default when the file leaves it out, for the sweep's
//! baseline.

use crate::trial_config::{
    ImpedanceMasterSection, LogSection, MasterSection, OperatorSection, PolicySection, TrialSection,
};
use toml_edit::{DocumentMut, Item, Table, Value};

/// A number to write at a key.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Number {
    Integer(i64),
    Float(f64),
}

impl Number {
    pub fn as_f64(self) -> f64 {
        match self {
            Number::Integer(i) => i as f64,
            Number::Float(f) => f,
        }
    }
}

impl std::fmt::Display for Number {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Number::Integer(i) => write!(f, "{i}"),
            // Shortest representation that reads back to the same f64.
            Number::Float(x) => write!(f, "{x:?}"),
        }
    }
}

/// Why an override cannot be applied.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum OverrideError {
    #[error("`{key}`: {problem}")]
    BadKey { key: String, problem: String },
    #[error("the scenario text does not parse: {0}")]
    Text(String),
}

/// One step of a key: a table field or an array element.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Seg {
    Field(String),
    Index(usize),
}

fn bad(key: &str, problem: impl Into<String>) -> OverrideError {
    OverrideError::BadKey {
        key: key.to_string(),
        problem: problem.into(),
    }
}

/// `a.b[0].c[2]` as steps.
fn parse_key(key: &str) -> Result<Vec<Seg>, OverrideError> {
    let mut out = Vec::new();
    if key.is_empty() {
        return Err(bad(key, "empty key"));
    }
    for part in key.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(bad(
                key,
                format!("{part:?} is not a field name (letters, digits, `_`, `-`)"),
            ));
        }
        out.push(Seg::Field(name.to_string()));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .filter(|_| rest.starts_with('['))
                .ok_or_else(|| bad(key, format!("{part:?}: expected `[index]`")))?;
            let idx: usize = rest[1..close]
                .parse()
                .map_err(|_| bad(key, format!("{:?} is not an array index", &rest[1..close])))?;
            out.push(Seg::Index(idx));
            rest = &rest[close + 1..];
        }
    }
    Ok(out)
}

fn number_value(n: Number) -> Value {
    match n {
        Number::Integer(i) => Value::from(i),
        Number::Float(f) => Value::from(f),
    }
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a float",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a date",
        Value::Array(_) => "an array",
        Value::InlineTable(_) => "a table",
    }
}

fn set_in_value(key: &str, v: &mut Value, segs: &[Seg], n: Number) -> Result<(), OverrideError> {
    let Some((first, rest)) = segs.split_first() else {
        if !matches!(v, Value::Integer(_) | Value::Float(_)) {
            return Err(bad(key, format!("is {}, not a number", type_name(v))));
        }
        let decor = v.decor().clone();
        *v = number_value(n);
        *v.decor_mut() = decor;
        return Ok(());
    };
    match (v, first) {
        (Value::Array(a), Seg::Index(i)) => {
            let len = a.len();
            let e = a
                .get_mut(*i)
                .ok_or_else(|| bad(key, format!("index {i} is past the array's {len} elements")))?;
            set_in_value(key, e, rest, n)
        }
        (Value::InlineTable(t), Seg::Field(f)) => match t.get_mut(f) {
            Some(e) => set_in_value(key, e, rest, n),
            None if rest.is_empty() => {
                t.insert(f, number_value(n));
                Ok(())
            }
            None => Err(bad(key, format!("the inline table has no field `{f}`"))),
        },
        (v, Seg::Index(_)) => Err(bad(key, format!("indexes {}, not an array", type_name(v)))),
        (v, Seg::Field(f)) => Err(bad(key, format!("`{f}` is a field of {}", type_name(v)))),
    }
}

fn set_in_item(key: &str, item: &mut Item, segs: &[Seg], n: Number) -> Result<(), OverrideError> {
    if segs.is_empty() {
        return match item {
            Item::None => {
                *item = Item::Value(number_value(n));
                Ok(())
            }
            Item::Value(v) => set_in_value(key, v, segs, n),
            _ => Err(bad(key, "is a table, not a number")),
        };
    }
    if item.is_none() {
        let mut t = Table::new();
        t.set_implicit(true);
        *item = Item::Table(t);
    }
    match item {
        Item::Table(t) => set_in_table(key, t, segs, n),
        Item::ArrayOfTables(a) => match &segs[0] {
            Seg::Index(i) => {
                let len = a.len();
                let t = a.get_mut(*i).ok_or_else(|| {
                    bad(key, format!("index {i} is past the array's {len} tables"))
                })?;
                if segs.len() == 1 {
                    return Err(bad(key, "is a table, not a number"));
                }
                set_in_table(key, t, &segs[1..], n)
            }
            Seg::Field(f) => Err(bad(
                key,
                format!("`{f}` follows an array of tables: give an index, e.g. `[0]`"),
            )),
        },
        Item::Value(v) => set_in_value(key, v, segs, n),
        Item::None => unreachable!("replaced by a table above"),
    }
}

fn set_in_table(key: &str, t: &mut Table, segs: &[Seg], n: Number) -> Result<(), OverrideError> {
    match &segs[0] {
        Seg::Field(f) => {
            let e = t.entry(f).or_insert(Item::None);
            set_in_item(key, e, &segs[1..], n)
        }
        Seg::Index(i) => Err(bad(key, format!("[{i}] indexes a table, not an array"))),
    }
}

/// The scenario text with `key` set to `n`: an existing number is replaced in place (its
/// comment kept); a missing field is added, with the tables on its path. Whether the key is a
/// field of the scenario at all is for the scenario's own validation to say.
pub fn set_number(text: &str, key: &str, n: Number) -> Result<String, OverrideError> {
    let segs = parse_key(key)?;
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| OverrideError::Text(e.to_string()))?;
    set_in_table(key, doc.as_table_mut(), &segs, n)?;
    Ok(doc.to_string())
}

/// The scenario text without the top-level tables `names` (comments and layout of the rest
/// kept): two texts that differ only inside those tables give the same result.
pub fn without_tables(text: &str, names: &[&str]) -> Result<String, OverrideError> {
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| OverrideError::Text(e.to_string()))?;
    for n in names {
        doc.as_table_mut().remove(n);
    }
    Ok(doc.to_string())
}

fn lookup<'a>(v: &'a toml::Value, segs: &[Seg]) -> Option<&'a toml::Value> {
    let mut cur = v;
    for s in segs {
        cur = match s {
            Seg::Field(f) => cur.as_table()?.get(f)?,
            Seg::Index(i) => cur.as_array()?.get(*i)?,
        };
    }
    Some(cur)
}

fn as_number(v: &toml::Value) -> Option<Number> {
    match v {
        toml::Value::Integer(i) => Some(Number::Integer(*i)),
        toml::Value::Float(f) => Some(Number::Float(*f)),
        _ => None,
    }
}

/// The trial sections' defaults as TOML (`[trial]`, `[master]` of the file's kind,
/// `[operator]`, `[policy.*]`, `[log]`): what a file that leaves a field out gets.
fn trial_defaults(file: &toml::Value) -> Option<toml::Value> {
    let impedance = file
        .get("master")
        .and_then(|m| m.get("kind"))
        .and_then(|k| k.as_str())
        == Some("impedance");
    let master = if impedance {
        MasterSection::Impedance(ImpedanceMasterSection::default())
    } else {
        MasterSection::default()
    };
    let mut t = toml::Table::new();
    t.insert(
        "trial".into(),
        toml::Value::try_from(TrialSection::default()).ok()?,
    );
    t.insert("master".into(), toml::Value::try_from(master).ok()?);
    t.insert(
        "operator".into(),
        toml::Value::try_from(OperatorSection::default()).ok()?,
    );
    t.insert(
        "policy".into(),
        toml::Value::try_from(PolicySection::default()).ok()?,
    );
    t.insert(
        "log".into(),
        toml::Value::try_from(LogSection::default()).ok()?,
    );
    Some(toml::Value::Table(t))
}

/// The number at `key` in the scenario text, or else the trial sections' default for it;
/// `None` when neither has a number there (a key the file leaves to a model default outside
/// the trial sections, such as `locomo.rho_m`, or no such key).
pub fn current_number(text: &str, key: &str) -> Result<Option<Number>, OverrideError> {
    let segs = parse_key(key)?;
    let file: toml::Value = toml::from_str(text).map_err(|e| OverrideError::Text(e.to_string()))?;
    if let Some(v) = lookup(&file, &segs) {
        return Ok(as_number(v));
    }
    Ok(trial_defaults(&file)
        .as_ref()
        .and_then(|d| lookup(d, &segs))
        .and_then(as_number))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "# a scenario\nname = \"t\"\n\n[operator]\n# the compliance\ncue_compliance = 0.5 # no published value\n\n[[objects]]\nname = \"bar\"\nposition_m = [0.5, -0.25, 0.02]\n";

    fn check(key: &str, n: Number, expect: Result<&str, &str>) {
        let got = set_number(TEXT, key, n);
        match (got, expect) {
            (Ok(text), Ok(want)) => assert_eq!(text, want, "{key}"),
            (Err(e), Err(want)) => assert!(e.to_string().contains(want), "{key}: {e}"),
            (got, want) => panic!("{key}: got {got:?}, expected {want:?}"),
        }
    }

    #[test]
    fn an_existing_number_is_replaced_in_place_with_its_comments() {
        check(
            "operator.cue_compliance",
            Number::Float(0.25),
            Ok(&TEXT.replace("0.5 #", "0.25 #")),
        );
        check(
            "objects[0].position_m[2]",
            Number::Float(0.05),
            Ok(&TEXT.replace("0.02]", "0.05]")),
        );
    }

    #[test]
    fn a_missing_field_is_added_with_its_tables() {
        let text = set_number(TEXT, "policy.p7.kp_nm_per_rad", Number::Float(8.0)).unwrap();
        assert!(text.starts_with(TEXT), "{text}");
        assert!(
            text.ends_with("[policy.p7]\nkp_nm_per_rad = 8.0\n"),
            "{text}"
        );
        let back: toml::Value = toml::from_str(&text).unwrap();
        assert_eq!(back["policy"]["p7"]["kp_nm_per_rad"].as_float(), Some(8.0));
        let text = set_number(TEXT, "operator.stall_secs", Number::Integer(3)).unwrap();
        let back: toml::Value = toml::from_str(&text).unwrap();
        assert_eq!(back["operator"]["stall_secs"].as_integer(), Some(3));
        assert_eq!(back["operator"]["cue_compliance"].as_float(), Some(0.5));
    }

    #[test]
    fn bad_keys_say_what_is_wrong() {
        check("name", Number::Float(1.0), Err("is a string, not a number"));
        check(
            "operator",
            Number::Float(1.0),
            Err("is a table, not a number"),
        );
        check("objects.name", Number::Float(1.0), Err("give an index"));
        check(
            "objects[3].position_m",
            Number::Float(1.0),
            Err("index 3 is past"),
        );
        check(
            "objects[0].position_m[7]",
            Number::Float(1.0),
            Err("index 7 is past"),
        );
        check(
            "objects[0].position_m.x",
            Number::Float(1.0),
            Err("is a field of an array"),
        );
        check(
            "operator..x",
            Number::Float(1.0),
            Err("is not a field name"),
        );
        check(
            "operator.x[a]",
            Number::Float(1.0),
            Err("is not an array index"),
        );
        check("", Number::Float(1.0), Err("empty key"));
    }

    #[test]
    fn current_numbers_come_from_the_file_then_the_trial_defaults() {
        use graspcue_model::teleop::cue::Hg2Params;
        use graspcue_model::teleop::operator::OperatorParams;
        assert_eq!(
            current_number(TEXT, "operator.cue_compliance").unwrap(),
            Some(Number::Float(0.5))
        );
        assert_eq!(
            current_number(TEXT, "objects[0].position_m[1]").unwrap(),
            Some(Number::Float(-0.25))
        );
        assert_eq!(
            current_number(TEXT, "operator.reaction_delay_secs").unwrap(),
            Some(Number::Float(OperatorParams::default().reaction_delay_secs))
        );
        assert_eq!(
            current_number(TEXT, "policy.p7.kp_nm_per_rad").unwrap(),
            Some(Number::Float(Hg2Params::default().kp_nm_per_rad))
        );
        assert_eq!(current_number(TEXT, "locomo.rho_m").unwrap(), None);
        assert_eq!(current_number(TEXT, "operator.nonsense").unwrap(), None);
    }

    #[test]
    fn texts_that_differ_only_in_removed_tables_agree() {
        let a = set_number(TEXT, "operator.cue_compliance", Number::Float(0.1)).unwrap();
        let b = set_number(TEXT, "policy.p7.kp_nm_per_rad", Number::Float(2.0)).unwrap();
        let strip = |t: &str| without_tables(t, &["operator", "policy"]).unwrap();
        assert_eq!(strip(&a), strip(&b));
        assert_eq!(strip(&a), strip(TEXT));
        assert!(!strip(TEXT).contains("cue_compliance"));
        let moved = set_number(TEXT, "objects[0].position_m[2]", Number::Float(0.05)).unwrap();
        assert_ne!(strip(&moved), strip(TEXT));
    }

    #[test]
    fn floats_print_so_that_they_read_back() {
        for x in [0.1, 1.0 / 3.0, 2.0, 1e-7, -0.25] {
            let s = Number::Float(x).to_string();
            assert_eq!(s.parse::<f64>().unwrap(), x);
        }
        assert_eq!(Number::Integer(3).to_string(), "3");
    }

    /// Every numeric leaf of a TOML value, by path, sorted.
    fn leaves(v: &toml::Value, prefix: &str, out: &mut Vec<(String, Number)>) {
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    let p = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    leaves(v, &p, out);
                }
            }
            v => {
                if let Some(n) = as_number(v) {
                    out.push((prefix.to_string(), n));
                }
            }
        }
    }

    /// The trial sections of a loaded scenario as TOML, defaults filled in.
    fn sections(s: &crate::scenario::Scenario) -> Vec<(String, Number)> {
        let f = &s.file;
        let mut t = toml::Table::new();
        let mut put = |k: &str, v: toml::Value| {
            t.insert(k.into(), v);
        };
        put(
            "trial",
            toml::Value::try_from(f.trial.clone().unwrap_or_default()).unwrap(),
        );
        put(
            "master",
            toml::Value::try_from(f.master.clone().unwrap_or_default()).unwrap(),
        );
        put(
            "operator",
            toml::Value::try_from(f.operator.clone().unwrap_or_default()).unwrap(),
        );
        put(
            "policy",
            toml::Value::try_from(f.policy.clone().unwrap_or_default()).unwrap(),
        );
        put(
            "log",
            toml::Value::try_from(f.log.clone().unwrap_or_default()).unwrap(),
        );
        let mut out = Vec::new();
        leaves(&toml::Value::Table(t), "", &mut out);
        out
    }

    /// For every trial section (`[trial]`, `[master]` of both kinds, `[operator]`,
    /// `[policy.p7]`, `[policy.hg1]`, `[policy.guide]`, `[log]`): an empty table is the
    /// defaults; setting any one numeric field to the value it has changes no model value (the
    /// class of bug where `[policy.guide] hysteresis = 0.15`, the default, set P9's cost weight
    /// to 0); setting it to another value changes that field only in the file's sections, and
    /// changes the trial's model values.
    #[test]
    fn every_trial_section_field_sets_that_field_alone() {
        use crate::scenario::Scenario;
        use std::path::Path;
        const TASK2: &str = include_str!("../../datasets/scenarios/task2.toml");
        for master in ["", "\n[master]\nkind = \"impedance\"\n"] {
            let text = format!("{TASK2}{master}");
            let load = |t: &str| Scenario::from_text(Path::new("task2.toml"), t);
            let base = load(&text).unwrap();
            let empty = format!(
                "{text}\n[trial]\n[policy.p7]\n[policy.hg1]\n[policy.guide]\n[log]\n{}",
                if master.is_empty() { "[master]\n" } else { "" }
            );
            assert_eq!(
                load(&empty).unwrap().trial,
                base.trial,
                "empty tables {master:?}"
            );
            let before = sections(&base);
            let mut n = 0;
            for (key, value) in &before {
                // The field set to the value it has: nothing changes (the P9 bug: a table that
                // named a field at its default set another field).
                let same = load(&set_number(&text, key, *value).unwrap()).unwrap();
                assert_eq!(same.trial, base.trial, "{key} = {value} (its own value)");
                let changed = match value {
                    Number::Integer(i) => Number::Integer(i + 1),
                    Number::Float(f) if *f > 0.0 => Number::Float(f * 0.9),
                    Number::Float(_) => Number::Float(0.1),
                };
                let edited = set_number(&text, key, changed).unwrap();
                let s = load(&edited).unwrap_or_else(|e| panic!("{key} = {changed}: {e}"));
                let after = sections(&s);
                let diff: Vec<&String> = before
                    .iter()
                    .zip(&after)
                    .filter(|(a, b)| a != b)
                    .map(|(a, _)| &a.0)
                    .collect();
                assert_eq!(diff, [key], "{key} = {changed}");
                assert_ne!(
                    s.trial, base.trial,
                    "{key} = {changed} changed no model value"
                );
                n += 1;
            }
            assert!(n > 60, "only {n} fields");
        }
    }
}
