//! CDR encoding: round trips of every message type, a hand-derived byte layout, alignment edge
//! cases, and typed errors (never panics) on truncated or malformed payloads.

mod common;

use graspcue_log::cdr::{self, CdrErrorKind, CdrReader, CdrWriter};
use graspcue_log::fields::{field_list, FieldValue};
use graspcue_log::msgs::*;
use rand::Rng;

#[test]
fn every_type_round_trips() {
    let samples = common::samples(1);
    // Every type of `Decoded` has at least one sample.
    for name in ALL_TYPE_NAMES {
        assert!(
            samples.iter().any(|s| s.type_name() == *name),
            "no sample of {name}"
        );
    }
    for s in &samples {
        let bytes = s.encode().expect("encode");
        assert_eq!(&bytes[..4], &[0x00, 0x01, 0x00, 0x00], "{}", s.type_name());
        let back = Decoded::decode(s.type_name(), &bytes)
            .expect("known type")
            .unwrap_or_else(|e| panic!("{}: {e}", s.type_name()));
        assert_eq!(&back, s, "{}", s.type_name());
        assert_eq!(
            back.encode().unwrap(),
            bytes,
            "{}: re-encoding differs",
            s.type_name()
        );
    }
}

#[test]
fn every_truncation_is_a_typed_error() {
    for s in common::samples(2) {
        let bytes = s.encode().unwrap();
        for cut in 0..bytes.len() {
            match Decoded::decode(s.type_name(), &bytes[..cut]) {
                Some(Err(e)) => {
                    assert!(
                        matches!(
                            e.kind,
                            CdrErrorKind::UnexpectedEnd { .. } | CdrErrorKind::MissingHeader { .. }
                        ),
                        "{} cut at {cut}: {e}",
                        s.type_name()
                    );
                    assert!(
                        e.offset <= cut,
                        "{} cut at {cut}: offset {}",
                        s.type_name(),
                        e.offset
                    );
                }
                other => panic!(
                    "{} cut at {cut} of {}: {other:?}",
                    s.type_name(),
                    bytes.len()
                ),
            }
        }
    }
}

#[test]
fn random_bytes_never_panic() {
    let mut rng = common::rng(3);
    for s in common::samples(3) {
        let good = s.encode().unwrap();
        for _ in 0..200 {
            let mut bytes = good.clone();
            let flips = rng.random_range(1..4);
            for _ in 0..flips {
                let i = rng.random_range(0..bytes.len());
                bytes[i] ^= rng.random_range(1..=255u8);
            }
            // Any outcome but a panic is fine.
            let _ = Decoded::decode(s.type_name(), &bytes);
        }
        let noise: Vec<u8> = (0..rng.random_range(0..300))
            .map(|_| rng.random())
            .collect();
        let _ = Decoded::decode(s.type_name(), &noise);
    }
}

/// `sensor_msgs/PointField { name: "x", offset: 4, datatype: FLOAT32 (7), count: 1 }`, laid out
/// by hand from the CDR rules. Offsets in the comments count from the first byte after the
/// 4-byte encapsulation header, which is where alignment is measured from.
#[test]
fn point_field_bytes_match_the_hand_derived_layout() {
    let msg = PointField {
        name: "x".into(),
        offset: 4,
        datatype: PointField::FLOAT32,
        count: 1,
    };
    let expected: Vec<u8> = vec![
        0x00, 0x01, 0x00, 0x00, // encapsulation: CDR little endian, no options
        0x02, 0x00, 0x00, 0x00, // body 0..4: string length 2 = "x" + NUL
        b'x', 0x00, // body 4..6: the bytes and the NUL
        0x00, 0x00, // body 6..8: padding, the next uint32 must start at a multiple of 4
        0x04, 0x00, 0x00, 0x00, // body 8..12: offset = 4
        0x07, // body 12: datatype = 7 (uint8, no alignment)
        0x00, 0x00, 0x00, // body 13..16: padding to 16 for the uint32
        0x01, 0x00, 0x00, 0x00, // body 16..20: count = 1
    ];
    assert_eq!(msg.encode().unwrap(), expected);
    assert_eq!(PointField::decode(&expected).unwrap(), msg);

    // The same message big endian (representation 00 00) decodes too.
    let be: Vec<u8> = vec![
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x02, b'x', 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x04, 0x07, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x01,
    ];
    assert_eq!(PointField::decode(&be).unwrap(), msg);
}

