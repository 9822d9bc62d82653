//! The `graspcue robot` report: the Panda's kinematic and dynamic state at one (q, qd, qdd),
//! as stable JSON and as text.
//!
//! JSON fields (stable; documented in the README):
//! - `q`, `qd`, `qdd`: the inputs (rad, rad/s, rad/s²); `within_limits`: q inside the joint
//!   limits (the state is computed either way);
//! - `tcp`: `{position [x,y,z] m, quaternion_xyzw, rotation (3×3 row-major)}`;
//! - `frames`: every link frame, flange, hand and TCP as `{name, position, quaternion_xyzw,
//!   rotation}`, in kinematic order;
//! - `jacobian`: 6×7, linear rows first, base frame, at the TCP;
//! - `mass_matrix`: 7×7 (kg·m²);
//! - `coriolis`, `gravity`, `rnea`, `friction`: 7-vectors, N·m; `rnea = M qdd + coriolis +
//!   gravity` (friction not included).

use graspcue_model::panda::{
    coriolis, crba, fk, frame_jacobian, friction, gravity, rnea, Data, FrameId, JointVector, Model,
};
use graspcue_model::se3::Transform;
use serde::Serialize;
use std::fmt::Write;

#[derive(Clone, Debug, Serialize)]
pub struct FramePose {
    pub name: String,
    pub position: [f64; 3],
    pub quaternion_xyzw: [f64; 4],
    pub rotation: [[f64; 3]; 3],
}

#[derive(Clone, Debug, Serialize)]
pub struct TcpPose {
    pub position: [f64; 3],
    pub quaternion_xyzw: [f64; 4],
    pub rotation: [[f64; 3]; 3],
}

#[derive(Clone, Debug, Serialize)]
pub struct RobotState {
    pub q: [f64; 7],
    /// Whether `q` lies within the Panda's joint limits.
    pub within_limits: bool,
    pub qd: [f64; 7],
    pub qdd: [f64; 7],
    pub tcp: TcpPose,
    pub frames: Vec<FramePose>,
    pub jacobian: Vec<[f64; 7]>,
    pub mass_matrix: Vec<[f64; 7]>,
    pub coriolis: [f64; 7],
    pub gravity: [f64; 7],
    pub rnea: [f64; 7],
    pub friction: [f64; 7],
}

fn arr7(v: &JointVector) -> [f64; 7] {
    let mut a = [0.0; 7];
    a.copy_from_slice(v.as_slice());
    a
}

