//! Franka Emika Panda with its Franka Hand.
//!
//! Parameters are the published facts of `shared/reference/panda.md`: modified (Craig)
//! Denavit–Hartenberg kinematics, joint limits, the identified inertial parameters and friction
//! of Gaz et al. (RA-L 2019), and the hand mounted on the flange.
//!
//! The layout follows Pinocchio: [`Model`] is immutable, [`Data`] is reusable scratch space,
//! algorithms are free functions:
//! - [`fk`] fills `data.world_from_frame` for every [`FrameId`];
//! - [`frame_jacobian`] and [`point_jacobian`] give the 6×7 geometric Jacobian (linear rows
//!   first, base frame, at the frame origin / point);
//! - [`body_points`] and [`body_point_jacobian`] serve the collision cost of seed 000 §II.A;
//! - [`ik`] solves a full TCP pose by damped least squares (see [`ik`] module);
//! - [`rnea`], [`crba`], [`coriolis`], [`gravity`], [`friction`] are the rigid-body dynamics;
//!   [`aba`] is the articulated-body forward dynamics (Featherstone, what the slaves integrate
//!   with), [`forward_dynamics`] the CRBA + Cholesky form with an added joint-space inertia
//!   (the Panda master's, with the operator's hand);
//! - [`reference`] keeps the previous straightforward forms as test oracles and benchmark
//!   baselines.
//!
//! The base frame is the robot's `panda_link0`: z up, gravity 9.81 m/s² along -z.

/// The body of a function that runs `$imp` (an `#[inline(always)]` function of the same
/// arguments) compiled for AVX2 when the CPU has it, else compiled for the x86-64 baseline
/// (cargo's default target). Only the encoding changes (three-operand VEX instructions, wider
/// registers for the compiler's packing of independent operations): the floating-point
/// operations and their order are the same (Rust never fuses a multiply and an add, nor
/// reassociates), so the results are bit-identical; the tests check it on random inputs, and
/// `tests/golden.rs` byte for byte on the recorder's logs.
macro_rules! avx2_dispatch {
    ($imp:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2")]
            unsafe fn avx2($($arg: $ty),*) -> $ret {
                $imp($($arg),*)
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above).
                return unsafe { avx2($($arg),*) };
            }
        }
        $imp($($arg),*)
    }};
}
pub(crate) use avx2_dispatch;

mod dynamics;
mod geometry;
pub mod ik;
mod kinematics;
pub mod reference;

pub use dynamics::{
    aba, coriolis, crba, forward_dynamics, friction, gravity, mass_matrix_and_bias,
    potential_energy, rnea, MassCholesky,
};
pub use geometry::{BodyPoint, HandBox, LinkCapsule};
pub use ik::{ik, ik_from, IkOptions, IkResult, IkStatus, TcpKinematics};
pub use kinematics::{
    body_point_jacobian, body_points, fk, frame_jacobian, frame_jacobian_into, point_jacobian,
    point_jacobian_into, tcp_pose,
};

use crate::se3::Transform;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Number of arm joints.
pub const NQ: usize = 7;
/// A joint-space vector (rad, rad/s, rad/s² or N·m).
pub type JointVector = SVector<f64, NQ>;
/// A geometric Jacobian: rows 0..3 linear velocity, rows 3..6 angular velocity, base frame.
pub type Jacobian = SMatrix<f64, 6, NQ>;
/// The joint-space mass matrix.
pub type MassMatrix = SMatrix<f64, NQ, NQ>;

/// One row of the modified-DH table: `T(i-1 -> i) = RotX(alpha) · TransX(a) · RotZ(q) · TransZ(d)`.
/// Build it with [`DhRow::new`], which caches `sin(alpha)` and `cos(alpha)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DhRow {
    pub a_prev_m: f64,
    pub d_m: f64,
    pub alpha_prev_rad: f64,
    sin_alpha: f64,
    cos_alpha: f64,
}