/// A `uint8` followed by a `float64`: `Cue.zone` then `Cue.f`. With an empty frame id and
/// policy "P7": stamp 0..8, frame_id length 8..12 and NUL 12, policy at 16 (aligned) .. 23,
/// cue_raw at 24 (aligned to 8) .. 72, cue_shaped .. 120, informative torques .. 176, zone at
/// 176, seven padding bytes, `f` at 184.
#[test]
fn u8_then_f64_is_padded_to_eight() {
    let cue = Cue {
        policy: "P7".into(),
        zone: Cue::ZONE_GUIDED,
        f: 0.75,
        ..Cue::default()
    };
    let b = cue.encode().unwrap();
    let body = &b[4..];
    assert_eq!(&body[12..13], &[0]);
    assert_eq!(&body[16..20], &3u32.to_le_bytes());
    assert_eq!(&body[20..23], b"P7\0");
    assert_eq!(&body[23..24], &[0], "padding before cue_raw");
    assert_eq!(body[176], Cue::ZONE_GUIDED);
    assert_eq!(&body[177..184], &[0; 7], "padding between zone and f");
    assert_eq!(&body[184..192], &0.75f64.to_le_bytes());
    // alpha, d_e, d_u (8 each), then target_grasp (int32, aligned) at 216, the empty
    // q_desired_rad's length (uint32) at 220, saturation (float64, 224 is aligned) at 224.
    assert_eq!(&body[220..224], &0u32.to_le_bytes());
    assert_eq!(&body[224..232], &0.0f64.to_le_bytes());
    assert_eq!(body.len(), 192 + 24 + 4 + 4 + 8);
    assert_eq!(Cue::decode(&b).unwrap(), cue);

    // A cut inside the padding is reported on the field that needed it.
    let e = Cue::decode(&b[..4 + 180]).unwrap_err();
    assert_eq!(e.field, "f");
    assert!(matches!(e.kind, CdrErrorKind::UnexpectedEnd { .. }), "{e}");
}

/// bool then sequence count, string then f64, and the writer's own alignment primitive.
#[test]
fn writer_and_reader_align_from_the_body_start() {
    let mut w = CdrWriter::new();
    w.write_bool(true); // 0
    w.write_u16(0x0102); // 2..4
    w.write_u8(9); // 4
    w.write_u64(7); // 8..16
    w.write_string("ab"); // 16..20 len, 20..23
    w.write_f32(1.5); // 24..28
    w.write_i8(-1); // 28
    w.write_f64(-2.0); // 32..40
    let b = w.finish().unwrap();
    assert_eq!(b.len(), 4 + 40);
    assert_eq!(&b[4..8], &[1, 0, 2, 1]);
    let mut r = CdrReader::new(&b).unwrap();
    assert!(r.read_bool().unwrap());
    assert_eq!(r.read_u16().unwrap(), 0x0102);
    assert_eq!(r.read_u8().unwrap(), 9);
    assert_eq!(r.read_u64().unwrap(), 7);
    assert_eq!(r.read_string().unwrap(), "ab");
    assert_eq!(r.read_f32().unwrap(), 1.5);
    assert_eq!(r.read_i8().unwrap(), -1);
    assert_eq!(r.read_f64().unwrap(), -2.0);
    assert_eq!(r.remaining(), 0);
}

#[test]
fn nested_errors_name_the_field_path() {
    let r = &mut common::rng(4);
    let pa = PoseArray {
        header: common::header(r, "w"),
        poses: (0..3).map(|_| common::pose(r)).collect(),
    };
    let b = pa.encode().unwrap();
    // Cut in the middle of the last double: poses[2].orientation.w.
    let e = PoseArray::decode(&b[..b.len() - 3]).unwrap_err();
    assert_eq!(e.field, "poses[2].orientation.w", "{e}");
    assert!(e.to_string().contains("poses[2].orientation.w"));

    // Marker.type is a raw identifier in Rust but `type` on the wire and in paths.
    let m = Marker::default();
    let b = m.encode().unwrap();
    // header: stamp 8, frame_id 4+1 -> 13, ns at 16: 4+1 -> 21, id at 24, type at 28.
    let e = Marker::decode(&b[..4 + 30]).unwrap_err();
    assert_eq!(e.field, "type");
    assert!(field_list(&m).iter().any(|(p, _)| p == "type"));
}

