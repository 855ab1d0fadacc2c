//! The joints the controller drives: the [`Plant`] trait, and [`SimulatedLegs`], six
//! geared DC-motor joints (hip, knee and ankle of each leg, in [`JOINT_NAMES`] order) with
//! reflected inertia, viscous damping, gravity on the links and the motor's torque–speed
//! limit (stall torque, falling with back-EMF). A real motor driver implements [`Plant`]
//! in its place.

use planner_api::kinematics::JOINT_NAMES;

/// Gravity (m/s²).
const G: f64 = 9.81;

/// One joint's measured state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointState {
    /// Angle (rad).
    pub q_rad: f64,
    /// Rate (rad/s).
    pub qd_rad_s: f64,
    /// Torque applied last (N·m, after the limit).
    pub tau_nm: f64,
}

/// The joints a controller drives, each named as in [`JOINT_NAMES`].
pub trait Plant: Send {
    /// The joints' names, in the order of [`Plant::state`] and [`Plant::apply`].
    fn joint_names(&self) -> &[&'static str];
    /// The measured state, one per joint.
    fn state(&self) -> &[JointState];
    /// Applies `tau_nm` (one per joint, each saturated at the plant's limit) for `dt_s`.
    fn apply(&mut self, tau_nm: &[f64], dt_s: f64);
    /// Largest torque each joint can give (N·m).
    fn torque_limit_nm(&self) -> f64;
}

/// Rigid-body figures of one link as the joint's motor sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkModel {
    /// Rotor inertia times gear ratio² plus the link's inertia about the joint (kg·m²).
    pub inertia_kg_m2: f64,
    /// Viscous damping (N·m·s/rad), motor and gear.
    pub damping_nm_s: f64,
    /// Mass times the distance of the centre of mass from the joint (kg·m), of everything
    /// the joint carries.
    pub mass_arm_kg_m: f64,
}

/// The models of a hip and a knee joint: thigh 7 kg, shank and foot 4 kg, centres of mass
/// at 0.45 of a 0.45 m link; rotor 3e-5 kg·m² behind a 100:1 harmonic drive (0.3 kg·m²
/// reflected).
pub const HIP: LinkModel = LinkModel {
    inertia_kg_m2: 0.3 + 7.0 * 0.2 * 0.2 + 4.0 * 0.65 * 0.65,
    damping_nm_s: 2.0,
    mass_arm_kg_m: 7.0 * 0.2 + 4.0 * 0.65,
};

/// See [`HIP`].
pub const KNEE: LinkModel = LinkModel {
    inertia_kg_m2: 0.3 + 4.0 * 0.2 * 0.2,
    damping_nm_s: 1.5,
    mass_arm_kg_m: 4.0 * 0.2,
};

/// An ankle: the foot, 1 kg with its centre of mass 0.1 m ahead of the ankle, behind the
/// same 100:1 drive.
pub const ANKLE: LinkModel = LinkModel {
    inertia_kg_m2: 0.3 + 1.0 * 0.1 * 0.1,
    damping_nm_s: 1.0,
    mass_arm_kg_m: 1.0 * 0.1,
};

/// The gravity torque on each joint at angles `q`, both in [`JOINT_NAMES`] order (hip =
/// thigh from the downward vertical, knee = flexion, ankle = dorsiflexion; the shank's
/// absolute angle is hip − knee, the sole's pitch shank + ankle). Positive torque
/// increases the angle.
pub fn gravity_nm(q: &[f64; 6]) -> [f64; 6] {
    let mut out = [0.0; 6];
    for (hip_j, knee_j, ankle_j) in [(0, 1, 4), (2, 3, 5)] {
        let (hip, knee, ankle) = (q[hip_j], q[knee_j], q[ankle_j]);
        out[hip_j] = -G * HIP.mass_arm_kg_m * hip.sin();
        // Flexing the knee swings the shank backwards (its absolute angle decreases).
        out[knee_j] = G * KNEE.mass_arm_kg_m * (hip - knee).sin();
        // Dorsiflexing lifts the toes against gravity.
        out[ankle_j] = -G * ANKLE.mass_arm_kg_m * (hip - knee + ankle).cos();
    }
    out
}

/// The model's inertia and damping per joint, in [`JOINT_NAMES`] order.
pub const LINKS: [LinkModel; 6] = [HIP, KNEE, HIP, KNEE, ANKLE, ANKLE];

/// Joint rate at which the motor's back-EMF cancels the supply (rad/s): a 12 000 rpm
/// no-load motor behind the 100:1 gear.
pub const NO_LOAD_RATE_RAD_S: f64 = 12.0;

