//! Field visitor: every message lists its leaf fields as `(path, value)` pairs in definition order.
//!
//! Paths use the ROS field names: `header.stamp.sec`, `poses[2].position.x`. Every array or
//! sequence also yields a `<path>.len` entry (so an empty sequence is visible), except `uint8[]`
//! byte blobs, which yield one [`FieldValue::Bytes`]. The canonical text dump
//! ([`crate::dump`]) and the cross-language test (Python `mcap-ros2-support`) are both built on
//! this list, so field order and naming are deterministic.

use std::fmt;

/// One leaf value of a message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FieldValue<'a> {
    /// `bool`.
    Bool(bool),
    /// Signed integers (`int8` … `int64`).
    Int(i64),
    /// Unsigned integers (`uint8` … `uint64`).
    UInt(u64),
    /// `float32`.
    F32(f32),
    /// `float64`.
    F64(f64),
    /// `string`.
    Str(&'a str),
    /// `uint8[]` byte blob.
    Bytes(&'a [u8]),
    /// Number of elements of an array or sequence (the `<path>.len` entry).
    Len(usize),
}

/// Formats a float at 6 decimals, with `-0.000000` normalised to `0.000000`, `nan`, `inf`,
/// `-inf`. The canonical float format of the text dump.
pub fn format_float(v: f64) -> String {
    if v.is_nan() {
        return "nan".to_owned();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf" } else { "-inf" }.to_owned();
    }
    let s = format!("{v:.6}");
    if s.starts_with('-') && s[1..].bytes().all(|b| b == b'0' || b == b'.') {
        s[1..].to_owned()
    } else {
        s
    }
}

impl fmt::Display for FieldValue<'_> {
    /// The canonical text form used by the dump.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FieldValue::Bool(b) => write!(f, "{b}"),
            FieldValue::Int(i) => write!(f, "{i}"),
            FieldValue::UInt(u) => write!(f, "{u}"),
            FieldValue::F32(x) => f.write_str(&format_float(f64::from(*x))),
            FieldValue::F64(x) => f.write_str(&format_float(*x)),
            FieldValue::Str(s) => write!(f, "{s:?}"),
            FieldValue::Bytes(b) => {
                write!(f, "bytes(len={},crc32={:08x})", b.len(), crc32fast::hash(b))
            }
            FieldValue::Len(n) => write!(f, "{n}"),
        }
    }
}

/// A value that can list its leaf fields.
pub trait Fields {
    /// Calls `f(path, value)` for every leaf, `path` being `prefix` extended by the field names.
    fn visit<'a>(&'a self, path: &mut String, f: &mut dyn FnMut(&str, FieldValue<'a>));

    /// Visits the elements of an array or sequence at `path`. Overridden for `u8` (one blob).
    fn visit_slice<'a>(
        items: &'a [Self],
        path: &mut String,
        f: &mut dyn FnMut(&str, FieldValue<'a>),
    ) where
        Self: Sized,
    {
        let base = path.len();
        path.push_str(".len");
        f(path, FieldValue::Len(items.len()));
        path.truncate(base);
        for (i, item) in items.iter().enumerate() {
            use std::fmt::Write as _;
            let _ = write!(path, "[{i}]");
            item.visit(path, f);
            path.truncate(base);
        }
    }
}

/// All leaf fields of `value` as `(path, value)` pairs, in definition order.
pub fn field_list<T: Fields + ?Sized>(value: &T) -> Vec<(String, FieldValue<'_>)> {
    let mut out = Vec::new();
    let mut path = String::new();
    value.visit(&mut path, &mut |p, v| out.push((p.to_owned(), v)));
    out
}

/// Pushes `.name` (or `name` at the top) on `path`, runs `g`, and restores `path`.
pub fn visit_field<'a, T: Fields + ?Sized>(
    value: &'a T,
    name: &str,
    path: &mut String,
    f: &mut dyn FnMut(&str, FieldValue<'a>),
) {
    let base = path.len();
    if !path.is_empty() {
        path.push('.');
    }
    path.push_str(name.strip_prefix("r#").unwrap_or(name));
    value.visit(path, f);
    path.truncate(base);
}

macro_rules! leaf {
    ($t:ty, $v:ident, $conv:expr) => {
        impl Fields for $t {
            fn visit<'a>(&'a self, path: &mut String, f: &mut dyn FnMut(&str, FieldValue<'a>)) {
                #[allow(clippy::redundant_closure_call)]
                f(path, FieldValue::$v(($conv)(*self)))
            }
        }
    };
}

leaf!(bool, Bool, |x| x);
leaf!(i8, Int, i64::from);
leaf!(i16, Int, i64::from);
leaf!(i32, Int, i64::from);
leaf!(i64, Int, |x| x);
leaf!(u16, UInt, u64::from);
leaf!(u32, UInt, u64::from);
leaf!(u64, UInt, |x| x);
leaf!(f32, F32, |x| x);
leaf!(f64, F64, |x| x);

impl Fields for u8 {
    fn visit<'a>(&'a self, path: &mut String, f: &mut dyn FnMut(&str, FieldValue<'a>)) {
        f(path, FieldValue::UInt(u64::from(*self)))
    }
    fn visit_slice<'a>(
        items: &'a [Self],
        path: &mut String,
        f: &mut dyn FnMut(&str, FieldValue<'a>),
    ) {
        f(path, FieldValue::Bytes(items))
    }
}

impl Fields for String {
    fn visit<'a>(&'a self, path: &mut String, f: &mut dyn FnMut(&str, FieldValue<'a>)) {
        f(path, FieldValue::Str(self))
    }
}

impl<T: Fields> Fields for Vec<T> {
    fn visit<'a>(&'a self, path: &mut String, f: &mut dyn FnMut(&str, FieldValue<'a>)) {
        T::visit_slice(self, path, f)
    }
}

impl<T: Fields, const N: usize> Fields for [T; N] {
    fn visit<'a>(&'a self, path: &mut String, f: &mut dyn FnMut(&str, FieldValue<'a>)) {
        T::visit_slice(self, path, f)
    }
}