impl DhRow {
    pub fn new(a_prev_m: f64, d_m: f64, alpha_prev_rad: f64) -> DhRow {
        let (sin_alpha, cos_alpha) = alpha_prev_rad.sin_cos();
        DhRow {
            a_prev_m,
            d_m,
            alpha_prev_rad,
            sin_alpha,
            cos_alpha,
        }
    }

    /// `parent_from_link` at joint angle `q_rad`:
    /// `RotX(α) RotZ(q) = [[c, -s, 0], [cα s, cα c, -sα], [sα s, sα c, cα]]`.
    #[inline]
    pub fn parent_from_link(&self, q_rad: f64) -> Transform {
        self.parent_from_link_sin_cos(crate::trig::sin_cos(q_rad))
    }

    /// [`DhRow::parent_from_link`] from `(sin q, cos q)`.
    #[inline(always)]
    pub fn parent_from_link_sin_cos(&self, (s, c): (f64, f64)) -> Transform {
        let (sa, ca) = (self.sin_alpha, self.cos_alpha);
        Transform {
            rotation: Matrix3::new(c, -s, 0.0, ca * s, ca * c, -sa, sa * s, sa * c, ca),
            translation: Vector3::new(self.a_prev_m, -self.d_m * sa, self.d_m * ca),
        }
    }

    /// `(sin(alpha), cos(alpha))`.
    #[inline]
    pub fn sin_cos_alpha(&self) -> (f64, f64) {
        (self.sin_alpha, self.cos_alpha)
    }

    /// The translation part of `parent_from_link`, which does not depend on q.
    pub fn origin_in_parent(&self) -> Vector3<f64> {
        Vector3::new(
            self.a_prev_m,
            -self.d_m * self.sin_alpha,
            self.d_m * self.cos_alpha,
        )
    }
}

/// Inertial parameters of one rigid body, in its link frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertial {
    pub mass_kg: f64,
    /// Centre of mass in the link frame.
    pub com_m: Vector3<f64>,
    /// Inertia about the centre of mass, link-frame axes, kg·m².
    pub inertia_com: Matrix3<f64>,
}

impl Inertial {
    /// Combine rigid bodies given in one frame into a single body (parallel-axis theorem).
    pub fn combine(bodies: &[Inertial]) -> Inertial {
        let mass: f64 = bodies.iter().map(|b| b.mass_kg).sum();
        let com = bodies
            .iter()
            .fold(Vector3::zeros(), |acc, b| acc + b.com_m * b.mass_kg)
            / mass;
        let mut inertia = Matrix3::zeros();
        for b in bodies {
            let r = b.com_m - com;
            inertia += b.inertia_com
                + b.mass_kg * (Matrix3::identity() * r.norm_squared() - r * r.transpose());
        }
        Inertial {
            mass_kg: mass,
            com_m: com,
            inertia_com: inertia,
        }
    }

    /// The same body expressed in another frame: `frame_from_body` maps this body's frame.
    pub fn transformed(&self, frame_from_body: &Transform) -> Inertial {
        let r = frame_from_body.rotation;
        Inertial {
            mass_kg: self.mass_kg,
            com_m: frame_from_body.transform_point(&self.com_m),
            inertia_com: r * self.inertia_com * r.transpose(),
        }
    }

    /// Uniform solid box of full side lengths `size_m`, centred at `center_m`.
    pub fn solid_box(mass_kg: f64, center_m: Vector3<f64>, size_m: Vector3<f64>) -> Inertial {
        let (x2, y2, z2) = (size_m.x.powi(2), size_m.y.powi(2), size_m.z.powi(2));
        Inertial {
            mass_kg,
            com_m: center_m,
            inertia_com: Matrix3::from_diagonal(&Vector3::new(
                mass_kg / 12.0 * (y2 + z2),
                mass_kg / 12.0 * (x2 + z2),
                mass_kg / 12.0 * (x2 + y2),
            )),
        }
    }
}