fn pose_parts(t: &Transform) -> ([f64; 3], [f64; 4], [[f64; 3]; 3]) {
    let iso = t.to_isometry();
    let q = iso.rotation.quaternion();
    let r = &t.rotation;
    (
        [t.translation.x, t.translation.y, t.translation.z],
        [q.i, q.j, q.k, q.w],
        [
            [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
            [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
            [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
        ],
    )
}

impl RobotState {
    pub fn compute(model: &Model, q: &JointVector, qd: &JointVector, qdd: &JointVector) -> Self {
        let mut data = Data::new(model);
        fk(model, &mut data, q);
        let frames = FrameId::ALL
            .iter()
            .map(|&id| {
                let (position, quaternion_xyzw, rotation) = pose_parts(&data.world_from(id));
                FramePose {
                    name: id.name(),
                    position,
                    quaternion_xyzw,
                    rotation,
                }
            })
            .collect();
        let (position, quaternion_xyzw, rotation) = pose_parts(&data.world_from(FrameId::Tcp));
        let jac = frame_jacobian(&data, FrameId::Tcp);
        let jacobian = (0..6)
            .map(|r| std::array::from_fn(|c| jac[(r, c)]))
            .collect();
        let m = crba(model, &mut data, q);
        let mass_matrix = (0..7).map(|r| std::array::from_fn(|c| m[(r, c)])).collect();
        RobotState {
            q: arr7(q),
            within_limits: model.within_limits(q, 0.0),
            qd: arr7(qd),
            qdd: arr7(qdd),
            tcp: TcpPose {
                position,
                quaternion_xyzw,
                rotation,
            },
            frames,
            jacobian,
            mass_matrix,
            coriolis: arr7(&coriolis(model, &mut data, q, qd)),
            gravity: arr7(&gravity(model, &mut data, q)),
            rnea: arr7(&rnea(model, &mut data, q, qd, qdd)),
            friction: arr7(&friction(model, qd)),
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }

    /// Human-readable text, fixed precision.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let vec = |v: &[f64]| {
            v.iter()
                .map(|x| {
                    let t = format!("{:>10.5}", x);
                    // No negative zero in the text output.
                    if t.trim() == "-0.00000" {
                        format!("{:>10.5}", 0.0)
                    } else {
                        t
                    }
                })
                .collect::<Vec<_>>()
                .join(" ")
        };
        let _ = writeln!(s, "q        [rad]     {}", vec(&self.q));
        let _ = writeln!(s, "qd       [rad/s]   {}", vec(&self.qd));
        let _ = writeln!(s, "qdd      [rad/s²]  {}", vec(&self.qdd));
        let _ = writeln!(s, "\nTCP (panda_hand_tcp in panda_link0)");
        let _ = writeln!(s, "  position [m]        {}", vec(&self.tcp.position));
        let _ = writeln!(
            s,
            "  quaternion xyzw     {}",
            vec(&self.tcp.quaternion_xyzw)
        );
        for (i, row) in self.tcp.rotation.iter().enumerate() {
            let label = if i == 0 {
                "  rotation           "
            } else {
                "                     "
            };
            let _ = writeln!(s, "{label}{}", vec(row));
        }
        let _ = writeln!(s, "\nFrames (position [m], quaternion xyzw)");
        for f in &self.frames {
            let _ = writeln!(
                s,
                "  {:<16} {}   {}",
                f.name,
                vec(&f.position),
                vec(&f.quaternion_xyzw)
            );
        }
        let _ = writeln!(
            s,
            "\nTCP Jacobian (6×7, base frame; rows vx vy vz wx wy wz)"
        );
        for row in &self.jacobian {
            let _ = writeln!(s, "  {}", vec(row));
        }
        let _ = writeln!(s, "\nMass matrix M(q) [kg·m²]");
        for row in &self.mass_matrix {
            let _ = writeln!(s, "  {}", vec(row));
        }
        let _ = writeln!(s, "\nTorques [N·m]");
        let _ = writeln!(s, "  coriolis  {}", vec(&self.coriolis));
        let _ = writeln!(s, "  gravity   {}", vec(&self.gravity));
        let _ = writeln!(s, "  rnea      {}", vec(&self.rnea));
        let _ = writeln!(s, "  friction  {}", vec(&self.friction));
        s
    }
}

/// The Panda arm in a `sensor_msgs/JointState` of any recorder: the seven arm joints matched by
/// name (`panda_joint1..7`, in any order, other joints alongside), as franka_ros2 and graspcue
/// publish them.
#[derive(Clone, Debug, PartialEq)]
pub struct PandaArmState {
    /// Positions, rad (as published: possibly non-finite).
    pub q: graspcue_model::panda::JointVector,
    /// Velocities, rad/s, when the message has one per name (the ROS convention).
    pub qd: Option<graspcue_model::panda::JointVector>,
    /// Efforts, N m, when the message has one per name.
    pub effort: Option<graspcue_model::panda::JointVector>,
    /// Finger opening, m: the sum of `panda_finger_joint1/2`, twice the one present, else none.
    pub finger_opening_m: Option<f64>,
}

/// The arm of `js`; `None` without all seven arm joints and their positions.
pub fn panda_arm(js: &crate::msgs::JointState) -> Option<PandaArmState> {
    use graspcue_model::panda::{JointVector, NQ};
    let index = |name: &str| js.name.iter().position(|n| n == name);
    let mut idx = [0usize; NQ];
    for (j, slot) in idx.iter_mut().enumerate() {
        *slot = index(&format!("panda_joint{}", j + 1))?;
        js.position.get(*slot)?;
    }
    let per_joint =
        |v: &[f64]| (v.len() == js.name.len()).then(|| JointVector::from_fn(|j, _| v[idx[j]]));
    let finger = |n: &str| index(n).and_then(|k| js.position.get(k).copied());
    let finger_opening_m = match (finger("panda_finger_joint1"), finger("panda_finger_joint2")) {
        (Some(a), Some(b)) => Some(a + b),
        (Some(a), None) | (None, Some(a)) => Some(2.0 * a),
        (None, None) => None,
    };
    Some(PandaArmState {
        q: JointVector::from_fn(|j, _| js.position[idx[j]]),
        qd: per_joint(&js.velocity),
        effort: per_joint(&js.effort),
        finger_opening_m,
    })
}
