//! The metadata records and attachments of two logs: the i-th record (attachment) of a name in
//! A against the i-th of that name in B.

use super::fields::{bytes_text, string_text};
use super::plan::Sink;
use super::{Difference, DifferenceKind, ABSENT};
use graspcue_log::mcap_read::{AttachmentRecord, MetadataRecord};
use std::collections::{BTreeMap, BTreeSet};

fn group_by_name<'a, T>(
    items: &'a [T],
    name: impl Fn(&T) -> &str,
) -> BTreeMap<&'a str, Vec<&'a T>> {
    let mut m: BTreeMap<&str, Vec<&T>> = BTreeMap::new();
    for it in items {
        m.entry(name(it)).or_default().push(it);
    }
    m
}

pub(super) fn compare_metadata(
    a: &[MetadataRecord],
    b: &[MetadataRecord],
    sink: &mut Sink,
) -> (u64, u64) {
    let ga = group_by_name(a, |m| m.name.as_str());
    let gb = group_by_name(b, |m| m.name.as_str());
    let names: BTreeSet<&str> = ga.keys().chain(gb.keys()).copied().collect();
    let (mut compared, mut differing) = (0u64, 0u64);
    let diff = |path: String, a: String, b: String| Difference {
        kind: DifferenceKind::Metadata,
        topic: String::new(),
        log_time_nanos: None,
        path,
        a,
        b,
    };
    for name in names {
        let ra = ga.get(name).map(Vec::as_slice).unwrap_or(&[]);
        let rb = gb.get(name).map(Vec::as_slice).unwrap_or(&[]);
        if ra.len() != rb.len() {
            sink.file(diff(
                format!("{name}.<records>"),
                ra.len().to_string(),
                rb.len().to_string(),
            ));
        }
        for (x, y) in ra.iter().zip(rb) {
            compared += 1;
            let keys: BTreeSet<&String> = x.entries.keys().chain(y.entries.keys()).collect();
            let mut differs = false;
            for k in keys {
                let (va, vb) = (x.entries.get(k), y.entries.get(k));
                if va != vb {
                    differs = true;
                    let show = |v: Option<&String>, o: Option<&String>| match v {
                        Some(v) => string_text(v, o.map(String::as_str)),
                        None => ABSENT.to_owned(),
                    };
                    sink.file(diff(format!("{name}.{k}"), show(va, vb), show(vb, va)));
                }
            }
            if differs {
                differing += 1;
            }
        }
    }
    (compared, differing)
}

pub(super) fn compare_attachments(
    a: &[AttachmentRecord],
    b: &[AttachmentRecord],
    sink: &mut Sink,
) -> (u64, u64) {
    let ga = group_by_name(a, |m| m.name.as_str());
    let gb = group_by_name(b, |m| m.name.as_str());
    let names: BTreeSet<&str> = ga.keys().chain(gb.keys()).copied().collect();
    let (mut compared, mut differing) = (0u64, 0u64);
    let diff = |path: String, a: String, b: String| Difference {
        kind: DifferenceKind::Attachment,
        topic: String::new(),
        log_time_nanos: None,
        path,
        a,
        b,
    };
    for name in names {
        let ra = ga.get(name).map(Vec::as_slice).unwrap_or(&[]);
        let rb = gb.get(name).map(Vec::as_slice).unwrap_or(&[]);
        if ra.len() != rb.len() {
            sink.file(diff(
                format!("{name}.<count>"),
                ra.len().to_string(),
                rb.len().to_string(),
            ));
        }
        for (x, y) in ra.iter().zip(rb) {
            compared += 1;
            let mut differs = false;
            if x.media_type != y.media_type {
                differs = true;
                sink.file(diff(
                    format!("{name}.media_type"),
                    format!("{:?}", x.media_type),
                    format!("{:?}", y.media_type),
                ));
            }
            if x.data != y.data {
                differs = true;
                let at = x
                    .data
                    .iter()
                    .zip(&y.data)
                    .position(|(p, q)| p != q)
                    .unwrap_or_else(|| x.data.len().min(y.data.len()));
                sink.file(diff(
                    format!("{name}.data"),
                    format!("{} (first difference at byte {at})", bytes_text(&x.data)),
                    bytes_text(&y.data),
                ));
            }
            if differs {
                differing += 1;
            }
        }
    }
    (compared, differing)
}