/// A link's inertia about its own origin, as the dynamics fold it: mass, first moment
/// `h = m c`, and `I_O = I_c + m (|c|² 1 - c cᵀ)` (q-independent, prepared by
/// [`Model::update_derived`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct OriginInertia {
    pub(crate) m: f64,
    pub(crate) h: [f64; 3],
    pub(crate) i: dynamics::Sym3,
}

impl OriginInertia {
    fn of(link: &Inertial) -> OriginInertia {
        let (m, c, ic) = (link.mass_kg, link.com_m, &link.inertia_com);
        OriginInertia {
            m,
            h: [m * c.x, m * c.y, m * c.z],
            i: dynamics::Sym3 {
                xx: ic[(0, 0)] + m * (c.y * c.y + c.z * c.z),
                yy: ic[(1, 1)] + m * (c.x * c.x + c.z * c.z),
                zz: ic[(2, 2)] + m * (c.x * c.x + c.y * c.y),
                xy: ic[(0, 1)] - m * c.x * c.y,
                xz: ic[(0, 2)] - m * c.x * c.z,
                yz: ic[(1, 2)] - m * c.y * c.z,
            },
        }
    }
}

/// Joint friction of Gaz et al. 2019 (Table I):
/// `tau_f(dq) = phi1 / (1 + exp(-phi2 (dq + phi3))) - phi1 / (1 + exp(-phi2 phi3))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionParams {
    pub phi1_nm: f64,
    pub phi2_s_per_rad: f64,
    pub phi3_rad_per_s: f64,
}

impl FrictionParams {
    pub fn torque(&self, dq_rad_per_s: f64) -> f64 {
        let s = |x: f64| 1.0 / (1.0 + (-x).exp());
        self.phi1_nm * s(self.phi2_s_per_rad * (dq_rad_per_s + self.phi3_rad_per_s))
            - self.offset_nm()
    }

    /// `phi1 / (1 + exp(-phi2 phi3))`: the sigmoid's value at rest, subtracted so that
    /// `torque(0) = 0`.
    pub fn offset_nm(&self) -> f64 {
        let s = |x: f64| 1.0 / (1.0 + (-x).exp());
        self.phi1_nm * s(self.phi2_s_per_rad * self.phi3_rad_per_s)
    }
}

/// A named frame of the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum FrameId {
    /// Link `i` in 1..=7 (the modified-DH frame of joint i).
    Link(u8),
    /// `panda_link8`: the flange, 0.107 m along z of link 7.
    Flange,
    /// `panda_hand`: the flange rotated by -pi/4 about z.
    Hand,
    /// `panda_hand_tcp`: between the fingertips, z = 0.1034 m in the hand frame.
    Tcp,
}

/// Number of frames stored in [`Data::world_from_frame`].
pub const FRAME_COUNT: usize = 10;

impl FrameId {
    /// Every frame, in storage order.
    pub const ALL: [FrameId; FRAME_COUNT] = [
        FrameId::Link(1),
        FrameId::Link(2),
        FrameId::Link(3),
        FrameId::Link(4),
        FrameId::Link(5),
        FrameId::Link(6),
        FrameId::Link(7),
        FrameId::Flange,
        FrameId::Hand,
        FrameId::Tcp,
    ];

    /// Index into [`Data::world_from_frame`]; `None` for a link number outside 1..=7.
    pub fn index(self) -> Option<usize> {
        match self {
            FrameId::Link(i) if (1..=7).contains(&i) => Some(i as usize - 1),
            FrameId::Link(_) => None,
            FrameId::Flange => Some(7),
            FrameId::Hand => Some(8),
            FrameId::Tcp => Some(9),
        }
    }

    /// The link whose motion the frame follows (1..=7): the number of joints that move it.
    pub fn link(self) -> usize {
        match self {
            FrameId::Link(i) => (i as usize).clamp(1, 7),
            _ => 7,
        }
    }

