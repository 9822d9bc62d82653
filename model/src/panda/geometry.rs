//! Body points (seed 000 §II.A) and the link and hand volumes.

use super::{Model, FINGER_JOINT_Z_M, NQ, TCP_Z_M};
use nalgebra::Vector3;

/// A point fixed to a link: seed 000's `b_j = {b_j1 (link), b_j2 (position on it)}`.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyPoint {
    /// Stable name, e.g. `joint3`, `link4_mid`, `tcp`.
    pub name: String,
    /// The link (1..=7) the point moves with.
    pub link: usize,
    /// Position in that link's frame, m.
    pub offset_in_link_m: Vector3<f64>,
}

/// A capsule (segment `a`–`b` swept by `radius`) fixed to a link (0 = base, 1..=7), link frame.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkCapsule {
    pub link: usize,
    pub a_m: Vector3<f64>,
    pub b_m: Vector3<f64>,
    pub radius_m: f64,
}

/// A box of the Franka Hand, in the hand frame.
#[derive(Clone, Debug, PartialEq)]
pub struct HandBox {
    /// `palm`, `left_finger` or `right_finger`.
    pub name: &'static str,
    pub center_m: Vector3<f64>,
    pub half_extents_m: Vector3<f64>,
}

/// Seed 000 §II.A: "one body point is attached to every joint and one is attached to the
/// middle of every link". graspcue's reading:
/// - `joint1`..`joint7`: the origins of the seven joint frames (joint 2's coincides with
///   joint 1's and joint 6's with joint 5's, as the DH table places them; both are kept, so
///   every joint has its point);
/// - `linkN_mid`: the midpoint of each non-zero segment from joint N's origin to the next
///   origin (the flange after joint 7), fixed in link N; link 1's midpoint is the middle of its
///   column below joint 2;
/// - `flange`, `hand` (the hand body's centre, z = 0.03 m in the hand frame) and `tcp`.
pub(crate) fn default_body_points(model: &Model) -> Vec<BodyPoint> {
    let mut points = Vec::new();
    for i in 0..NQ {
        points.push(BodyPoint {
            name: format!("joint{}", i + 1),
            link: i + 1,
            offset_in_link_m: Vector3::zeros(),
        });
    }
    points.push(BodyPoint {
        name: "link1_mid".into(),
        link: 1,
        offset_in_link_m: Vector3::new(0.0, 0.0, -model.dh[0].d_m / 2.0),
    });
    for i in 0..NQ {
        let next = next_origin_in_link(model, i + 1);
        if next.norm() > 1e-9 {
            points.push(BodyPoint {
                name: format!("link{}_mid", i + 1),
                link: i + 1,
                offset_in_link_m: next / 2.0,
            });
        }
    }
    let link7_from_hand = model.link7_from_hand();
    points.push(BodyPoint {
        name: "flange".into(),
        link: 7,
        offset_in_link_m: model.link7_from_flange.translation,
    });
    points.push(BodyPoint {
        name: "hand".into(),
        link: 7,
        offset_in_link_m: link7_from_hand.transform_point(&Vector3::new(0.0, 0.0, 0.03)),
    });
    points.push(BodyPoint {
        name: "tcp".into(),
        link: 7,
        offset_in_link_m: link7_from_hand.transform_point(&Vector3::new(0.0, 0.0, TCP_Z_M)),
    });
    points
}

/// The origin of the frame after link `link` (1..=7), in link `link`'s frame.
fn next_origin_in_link(model: &Model, link: usize) -> Vector3<f64> {
    if link < NQ {
        model.dh[link].origin_in_parent()
    } else {
        model.link7_from_flange.translation
    }
}

/// Link volumes: each non-zero segment between successive joint origins as a capsule of the
/// link it belongs to, plus a housing capsule along each joint axis, plus the base column and
/// link 1's column. Radii follow the Panda's outer shells (about 0.06 m upper arm, 0.045 m
/// wrist). An approximation of the real meshes, conservative by a few millimetres.
pub(crate) fn default_link_capsules(model: &Model) -> Vec<LinkCapsule> {
    let radius = [0.06, 0.06, 0.06, 0.06, 0.055, 0.05, 0.045];
    let z = |v: f64| Vector3::new(0.0, 0.0, v);
    let mut caps = vec![
        LinkCapsule {
            link: 0,
            a_m: z(0.07),
            b_m: z(0.2),
            radius_m: 0.065,
        },
        LinkCapsule {
            link: 1,
            a_m: z(-0.2),
            b_m: z(-0.04),
            radius_m: radius[0],
        },
    ];
    for i in 0..NQ {
        let link = i + 1;
        // Housing about the joint axis (link 1's is its column above).
        if link > 1 {
            caps.push(LinkCapsule {
                link,
                a_m: z(-0.055),
                b_m: z(0.055),
                radius_m: radius[i],
            });
        }
        let next = next_origin_in_link(model, link);
        if next.norm() > 1e-9 {
            caps.push(LinkCapsule {
                link,
                a_m: Vector3::zeros(),
                b_m: next,
                radius_m: radius[i],
            });
        }
    }
    caps
}

/// The Franka Hand as boxes in the hand frame: the palm (0.063 × 0.204 × 0.0584 m up to the
/// finger joints) and two fingers (0.02 × 0.02 × 0.054 m) at the given total opening.
pub(crate) fn hand_boxes(opening_m: f64) -> Vec<HandBox> {
    let finger_half = Vector3::new(0.01, 0.01, 0.027);
    let finger_z = FINGER_JOINT_Z_M + 0.027;
    vec![
        HandBox {
            name: "palm",
            center_m: Vector3::new(0.0, 0.0, FINGER_JOINT_Z_M / 2.0),
            half_extents_m: Vector3::new(0.0315, 0.102, FINGER_JOINT_Z_M / 2.0),
        },
        HandBox {
            name: "left_finger",
            center_m: Vector3::new(0.0, opening_m / 2.0 + 0.01, finger_z),
            half_extents_m: finger_half,
        },
        HandBox {
            name: "right_finger",
            center_m: Vector3::new(0.0, -(opening_m / 2.0 + 0.01), finger_z),
            half_extents_m: finger_half,
        },
    ]
}

impl Model {
    /// The hand boxes for another finger opening (e.g. closed on an object of that width).
    pub fn hand_boxes_at_opening(&self, opening_m: f64) -> Vec<HandBox> {
        hand_boxes(opening_m)
    }
}
