//! One message pair, field by field: equal bytes are equal; otherwise both sides are decoded by
//! schema name and their leaves compared through the field visitor (floats within the
//! tolerance, NaN equal to NaN; everything else exactly); unknown schemas as bytes.

use super::plan::Side;
use super::ABSENT;
use graspcue_log::dump::format_time;
use graspcue_log::fields::{field_list, FieldValue};
use graspcue_log::mcap_read::MessageRef;
use graspcue_log::LogError;
use std::collections::HashMap;

/// Longest string value shown whole in a difference; longer ones are shown as an excerpt
/// around the first differing character, with their length.
const MAX_SHOWN_CHARS: usize = 80;

/// What one side's payload is, for comparison.
enum Content<'a> {
    Decoded(graspcue_log::msgs::Decoded),
    /// Unknown schema: compared as bytes.
    Raw(&'a [u8]),
    /// Known schema, payload does not decode.
    Error(String),
}

fn content<'a>(side: &Side<'_>, m: &MessageRef<'a>) -> Content<'a> {
    match side.decode(m) {
        Ok(d) => Content::Decoded(d),
        Err(LogError::UnknownSchema { .. }) => Content::Raw(m.data),
        Err(e) => Content::Error(e.to_string()),
    }
}

pub(super) fn bytes_text(b: &[u8]) -> String {
    format!("bytes(len={},crc32={:08x})", b.len(), crc32fast::hash(b))
}

/// Compares one message pair; pushes `(path, a, b)` for each difference.
pub(super) fn compare_message(
    la: &Side<'_>,
    a: &MessageRef<'_>,
    lb: &Side<'_>,
    b: &MessageRef<'_>,
    tolerance: f64,
    out: &mut Vec<(String, String, String)>,
    max_err: &mut f64,
) {
    if a.log_time != b.log_time {
        out.push((
            "<log_time>".into(),
            format!("{} s", format_time(a.log_time)),
            format!("{} s", format_time(b.log_time)),
        ));
    }
    if a.data == b.data {
        return;
    }
    match (content(la, a), content(lb, b)) {
        (Content::Decoded(x), Content::Decoded(y)) => {
            compare_fields(&x, &y, tolerance, out, max_err)
        }
        (Content::Raw(x), Content::Raw(y)) => {
            out.push(("<payload>".into(), bytes_text(x), bytes_text(y)));
        }
        (x, y) => {
            let show = |c: &Content<'_>, m: &MessageRef<'_>| match c {
                Content::Decoded(_) => format!("decodes ({})", bytes_text(m.data)),
                Content::Raw(r) => bytes_text(r),
                Content::Error(e) => format!("decode error: {e}"),
            };
            out.push(("<payload>".into(), show(&x, a), show(&y, b)));
        }
    }
}

pub(super) fn compare_fields(
    x: &graspcue_log::msgs::Decoded,
    y: &graspcue_log::msgs::Decoded,
    tolerance: f64,
    out: &mut Vec<(String, String, String)>,
    max_err: &mut f64,
) {
    let fa = field_list(x);
    let fb = field_list(y);
    let aligned = fa.len() == fb.len() && fa.iter().zip(&fb).all(|(p, q)| p.0 == q.0);
    if aligned {
        for ((path, va), (_, vb)) in fa.iter().zip(&fb) {
            if !values_equal(*va, *vb, tolerance, max_err) {
                out.push((
                    path.clone(),
                    value_text(*va, Some(*vb)),
                    value_text(*vb, Some(*va)),
                ));
            }
        }
        return;
    }
    // Arrays of different lengths: compare the common paths; the length entries say why the
    // others are missing, so they are listed only when no length differs.
    let index_b: HashMap<&str, FieldValue<'_>> = fb.iter().map(|(p, v)| (p.as_str(), *v)).collect();
    let index_a: HashMap<&str, FieldValue<'_>> = fa.iter().map(|(p, v)| (p.as_str(), *v)).collect();
    let mut any_len = false;
    let mut only: Vec<(String, String, String)> = Vec::new();
    for (path, va) in &fa {
        match index_b.get(path.as_str()) {
            Some(vb) => {
                if !values_equal(*va, *vb, tolerance, max_err) {
                    any_len |= matches!(va, FieldValue::Len(_));
                    out.push((
                        path.clone(),
                        value_text(*va, Some(*vb)),
                        value_text(*vb, Some(*va)),
                    ));
                }
            }
            None => only.push((path.clone(), value_text(*va, None), ABSENT.into())),
        }
    }
    for (path, vb) in &fb {
        if !index_a.contains_key(path.as_str()) {
            only.push((path.clone(), ABSENT.into(), value_text(*vb, None)));
        }
    }
    if !any_len {
        out.extend(only);
    }
}

fn as_float(v: FieldValue<'_>) -> Option<f64> {
    match v {
        FieldValue::F32(x) => Some(f64::from(x)),
        FieldValue::F64(x) => Some(x),
        _ => None,
    }
}

fn values_equal(a: FieldValue<'_>, b: FieldValue<'_>, tolerance: f64, max_err: &mut f64) -> bool {
    if let (Some(x), Some(y)) = (as_float(a), as_float(b)) {
        if x == y || (x.is_nan() && y.is_nan()) {
            return true;
        }
        let d = (x - y).abs();
        let d = if d.is_nan() { f64::INFINITY } else { d };
        *max_err = max_err.max(d);
        return d <= tolerance;
    }
    match (a, b) {
        (FieldValue::Bool(x), FieldValue::Bool(y)) => x == y,
        (FieldValue::Int(x), FieldValue::Int(y)) => x == y,
        (FieldValue::UInt(x), FieldValue::UInt(y)) => x == y,
        (FieldValue::Str(x), FieldValue::Str(y)) => x == y,
        (FieldValue::Bytes(x), FieldValue::Bytes(y)) => x == y,
        (FieldValue::Len(x), FieldValue::Len(y)) => x == y,
        _ => false,
    }
}

/// A value as shown in a difference: floats at full precision (shortest round-trip form),
/// long strings as an excerpt around their first difference from `other`.
fn value_text(v: FieldValue<'_>, other: Option<FieldValue<'_>>) -> String {
    match v {
        FieldValue::F32(x) => format!("{x:?}"),
        FieldValue::F64(x) => format!("{x:?}"),
        FieldValue::Str(s) => {
            let other = match other {
                Some(FieldValue::Str(o)) => Some(o),
                _ => None,
            };
            string_text(s, other)
        }
        FieldValue::Bytes(b) => bytes_text(b),
        FieldValue::Len(n) => format!("len {n}"),
        other => other.to_string(),
    }
}

/// A string quoted, or for a long one an excerpt around its first difference from `other`
/// with its length in characters.
pub(super) fn string_text(s: &str, other: Option<&str>) -> String {
    let n = s.chars().count();
    if n <= MAX_SHOWN_CHARS {
        return format!("{s:?}");
    }
    let at = other
        .map(|o| {
            s.chars()
                .zip(o.chars())
                .position(|(p, q)| p != q)
                .unwrap_or_else(|| n.min(o.chars().count()))
        })
        .unwrap_or(0);
    let start = at.saturating_sub(20);
    let excerpt: String = s.chars().skip(start).take(60).collect();
    format!(
        "{}{:?}{} ({n} chars, first difference at char {at})",
        if start > 0 { "…" } else { "" },
        excerpt,
        if start + 60 < n { "…" } else { "" },
    )
}