    /// The franka_description (ROS) name of the frame.
    pub fn name(self) -> String {
        match self {
            FrameId::Link(i) => format!("panda_link{i}"),
            FrameId::Flange => "panda_link8".into(),
            FrameId::Hand => "panda_hand".into(),
            FrameId::Tcp => "panda_hand_tcp".into(),
        }
    }
}

/// The immutable robot description.
#[derive(Clone, Debug)]
pub struct Model {
    pub dh: [DhRow; NQ],
    /// `link7_from_flange`.
    pub link7_from_flange: Transform,
    /// `flange_from_hand` (rotation of -pi/4 about z).
    pub flange_from_hand: Transform,
    /// `hand_from_tcp` (z = 0.1034 m).
    pub hand_from_tcp: Transform,
    pub q_min_rad: JointVector,
    pub q_max_rad: JointVector,
    pub dq_max_rad_per_s: JointVector,
    pub ddq_max_rad_per_s2: JointVector,
    pub tau_max_nm: JointVector,
    /// Inertial parameters of links 1..7 as used by the dynamics. With the hand mounted,
    /// link 7 includes the hand and fingers as one rigid body fixed to the flange. The dynamics
    /// read them about each link's origin, prepared once: after changing them, call
    /// [`Model::update_derived`].
    pub links: [Inertial; NQ],
    /// `links` about each link's origin (mass, first moment, inertia), for the dynamics.
    origin_inertia: [OriginInertia; NQ],
    /// `link7_from_hand` and `link7_from_tcp`, for the kinematics.
    link7_from_hand_tcp: [Transform; 2],
    /// Each joint's friction at rest before the offset that makes it zero,
    /// `phi1 / (1 + exp(-phi2 phi3))`, for [`friction`].
    friction_offset_nm: [f64; NQ],
    /// Link 7 alone (Gaz et al.), without the hand; the URDF gives the hand its own link.
    pub link7_arm_only: Inertial,
    /// The hand (with fingers) in the hand frame, when mounted.
    pub hand: Option<Inertial>,
    pub friction: [FrictionParams; NQ],
    /// Gravity acceleration in the base frame, m/s².
    pub gravity_m_per_s2: Vector3<f64>,
    /// Body points of seed 000 §II.A.
    pub body_points: Vec<BodyPoint>,
    /// Link volumes (capsules in link frames) for ground-truth contact checks and the URDF.
    pub link_capsules: Vec<LinkCapsule>,
    /// Hand volumes (boxes in the hand frame) for ground-truth contact checks and the URDF.
    pub hand_boxes: Vec<HandBox>,
    /// Finger opening (total, m) assumed for the finger masses and finger volumes.
    pub finger_opening_m: f64,
}

/// Hand mass (panda.md): 0.73 kg, CoM (-0.01, 0, 0.03) in the hand frame.
pub const HAND_MASS_KG: f64 = 0.73;
/// Each finger: 0.015 kg.
pub const FINGER_MASS_KG: f64 = 0.015;
/// Finger joints sit at z = 0.0584 m in the hand frame.
pub const FINGER_JOINT_Z_M: f64 = 0.0584;
/// TCP at z = 0.1034 m in the hand frame.
pub const TCP_Z_M: f64 = 0.1034;
/// Maximum total finger opening, m.
pub const MAX_OPENING_M: f64 = 0.08;

impl Model {
    /// The Panda with the Franka Hand mounted, fingers half open (0.04 m).
    pub fn panda_with_hand() -> Model {
        Self::build(true)
    }

    /// The bare arm: no hand, the TCP frame still defined at the same place.
    pub fn panda_arm_only() -> Model {
        Self::build(false)
    }