#[test]
fn malformed_values_are_typed_errors() {
    // Bad encapsulation.
    let e = StringMsg::decode(&[0x00, 0x02, 0, 0, 1, 0, 0, 0, 0]).unwrap_err();
    assert!(
        matches!(e.kind, CdrErrorKind::UnsupportedEncapsulation { .. }),
        "{e}"
    );
    let e = StringMsg::decode(&[0x00, 0x01]).unwrap_err();
    assert!(
        matches!(e.kind, CdrErrorKind::MissingHeader { len: 2 }),
        "{e}"
    );
    // String without its NUL.
    let e = StringMsg::decode(&[0, 1, 0, 0, 2, 0, 0, 0, b'a', b'b']).unwrap_err();
    assert_eq!(e.kind, CdrErrorKind::StringNotTerminated);
    assert_eq!(e.field, "data");
    // Invalid UTF-8.
    let e = StringMsg::decode(&[0, 1, 0, 0, 2, 0, 0, 0, 0xff, 0]).unwrap_err();
    assert_eq!(e.kind, CdrErrorKind::InvalidUtf8);
    // Zero string length is read as empty (some DDS implementations write it).
    assert_eq!(
        StringMsg::decode(&[0, 1, 0, 0, 0, 0, 0, 0]).unwrap().data,
        ""
    );
    // A bool byte of 2.
    let mut b = GraspCandidate::default().encode().unwrap();
    let n = b.len();
    b[n - 1] = 2;
    let e = GraspCandidate::decode(&b).unwrap_err();
    assert_eq!(e.kind, CdrErrorKind::InvalidBool(2));
    assert_eq!(e.field, "selected");
    // A sequence count far beyond the payload fails fast instead of allocating.
    let mut b = Float64MultiArray::default().encode().unwrap();
    b[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
    let e = Float64MultiArray::decode(&b).unwrap_err();
    assert!(matches!(e.kind, CdrErrorKind::UnexpectedEnd { .. }), "{e}");
    assert_eq!(e.field, "layout.dim");
}

#[test]
fn non_finite_floats_round_trip_bit_exactly() {
    let msg =
        Float64MultiArray::series("x", vec![f64::NAN, f64::INFINITY, -0.0, f64::NEG_INFINITY]);
    let back = Float64MultiArray::decode(&msg.encode().unwrap()).unwrap();
    let bits = |m: &Float64MultiArray| m.data.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&back), bits(&msg));
    let c = ColorRGBA {
        r: f32::NAN,
        g: -0.0,
        b: 1.0,
        a: f32::MIN_POSITIVE,
    };
    let back = ColorRGBA::decode(&c.encode().unwrap()).unwrap();
    assert_eq!(back.r.to_bits(), c.r.to_bits());
    assert_eq!(back.g.to_bits(), c.g.to_bits());
}

#[test]
fn field_list_is_in_definition_order_with_lengths() {
    let js = JointState {
        header: Header::new(1_500_000_000, "base"),
        name: vec!["j1".into()],
        position: vec![0.5],
        velocity: vec![],
        effort: vec![-1.0],
    };
    let fl = field_list(&js);
    let paths: Vec<&str> = fl.iter().map(|(p, _)| p.as_str()).collect();
    assert_eq!(
        paths,
        [
            "header.stamp.sec",
            "header.stamp.nanosec",
            "header.frame_id",
            "name.len",
            "name[0]",
            "position.len",
            "position[0]",
            "velocity.len",
            "effort.len",
            "effort[0]"
        ]
    );
    assert_eq!(fl[0].1, FieldValue::Int(1));
    assert_eq!(fl[1].1, FieldValue::UInt(500_000_000));
    // Byte blobs are one value.
    let cloud = common::cloud(&mut common::rng(5), 3);
    let fl = field_list(&cloud);
    assert!(fl
        .iter()
        .any(|(p, v)| p == "data" && matches!(v, FieldValue::Bytes(b) if b.len() == 72)));
}

#[test]
fn encode_helpers_match_the_trait() {
    let p = Point::new(1.0, 2.0, 3.0);
    assert_eq!(cdr::encode(&p).unwrap(), p.encode().unwrap());
    assert_eq!(cdr::decode::<Point>(&p.encode().unwrap()).unwrap(), p);
}

#[test]
fn point_cloud_helper_round_trips_points_and_normals() {
    let pts = [[0.0f32, 1.0, 2.0], [3.5, -4.0, 5.25]];
    let nrm = [[0.0f32, 0.0, 1.0], [1.0, 0.0, 0.0]];
    let c = PointCloud2::from_points_normals(Header::new(0, "camera"), &pts, &nrm).unwrap();
    assert_eq!(
        (c.height, c.width, c.point_step, c.row_step),
        (1, 2, 24, 48)
    );
    let names: Vec<&str> = c.fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["x", "y", "z", "normal_x", "normal_y", "normal_z"]);
    assert!(c
        .fields
        .iter()
        .all(|f| f.datatype == PointField::FLOAT32 && f.count == 1));
    assert!(c.is_dense);
    let (p, n) = c.points_normals().unwrap();
    assert_eq!(p, pts);
    assert_eq!(n, nrm);
    assert!(PointCloud2::from_points_normals(Header::default(), &pts, &nrm[..1]).is_err());
    let mut bad = c.clone();
    bad.data.truncate(30);
    assert!(bad.points_normals().is_err());
    let nan =
        PointCloud2::from_points_normals(Header::default(), &[[f32::NAN, 0.0, 0.0]], &[[0.0; 3]])
            .unwrap();
    assert!(!nan.is_dense);
}

#[test]
fn time_helpers() {
    let t = Time::from_nanos(12_345_678_901);
    assert_eq!((t.sec, t.nanosec), (12, 345_678_901));
    assert_eq!(t.nanos(), 12_345_678_901);
    assert_eq!(Time::from_nanos(u64::MAX).sec, i32::MAX);
    assert!((t.as_secs_f64() - 12.345678901).abs() < 1e-12);
}
