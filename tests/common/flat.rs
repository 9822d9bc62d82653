//! One message as a flat map of leaf fields, from our decoder or from another reader's JSON,
//! so a test compares them exactly. Shared by `log/tests/python_decode.rs` (every message type)
//! and `tests/clients.rs` (every kind of log, Python and Foxglove).
//!
//! The other reader's JSON encodes floats as the hex of their little-endian IEEE 754 double
//! (`{"$f64": "..."}`, a float32 widened exactly), byte blobs (`uint8[]`) as hex
//! (`{"$bytes": "..."}`), integers as JSON numbers or as decimal strings (`{"$int": "..."}`,
//! for readers whose 64-bit integers do not fit a JSON number), and every array adds a
//! `<path>.len` entry as our field visitor does.
#![allow(dead_code)]

use std::collections::BTreeMap;

use graspcue_log::fields::{field_list, FieldValue};
use graspcue_log::msgs::Decoded;
use serde_json::Value;

/// One leaf value.
#[derive(Debug, Clone, PartialEq)]
pub enum Flat {
    Bool(bool),
    Int(i128),
    /// The bits of an `f64` (exact comparison, NaN included).
    F64(u64),
    Str(String),
    Bytes(Vec<u8>),
}

pub fn hex(s: &str) -> Vec<u8> {
    (0..s.len() / 2)
        .map(|i| u8::from_str_radix(&s[2 * i..2 * i + 2], 16).expect("hex"))
        .collect()
}

/// The leaves of another reader's JSON message, by path (`header.stamp.sec`, `name[2]`).
pub fn flatten(v: &Value) -> BTreeMap<String, Flat> {
    let mut out = BTreeMap::new();
    flatten_into(v, &mut String::new(), &mut out);
    out
}

fn flatten_into(v: &Value, path: &mut String, out: &mut BTreeMap<String, Flat>) {
    match v {
        Value::Object(m) if m.contains_key("$bytes") => {
            out.insert(
                path.clone(),
                Flat::Bytes(hex(m["$bytes"].as_str().unwrap())),
            );
        }
        Value::Object(m) if m.contains_key("$f64") => {
            let b = hex(m["$f64"].as_str().unwrap());
            let bits = u64::from_le_bytes(b.try_into().unwrap());
            out.insert(path.clone(), Flat::F64(bits));
        }
        Value::Object(m) if m.contains_key("$int") => {
            let i: i128 = m["$int"]
                .as_str()
                .unwrap()
                .parse()
                .expect("decimal integer");
            out.insert(path.clone(), Flat::Int(i));
        }
        Value::Object(m) => {
            for (k, x) in m {
                let base = path.len();
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(k);
                flatten_into(x, path, out);
                path.truncate(base);
            }
        }
        Value::Array(a) => {
            let base = path.len();
            path.push_str(".len");
            out.insert(path.clone(), Flat::Int(a.len() as i128));
            path.truncate(base);
            for (i, x) in a.iter().enumerate() {
                path.push_str(&format!("[{i}]"));
                flatten_into(x, path, out);
                path.truncate(base);
            }
        }
        Value::Bool(b) => {
            out.insert(path.clone(), Flat::Bool(*b));
        }
        Value::Number(n) => {
            let i = n
                .as_i64()
                .map(i128::from)
                .or_else(|| n.as_u64().map(i128::from))
                .expect("integer");
            out.insert(path.clone(), Flat::Int(i));
        }
        Value::String(s) => {
            out.insert(path.clone(), Flat::Str(s.clone()));
        }
        Value::Null => panic!("null at {path}"),
    }
}

/// Our decoder's leaves of a message, by the same paths.
pub fn ours(d: &Decoded) -> BTreeMap<String, Flat> {
    field_list(d)
        .into_iter()
        .map(|(p, v)| {
            let f = match v {
                FieldValue::Bool(b) => Flat::Bool(b),
                FieldValue::Int(i) => Flat::Int(i128::from(i)),
                FieldValue::UInt(u) => Flat::Int(i128::from(u)),
                FieldValue::F32(x) => Flat::F64(f64::from(x).to_bits()),
                FieldValue::F64(x) => Flat::F64(x.to_bits()),
                FieldValue::Str(s) => Flat::Str(s.to_owned()),
                FieldValue::Bytes(b) => Flat::Bytes(b.to_vec()),
                FieldValue::Len(n) => Flat::Int(n as i128),
            };
            (p, f)
        })
        .collect()
}

/// The first difference between two flat messages (`None` when equal): a missing, extra or
/// different field, named by path.
pub fn first_difference(
    ours: &BTreeMap<String, Flat>,
    theirs: &BTreeMap<String, Flat>,
) -> Option<String> {
    for (k, v) in ours {
        match theirs.get(k) {
            None => return Some(format!("field {k} missing in theirs")),
            Some(t) if t != v => return Some(format!("field {k}: ours {v:?}, theirs {t:?}")),
            _ => {}
        }
    }
    theirs
        .keys()
        .find(|k| !ours.contains_key(*k))
        .map(|k| format!("field {k} only in theirs"))
}