    fn build(with_hand: bool) -> Model {
        use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
        let row = DhRow::new;
        let dh = [
            row(0.0, 0.333, 0.0),
            row(0.0, 0.0, -FRAC_PI_2),
            row(0.0, 0.316, FRAC_PI_2),
            row(0.0825, 0.0, FRAC_PI_2),
            row(-0.0825, 0.384, -FRAC_PI_2),
            row(0.0, 0.0, FRAC_PI_2),
            row(0.088, 0.0, FRAC_PI_2),
        ];
        let jv = |v: [f64; 7]| JointVector::from_column_slice(&v);
        // Gaz et al. 2019: m, c, I (about CoM, link frame).
        #[rustfmt::skip]
        let raw: [[f64; 10]; 7] = [
            [4.970684, 3.875e-3, 2.081e-3, -4.762e-2, 7.0337e-1, -1.3900e-4, 6.7720e-3, 7.0661e-1, 1.9169e-2, 9.1170e-3],
            [0.646926, -3.141e-3, -2.872e-2, 3.495e-3, 7.9620e-3, -3.9250e-3, 1.0254e-2, 2.8110e-2, 7.0400e-4, 2.5995e-2],
            [3.228604, 2.7518e-2, 3.9252e-2, -6.6502e-2, 3.7242e-2, -4.7610e-3, -1.1396e-2, 3.6155e-2, -1.2805e-2, 1.0830e-2],
            [3.587895, -5.317e-2, 1.04419e-1, 2.7454e-2, 2.5853e-2, 7.7960e-3, -1.3320e-3, 1.9552e-2, 8.6410e-3, 2.8323e-2],
            [1.225946, -1.1953e-2, 4.1065e-2, -3.8437e-2, 3.5549e-2, -2.1170e-3, -4.0370e-3, 2.9474e-2, 2.2900e-4, 8.6270e-3],
            [1.666555, 6.0149e-2, -1.4117e-2, -1.0517e-2, 1.9640e-3, 1.0900e-4, -1.1580e-3, 4.3540e-3, 3.4100e-4, 5.4330e-3],
            [0.735522, 1.0517e-2, -4.252e-3, 6.1597e-2, 1.2516e-2, -4.2800e-4, -1.1960e-3, 1.0027e-2, -7.4100e-4, 4.8150e-3],
        ];
        let mut links = raw.map(|r| Inertial {
            mass_kg: r[0],
            com_m: Vector3::new(r[1], r[2], r[3]),
            inertia_com: Matrix3::new(r[4], r[5], r[6], r[5], r[7], r[8], r[6], r[8], r[9]),
        });
        let link7_arm_only = links[6];
        let link7_from_flange = Transform::from_translation(Vector3::new(0.0, 0.0, 0.107));
        let flange_from_hand = Transform::rot_z(-FRAC_PI_4);
        let hand_from_tcp = Transform::from_translation(Vector3::new(0.0, 0.0, TCP_Z_M));
        let finger_opening_m = 0.04;
        let hand = with_hand.then(|| hand_inertial(finger_opening_m));
        if let Some(hand) = &hand {
            let link7_from_hand = link7_from_flange.compose(&flange_from_hand);
            links[6] = Inertial::combine(&[link7_arm_only, hand.transformed(&link7_from_hand)]);
        }
        #[rustfmt::skip]
        let friction = [
            (0.54615, 5.1181, 0.039533), (0.87224, 9.0657, 0.025882), (0.64068, 10.136, -0.04607),
            (1.2794, 5.5903, 0.036194), (0.83904, 8.3469, 0.026226), (0.30301, 17.133, -0.021047),
            (0.56489, 10.336, 0.0035526),
        ].map(|(a, b, c)| FrictionParams { phi1_nm: a, phi2_s_per_rad: b, phi3_rad_per_s: c });
        let mut model = Model {
            dh,
            link7_from_flange,
            flange_from_hand,
            hand_from_tcp,
            q_min_rad: jv([
                -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
            ]),
            q_max_rad: jv([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]),
            dq_max_rad_per_s: jv([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]),
            ddq_max_rad_per_s2: jv([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]),
            tau_max_nm: jv([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]),
            links,
            origin_inertia: [OriginInertia::default(); NQ],
            link7_from_hand_tcp: [Transform::IDENTITY; 2],
            friction_offset_nm: [0.0; NQ],
            link7_arm_only,
            hand,
            friction,
            gravity_m_per_s2: Vector3::new(0.0, 0.0, -9.81),
            body_points: Vec::new(),
            link_capsules: Vec::new(),
            hand_boxes: Vec::new(),
            finger_opening_m,
        };
        model.update_derived();
        model.body_points = geometry::default_body_points(&model);
        model.link_capsules = geometry::default_link_capsules(&model);
        model.hand_boxes = geometry::hand_boxes(finger_opening_m);
        model
    }

