//! Parallel-jaw gripper models as values: boxes in the gripper's TCP frame.
//!
//! TCP frame convention (the Franka Hand TCP, `reference/panda.md`): origin midway between the
//! two contacts; `+y` along the closing axis (the fingers slide along `±y`); `+z` the approach
//! direction, from the palm toward the fingertips and into the object; `x = y × z`. The palm
//! sits at negative `z`, behind the finger bases.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// An axis-aligned box in the TCP frame: centre and full size (x, y, z).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GripperBox {
    pub center: Vector3<f64>,
    pub size: Vector3<f64>,
}

impl GripperBox {
    pub fn half_extents(&self) -> Vector3<f64> {
        self.size * 0.5
    }

    /// Whether a TCP-frame point lies inside the box (boundary included).
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        let h = self.half_extents();
        let d = p - self.center;
        d.x.abs() <= h.x && d.y.abs() <= h.y && d.z.abs() <= h.z
    }

    /// The eight corners in the TCP frame.
    pub fn corners(&self) -> [Vector3<f64>; 8] {
        let h = self.half_extents();
        let mut out = [Vector3::zeros(); 8];
        for (k, c) in out.iter_mut().enumerate() {
            let sx = if k & 1 == 0 { -1.0 } else { 1.0 };
            let sy = if k & 2 == 0 { -1.0 } else { 1.0 };
            let sz = if k & 4 == 0 { -1.0 } else { 1.0 };
            *c = self.center + Vector3::new(sx * h.x, sy * h.y, sz * h.z);
        }
        out
    }
}

/// The finger pad: the rectangle on a finger's inner face, centred at the contact; `length`
/// along the TCP `z` (approach) axis, `width` along the TCP `x` axis, `thickness` along `y`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PadSize {
    pub length_m: f64,
    pub width_m: f64,
    pub thickness_m: f64,
}

/// A two-finger parallel gripper. Another gripper is another value of this type.
#[derive(Clone, Debug, PartialEq)]
pub struct ParallelGripper {
    pub name: String,
    /// Largest distance between the fingers' inner faces.
    pub max_opening_m: f64,
    /// Smallest contact distance accepted for a grasp.
    pub min_opening_m: f64,
    pub pad: PadSize,
    /// The palm (hand body) box in the TCP frame.
    pub palm: GripperBox,
    /// Finger box size: x (width), y (thickness, along the closing axis), z (length).
    pub finger_size: Vector3<f64>,
    /// TCP-frame `z` of the finger boxes' centres.
    pub finger_center_z_m: f64,
    /// The pose of the TCP in the hand (flange-mounted) frame: `hand_from_tcp`.
    pub hand_from_tcp: Isometry3<f64>,
}

impl ParallelGripper {
    /// The Franka Hand (`reference/panda.md`): 0.08 m opening (0 to 0.04 m per finger); TCP at
    /// z = 0.1034 m in the hand frame, finger joints at z = 0.0584 m, so the finger bases are
    /// 0.045 m behind the TCP. Pads 0.018 m (along z) × 0.015 m (along x), centred at the TCP;
    /// the finger box runs from its base to half a pad length beyond the TCP. The hand body is
    /// a 0.063 (x) × 0.204 (y, along the closing axis) × 0.058 (z) box ending at the finger
    /// bases. The wrist and arm behind the hand are not part of this model.
    pub fn franka_hand() -> Self {
        let tcp_z = 0.1034;
        let finger_base_z = 0.0584;
        let base = -(tcp_z - finger_base_z); // -0.045 in the TCP frame
        let pad = PadSize {
            length_m: 0.018,
            width_m: 0.015,
            thickness_m: 0.003,
        };
        let tip = 0.5 * pad.length_m;
        let palm_height = 0.058;
        ParallelGripper {
            name: "franka_hand".to_string(),
            max_opening_m: 0.08,
            min_opening_m: 0.002,
            pad,
            palm: GripperBox {
                center: Vector3::new(0.0, 0.0, base - 0.5 * palm_height),
                size: Vector3::new(0.063, 0.204, palm_height),
            },
            finger_size: Vector3::new(0.02, 0.012, tip - base),
            finger_center_z_m: 0.5 * (tip + base),
            hand_from_tcp: Isometry3::from_parts(
                Translation3::new(0.0, 0.0, tcp_z),
                UnitQuaternion::identity(),
            ),
        }
    }