/// The torque a DC motor gives for a command `tau_nm` at joint rate `rate_rad_s`: up to
/// the stall limit when braking, and falling linearly to 0 at [`NO_LOAD_RATE_RAD_S`] when
/// driving in the direction of motion (back-EMF). A non-finite command gives no torque.
pub fn motor_torque_nm(tau_nm: f64, rate_rad_s: f64, stall_nm: f64) -> f64 {
    if !tau_nm.is_finite() {
        return 0.0;
    }
    let driving = tau_nm * rate_rad_s > 0.0;
    let limit = if driving {
        stall_nm * (1.0 - rate_rad_s.abs() / NO_LOAD_RATE_RAD_S).max(0.0)
    } else {
        stall_nm
    };
    tau_nm.clamp(-limit, limit)
}

/// The six joints of both legs, simulated (semi-implicit Euler, sub-stepped at 0.25 ms).
#[derive(Debug, Clone)]
pub struct SimulatedLegs {
    state: [JointState; 6],
    torque_limit_nm: f64,
}

impl SimulatedLegs {
    /// Joints at rest at `q_rad` ([`JOINT_NAMES`] order), with a torque limit.
    pub fn new(q_rad: [f64; 6], torque_limit_nm: f64) -> Self {
        Self {
            state: q_rad.map(|q| JointState {
                q_rad: q,
                ..JointState::default()
            }),
            torque_limit_nm,
        }
    }
}

impl Plant for SimulatedLegs {
    fn joint_names(&self) -> &[&'static str] {
        &JOINT_NAMES
    }

    fn state(&self) -> &[JointState] {
        &self.state
    }

    fn apply(&mut self, tau_nm: &[f64], dt_s: f64) {
        let steps = (dt_s / 2.5e-4).ceil().max(1.0) as usize;
        let h = dt_s / steps as f64;
        for _ in 0..steps {
            let g = gravity_nm(&self.state.map(|s| s.q_rad));
            for (j, link) in LINKS.iter().enumerate() {
                let s = &mut self.state[j];
                let command = tau_nm.get(j).copied().unwrap_or(0.0);
                let tau = motor_torque_nm(command, s.qd_rad_s, self.torque_limit_nm);
                let acc = (tau + g[j] - link.damping_nm_s * s.qd_rad_s) / link.inertia_kg_m2;
                s.qd_rad_s += acc * h;
                s.q_rad += s.qd_rad_s * h;
                s.tau_nm = tau;
            }
        }
    }

    fn torque_limit_nm(&self) -> f64 {
        self.torque_limit_nm
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_raised_leg_falls_back_under_gravity_and_damping() {
        let mut p = SimulatedLegs::new([0.5, 0.0, 0.0, 0.0, 0.0, 0.0], 100.0);
        for _ in 0..20_000 {
            p.apply(&[0.0; 6], 1e-3);
        }
        let s = p.state();
        // Damped pendulum: comes to rest hanging down.
        assert!(s[0].q_rad.abs() < 5e-3 && s[0].qd_rad_s.abs() < 5e-3, "{s:?}");
        // A free ankle drops the toes until the sole hangs straight down (pitch −90°).
        let pitch = s[0].q_rad - s[1].q_rad + s[4].q_rad;
        assert!((pitch + std::f64::consts::FRAC_PI_2).abs() < 5e-3, "{s:?}");
    }

    #[test]
    fn gravity_compensation_holds_and_torque_saturates() {
        let q = [0.4, 0.6, -0.2, 0.1, 0.3, -0.2];
        let mut p = SimulatedLegs::new(q, 100.0);
        let g = gravity_nm(&q);
        for _ in 0..1000 {
            p.apply(&g.map(|t| -t), 1e-3);
        }
        assert_eq!(p.state().len(), q.len());
        for (s, q0) in p.state().iter().zip(q) {
            assert!((s.q_rad - q0).abs() < 1e-9, "{s:?} vs {q0}");
        }
        // One 0.25 ms sub-step from rest: the full stall torque, no back-EMF yet.
        p.apply(&[1e6, -1e6, f64::NAN, 0.0, 0.0, 0.0], 2.5e-4);
        let tau: Vec<f64> = p.state().iter().map(|s| s.tau_nm).collect();
        assert_eq!(tau, [100.0, -100.0, 0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn back_emf_limits_driving_torque_not_braking() {
        let half = NO_LOAD_RATE_RAD_S / 2.0;
        assert_eq!(motor_torque_nm(500.0, half, 100.0), 50.0);
        assert_eq!(motor_torque_nm(-500.0, -half, 100.0), -50.0);
        assert_eq!(
            motor_torque_nm(-500.0, half, 100.0),
            -100.0,
            "braking keeps the stall torque"
        );
        assert_eq!(motor_torque_nm(500.0, 2.0 * NO_LOAD_RATE_RAD_S, 100.0), 0.0);
        // Full torque from rest drives a free joint no faster than the no-load rate.
        let mut p = SimulatedLegs::new([0.0; 6], 100.0);
        for _ in 0..5000 {
            p.apply(&[100.0, 0.0, 0.0, 0.0, 0.0, 0.0], 1e-3);
            assert!(p.state()[0].qd_rad_s < NO_LOAD_RATE_RAD_S);
        }
    }
}