    /// Recompute what the algorithms prepare once from the public fields (after changing
    /// [`Model::links`], [`Model::friction`] or the fixed transforms of link 7).
    pub fn update_derived(&mut self) {
        self.origin_inertia = self.links.map(|l| OriginInertia::of(&l));
        // Friction at rest before its offset, by the same operations as `friction`'s (so that
        // `friction(0)` is exactly zero).
        self.friction_offset_nm = [0.0; NQ];
        let at_rest = dynamics::friction(self, &JointVector::zeros());
        self.friction_offset_nm.copy_from_slice(at_rest.as_slice());
        self.link7_from_hand_tcp = [self.link7_from_hand(), self.link7_from_tcp()];
    }

    #[inline(always)]
    pub(crate) fn friction_offset_nm(&self) -> &[f64; NQ] {
        &self.friction_offset_nm
    }

    #[inline(always)]
    pub(crate) fn link7_from_hand_tcp(&self) -> &[Transform; 2] {
        &self.link7_from_hand_tcp
    }

    /// The links' inertias about their own origins, as the dynamics use them.
    #[inline(always)]
    pub(crate) fn origin_inertia(&self) -> &[OriginInertia; NQ] {
        &self.origin_inertia
    }

    /// `q_ready = [0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4]`.
    pub fn q_ready() -> JointVector {
        use std::f64::consts::PI;
        JointVector::from_column_slice(&[
            0.0,
            -PI / 4.0,
            0.0,
            -3.0 * PI / 4.0,
            0.0,
            PI / 2.0,
            PI / 4.0,
        ])
    }

    /// The middle of the joint range.
    pub fn q_mid(&self) -> JointVector {
        (self.q_min_rad + self.q_max_rad) * 0.5
    }

    /// `link7_from_tcp`.
    pub fn link7_from_tcp(&self) -> Transform {
        self.link7_from_flange
            .compose(&self.flange_from_hand)
            .compose(&self.hand_from_tcp)
    }

    /// `link7_from_hand`.
    pub fn link7_from_hand(&self) -> Transform {
        self.link7_from_flange.compose(&self.flange_from_hand)
    }

    /// Whether `q` lies within the joint limits (inclusive, with `tol_rad` slack).
    pub fn within_limits(&self, q: &JointVector, tol_rad: f64) -> bool {
        (0..NQ).all(|i| q[i] >= self.q_min_rad[i] - tol_rad && q[i] <= self.q_max_rad[i] + tol_rad)
    }
}

/// The hand body without fingers, in the hand frame.
///
/// panda.md gives the hand's mass and CoM but no inertia tensor; graspcue models the hand as a
/// uniform box of the hand's outer size (0.063 × 0.204 × 0.0584 m) about that CoM.
pub fn palm_inertial() -> Inertial {
    Inertial::solid_box(
        HAND_MASS_KG,
        Vector3::new(-0.01, 0.0, 0.03),
        Vector3::new(0.063, 0.204, 0.0584),
    )
}