    /// The Schunk PG70 of the LoCoMo reference code: palm 0.093 m along the approach axis ×
    /// 0.112 m along the closing axis × 0.08 m; fingers 0.06 m long × 0.016 m thick × 0.03 m
    /// wide; 0.05 m opening; the contact sits at 80 % of the finger length from the palm, and
    /// the pad is the last 2·(1 − 0.8)·0.06 = 0.024 m of the finger. The hand frame is taken at
    /// the back face of the palm (0.141 m behind the TCP).
    pub fn schunk_pg70() -> Self {
        let finger_len = 0.06;
        let contact_ratio = 0.8;
        let base = -contact_ratio * finger_len; // -0.048
        let tip = base + finger_len; // +0.012
        let palm_depth = 0.093;
        ParallelGripper {
            name: "schunk_pg70".to_string(),
            max_opening_m: 0.05,
            min_opening_m: 0.001,
            pad: PadSize {
                length_m: 2.0 * (1.0 - contact_ratio) * finger_len,
                width_m: 0.03,
                thickness_m: 0.016,
            },
            palm: GripperBox {
                center: Vector3::new(0.0, 0.0, base - 0.5 * palm_depth),
                size: Vector3::new(0.08, 0.112, palm_depth),
            },
            finger_size: Vector3::new(0.03, 0.016, finger_len),
            finger_center_z_m: 0.5 * (tip + base),
            hand_from_tcp: Isometry3::from_parts(
                Translation3::new(0.0, 0.0, -base + palm_depth),
                UnitQuaternion::identity(),
            ),
        }
    }

    /// The two finger boxes with the inner faces `opening_m` apart: finger 0 on `-y` (the side
    /// of contact 0), finger 1 on `+y`.
    pub fn finger_boxes(&self, opening_m: f64) -> [GripperBox; 2] {
        let y = 0.5 * opening_m + 0.5 * self.finger_size.y;
        [
            GripperBox {
                center: Vector3::new(0.0, -y, self.finger_center_z_m),
                size: self.finger_size,
            },
            GripperBox {
                center: Vector3::new(0.0, y, self.finger_center_z_m),
                size: self.finger_size,
            },
        ]
    }

    /// The collision model used to reject candidates: the palm and both fingers fully open
    /// (inner faces `max_opening_m` apart), as the hand approaches before closing.
    pub fn open_boxes(&self) -> [GripperBox; 3] {
        let [f0, f1] = self.finger_boxes(self.max_opening_m);
        [self.palm, f0, f1]
    }

    /// Distance from the TCP to the farthest corner of the open collision model.
    pub fn bounding_radius(&self) -> f64 {
        self.open_boxes()
            .iter()
            .flat_map(|b| b.corners())
            .map(|c| c.norm())
            .fold(0.0, f64::max)
    }

    /// Whether any of the open collision boxes contains the world point `p` when the TCP is at
    /// `world_from_grasp` (a direct, unaccelerated check).
    pub fn contains_point(&self, world_from_grasp: &Isometry3<f64>, p: &Point3<f64>) -> bool {
        let local = world_from_grasp.inverse_transform_point(p).coords;
        self.open_boxes().iter().any(|b| b.contains(&local))
    }

    /// The lowest world `z` of the open collision boxes at `world_from_grasp`.
    pub fn lowest_z(&self, world_from_grasp: &Isometry3<f64>) -> f64 {
        self.open_boxes()
            .iter()
            .flat_map(|b| b.corners())
            .map(|c| world_from_grasp.transform_point(&Point3::from(c)).z)
            .fold(f64::INFINITY, f64::min)
    }

    /// Checks the dimensions are finite and positive and the openings consistent.
    pub fn is_valid(&self) -> bool {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        pos(self.max_opening_m)
            && self.min_opening_m.is_finite()
            && self.min_opening_m >= 0.0
            && self.min_opening_m <= self.max_opening_m
            && pos(self.pad.length_m)
            && pos(self.pad.width_m)
            && self.palm.size.iter().all(|&v| pos(v))
            && self.palm.center.iter().all(|v| v.is_finite())
            && self.finger_size.iter().all(|&v| pos(v))
            && self.finger_center_z_m.is_finite()
    }
}