/// One finger (`sign` = +1 left, -1 right) in its own frame (at the finger joint, sliding along
/// ±y of the hand): a uniform 0.02 × 0.02 × 0.054 m box.
pub fn finger_inertial(sign: f64) -> Inertial {
    Inertial::solid_box(
        FINGER_MASS_KG,
        Vector3::new(0.0, sign * 0.01, 0.027),
        Vector3::new(0.02, 0.02, 0.054),
    )
}

/// The hand and its two fingers at total opening `opening_m`, as one rigid body in the hand frame.
fn hand_inertial(opening_m: f64) -> Inertial {
    let finger = |sign: f64| {
        finger_inertial(sign).transformed(&Transform::from_translation(Vector3::new(
            0.0,
            sign * opening_m / 2.0,
            FINGER_JOINT_Z_M,
        )))
    };
    Inertial::combine(&[palm_inertial(), finger(1.0), finger(-1.0)])
}

/// Reusable scratch space for the algorithms. Create once per model, reuse every cycle.
#[derive(Clone, Debug)]
pub struct Data {
    /// `world_from_frame[FrameId::index()]`, filled by [`fk`].
    pub world_from_frame: [Transform; FRAME_COUNT],
    /// The mass matrix computed by the last [`crba`] call.
    pub mass_matrix: MassMatrix,
    /// `c(q, qd) + g(q)` of the last [`forward_dynamics`] call.
    pub bias: JointVector,
    pub(crate) aba: AbaScratch,
}

/// Scratch space of [`aba`], per link in its own frame: spatial vectors as (angular or moment,
/// linear or force), the articulated-body inertia in 3×3 blocks `[[A, B], [Bᵀ, C]]`.
#[derive(Clone, Debug)]
pub(crate) struct AbaScratch {
    /// Velocity-product acceleration `c = v × S qd`: (c_ang x, y, c_lin x, y); z parts are 0.
    pub(crate) c: [[f64; 4]; NQ],
    /// Articulated-body inertia blocks (`B` by rows).
    pub(crate) ia_a: [dynamics::Sym3; NQ],
    pub(crate) ia_b: [[[f64; 3]; 3]; NQ],
    pub(crate) ia_c: [dynamics::Sym3; NQ],
    /// Articulated-body bias force (moment about the link origin, force).
    pub(crate) pn: [[f64; 3]; NQ],
    pub(crate) pf: [[f64; 3]; NQ],
    /// `U = I^A S` (angular, linear), `D = Sᵀ U`, `u = tau - Sᵀ p^A`.
    pub(crate) u: [[f64; 6]; NQ],
    pub(crate) d: [f64; NQ],
    pub(crate) tau_u: [f64; NQ],
}

impl AbaScratch {
    fn new() -> AbaScratch {
        let v3 = [[0.0; 3]; NQ];
        let s = [dynamics::Sym3::default(); NQ];
        AbaScratch {
            c: [[0.0; 4]; NQ],
            ia_a: s,
            ia_b: [[[0.0; 3]; 3]; NQ],
            ia_c: s,
            pn: v3,
            pf: v3,
            u: [[0.0; 6]; NQ],
            d: [0.0; NQ],
            tau_u: [0.0; NQ],
        }
    }
}

impl Data {
    pub fn new(_model: &Model) -> Data {
        Data {
            world_from_frame: [Transform::IDENTITY; FRAME_COUNT],
            mass_matrix: MassMatrix::zeros(),
            bias: JointVector::zeros(),
            aba: AbaScratch::new(),
        }
    }

    /// `world_from_frame` of a frame, after [`fk`].
    pub fn world_from(&self, frame: FrameId) -> Transform {
        frame
            .index()
            .map(|i| self.world_from_frame[i])
            .unwrap_or(Transform::IDENTITY)
    }

    /// `world_from_link` for link 0 (the base, identity) to 7.
    #[inline]
    pub fn world_from_link(&self, link: usize) -> &Transform {
        match link {
            1..=7 => &self.world_from_frame[link - 1],
            _ => &Transform::IDENTITY,
        }
    }
}
