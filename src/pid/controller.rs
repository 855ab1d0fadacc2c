//! The joint controller: follows a received joint trajectory (cubic Hermite through its
//! samples) with a PID per joint plus a model feed-forward (inertia, damping, gravity),
//! under position, rate and torque limits, with a watchdog.
//!
//! - A trajectory starts at its `utime`; before that the reference holds its first
//!   sample, after its end its last one. The reference moves at most `max_rate_rad_s`, so
//!   a trajectory that begins away from the legs is approached, not jumped to.
//! - A trajectory with non-finite values, wrong joints, a sample outside the joint limits
//!   or a rate above the limit is rejected whole and counted (`FAULT_BAD_COMMAND` /
//!   `FAULT_LIMIT`); the previous command stays in force.
//! - When no trajectory (new or repeated) has arrived within `watchdog_s`, the controller
//!   holds the position measured at that moment, at zero rate, and raises `FAULT_WATCHDOG`
//!   until a valid trajectory arrives.

use lcm_types::exo::{JointStatusT, JointTrajectoryT};
use planner_api::kinematics::JOINT_NAMES;

use super::plant::{JointState, gravity_nm, links};
use crate::config::PidConfig;
use crate::messages::check_trajectory;

/// A validated trajectory.
#[derive(Debug, Clone, PartialEq)]
struct Active {
    start_utime: i64,
    t_s: Vec<f64>,
    q: Vec<[f64; 4]>,
    qd: Vec<[f64; 4]>,
}

/// Desired angle, rate and acceleration of each joint.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Desired {
    /// Angles (rad).
    pub q: [f64; 4],
    /// Rates (rad/s).
    pub qd: [f64; 4],
    /// Accelerations (rad/s²).
    pub qdd: [f64; 4],
}

impl Active {
    fn at(&self, now_utime: i64) -> Desired {
        let t = (now_utime - self.start_utime) as f64 * 1e-6;
        let last = self.t_s.len() - 1;
        if t <= 0.0 {
            return Desired {
                q: self.q[0],
                ..Desired::default()
            };
        }
        if t >= self.t_s[last] {
            return Desired {
                q: self.q[last],
                ..Desired::default()
            };
        }
        let i = self.t_s.partition_point(|&s| s <= t).clamp(1, last) - 1;
        let h = self.t_s[i + 1] - self.t_s[i];
        let s = (t - self.t_s[i]) / h;
        let mut d = Desired::default();
        for j in 0..4 {
            let (p0, p1, m0, m1) = (
                self.q[i][j],
                self.q[i + 1][j],
                self.qd[i][j] * h,
                self.qd[i + 1][j] * h,
            );
            // Cubic Hermite basis and its derivatives in s.
            let (s2, s3) = (s * s, s * s * s);
            d.q[j] = (2.0 * s3 - 3.0 * s2 + 1.0) * p0
                + (s3 - 2.0 * s2 + s) * m0
                + (-2.0 * s3 + 3.0 * s2) * p1
                + (s3 - s2) * m1;
            d.qd[j] = ((6.0 * s2 - 6.0 * s) * p0
                + (3.0 * s2 - 4.0 * s + 1.0) * m0
                + (-6.0 * s2 + 6.0 * s) * p1
                + (3.0 * s2 - 2.0 * s) * m1)
                / h;
            d.qdd[j] = ((12.0 * s - 6.0) * p0
                + (6.0 * s - 4.0) * m0
                + (-12.0 * s + 6.0) * p1
                + (6.0 * s - 2.0) * m1)
                / (h * h);
        }
        d
    }

    fn end_utime(&self) -> i64 {
        self.start_utime + (self.t_s[self.t_s.len() - 1] * 1e6) as i64
    }
}

/// What a received trajectory did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Offer {
    /// A new trajectory is now followed.
    New,
    /// The trajectory already followed, repeated (refreshes the watchdog).
    Repeat,
}

/// The controller of four joints.
#[derive(Debug, Clone)]
pub struct Controller {
    cfg: PidConfig,
    q_min: [f64; 4],
    q_max: [f64; 4],
    active: Option<Active>,
    last_rx_utime: Option<i64>,
    hold: Option<[f64; 4]>,
    reference: Option<[f64; 4]>,
    integral: [f64; 4],
    error: [f64; 4],
    flags: i32,
    /// Valid trajectories received (new or repeated).
    pub received: i64,
    /// Trajectories rejected.
    pub rejected: i64,
    /// The last rejection's reason.
    pub last_rejection: Option<String>,
}

impl Controller {
    /// A controller with `cfg`'s gains and limits (validated by the configuration).
    pub fn new(cfg: &PidConfig) -> Self {
        let (h0, h1) = (cfg.hip_min_deg.to_radians(), cfg.hip_max_deg.to_radians());
        let (k0, k1) = (cfg.knee_min_deg.to_radians(), cfg.knee_max_deg.to_radians());
        Self {
            cfg: cfg.clone(),
            q_min: [h0, k0, h0, k0],
            q_max: [h1, k1, h1, k1],
            active: None,
            last_rx_utime: None,
            hold: None,
            reference: None,
            integral: [0.0; 4],
            error: [0.0; 4],
            flags: 0,
            received: 0,
            rejected: 0,
            last_rejection: None,
        }
    }

    /// Offers a received trajectory at `now_utime`.
    pub fn offer(&mut self, m: &JointTrajectoryT, now_utime: i64) -> Result<Offer, String> {
        let checked = check_trajectory(m)
            .map_err(|e| (JointStatusT::FAULT_BAD_COMMAND, e.to_string()))
            .and_then(|()| self.check_limits(m).map_err(|e| (JointStatusT::FAULT_LIMIT, e)));
        if let Err((flag, why)) = checked {
            self.rejected += 1;
            self.flags |= flag;
            self.last_rejection = Some(why.clone());
            return Err(why);
        }
        self.received += 1;
        self.last_rx_utime = Some(now_utime);
        self.flags &=
            !(JointStatusT::FAULT_WATCHDOG | JointStatusT::FAULT_BAD_COMMAND | JointStatusT::FAULT_LIMIT);
        self.hold = None;
        let next = Active {
            start_utime: m.utime,
            t_s: m.t_s.clone(),
            q: m.q.clone(),
            qd: m.qd.clone(),
        };
        if self.active.as_ref() == Some(&next) {
            return Ok(Offer::Repeat);
        }
        self.active = Some(next);
        Ok(Offer::New)
    }

    fn check_limits(&self, m: &JointTrajectoryT) -> Result<(), String> {
        for (i, (q, qd)) in m.q.iter().zip(&m.qd).enumerate() {
            for j in 0..4 {
                if q[j] < self.q_min[j] || q[j] > self.q_max[j] {
                    return Err(format!(
                        "sample {i}: {} = {:.1}° is outside [{:.1}°, {:.1}°]",
                        JOINT_NAMES[j],
                        q[j].to_degrees(),
                        self.q_min[j].to_degrees(),
                        self.q_max[j].to_degrees()
                    ));
                }
                if qd[j].abs() > self.cfg.max_rate_rad_s {
                    return Err(format!(
                        "sample {i}: {} rate {:.2} rad/s is above the limit {} rad/s",
                        JOINT_NAMES[j], qd[j], self.cfg.max_rate_rad_s
                    ));
                }
            }
        }
        Ok(())
    }

    /// Whether the watchdog holds the legs.
    pub fn holding(&self) -> bool {
        self.hold.is_some()
    }

    /// When the trajectory followed now ends (µs), if any.
    pub fn active_end_utime(&self) -> Option<i64> {
        self.active.as_ref().map(Active::end_utime)
    }

    /// One control period: the torques to apply for `dt_s` given the measured `state`.
    pub fn tick(&mut self, now_utime: i64, state: &[JointState; 4], dt_s: f64) -> [f64; 4] {
        let measured = state.map(|s| s.q_rad);
        let timed_out = self
            .last_rx_utime
            .is_none_or(|t| (now_utime - t) as f64 * 1e-6 > self.cfg.watchdog_s);
        if timed_out {
            self.flags |= JointStatusT::FAULT_WATCHDOG;
            if self.hold.is_none() {
                self.hold = Some(measured);
                // The reference restarts from where the legs are: no jump back.
                self.reference = Some(measured);
                self.integral = [0.0; 4];
            }
        }
        let desired = match (&self.hold, &self.active) {
            (Some(h), _) => Desired {
                q: *h,
                ..Desired::default()
            },
            (None, Some(a)) => a.at(now_utime),
            (None, None) => Desired {
                q: measured,
                ..Desired::default()
            },
        };
        // Rate-limited reference.
        let reference = self.reference.get_or_insert(measured);
        let step = self.cfg.max_rate_rad_s * dt_s;
        let mut r = desired;
        for (j, rj) in reference.iter_mut().enumerate() {
            let gap = desired.q[j] - *rj;
            if gap.abs() > step {
                r.q[j] = *rj + step * gap.signum();
                r.qd[j] = self.cfg.max_rate_rad_s * gap.signum();
                r.qdd[j] = 0.0;
            }
            *rj = r.q[j];
        }
        let g = gravity_nm(r.q);
        let links = links();
        let limit = self.cfg.max_torque_nm;
        let mut tau = [0.0; 4];
        for j in 0..4 {
            let e = r.q[j] - state[j].q_rad;
            self.error[j] = desired.q[j] - state[j].q_rad;
            let ff = links[j].inertia_kg_m2 * r.qdd[j] + links[j].damping_nm_s * r.qd[j] - g[j];
            let unsat = ff + self.cfg.kp * e + self.cfg.kd * (r.qd[j] - state[j].qd_rad_s);
            // Anti-windup: integrate only while the output is not saturated.
            let candidate = self.integral[j] + e * dt_s;
            let total = unsat + self.cfg.ki * candidate;
            if total.abs() < limit {
                self.integral[j] = candidate;
            }
            tau[j] = (unsat + self.cfg.ki * self.integral[j]).clamp(-limit, limit);
        }
        // Measured beyond a limit (by more than 0.05 rad of overshoot): flagged.
        let outside =
            (0..4).any(|j| measured[j] < self.q_min[j] - 0.05 || measured[j] > self.q_max[j] + 0.05);
        if outside {
            self.flags |= JointStatusT::FAULT_LIMIT;
        }
        tau
    }

    /// The status message at `now_utime`.
    pub fn status(&self, now_utime: i64, state: &[JointState; 4], malformed: i64) -> JointStatusT {
        JointStatusT {
            utime: now_utime,
            q: state.map(|s| s.q_rad),
            qd: state.map(|s| s.qd_rad_s),
            tau_nm: state.map(|s| s.tau_nm),
            tracking_error_rad: self.error,
            fault_flags: self.flags,
            trajectories_received: self.received,
            commands_rejected: self.rejected,
            messages_malformed: malformed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::plant::{Plant, SimulatedLegs};
    use super::*;

    fn traj(utime: i64, q_end: f64) -> JointTrajectoryT {
        let n = 101;
        let t_s: Vec<f64> = (0..n).map(|i| f64::from(i) * 0.01).collect();
        // Smoothstep from 0.2 rad to q_end on every joint.
        let s = |t: f64| 3.0 * t * t - 2.0 * t * t * t;
        let sd = |t: f64| 6.0 * t - 6.0 * t * t;
        JointTrajectoryT {
            utime,
            num_joints: 4,
            joint_names: JOINT_NAMES.map(String::from).to_vec(),
            n,
            q: t_s.iter().map(|&t| [0.2 + (q_end - 0.2) * s(t); 4]).collect(),
            qd: t_s.iter().map(|&t| [(q_end - 0.2) * sd(t); 4]).collect(),
            t_s,
        }
    }

    fn run(c: &mut Controller, p: &mut SimulatedLegs, from_us: i64, to_us: i64) -> f64 {
        let mut worst: f64 = 0.0;
        let mut t = from_us;
        while t < to_us {
            let tau = c.tick(t, &p.state(), 1e-3);
            p.apply(tau, 1e-3);
            worst = c.error.iter().fold(worst, |w, e| w.max(e.abs()));
            t += 1000;
        }
        worst
    }

    #[test]
    fn tracks_a_smooth_trajectory_closely() {
        let cfg = PidConfig::default();
        let mut c = Controller::new(&cfg);
        let mut p = SimulatedLegs::new([0.2; 4], cfg.max_torque_nm);
        assert_eq!(c.offer(&traj(100_000, 0.8), 0), Ok(Offer::New));
        assert_eq!(c.offer(&traj(100_000, 0.8), 0), Ok(Offer::Repeat));
        // Keep the watchdog fed as a node would, every 50 ms.
        let mut worst: f64 = 0.0;
        for k in 0..24 {
            c.offer(&traj(100_000, 0.8), k * 50_000).unwrap();
            worst = worst.max(run(&mut c, &mut p, k * 50_000, (k + 1) * 50_000));
        }
        assert!(worst < 0.01, "worst tracking error {worst} rad");
        assert!(p.state().iter().all(|s| (s.q_rad - 0.8).abs() < 0.005));
        assert_eq!(c.status(0, &p.state(), 0).fault_flags, 0);
    }

    #[test]
    fn watchdog_holds_where_the_legs_are_when_commands_stop() {
        let cfg = PidConfig::default();
        let mut c = Controller::new(&cfg);
        let mut p = SimulatedLegs::new([0.2; 4], cfg.max_torque_nm);
        c.offer(&traj(0, 0.8), 0).unwrap();
        // Commands stop at t = 0; the watchdog fires at 0.2 s, mid-motion.
        run(&mut c, &mut p, 0, 200_000);
        assert!(!c.holding());
        run(&mut c, &mut p, 200_000, 202_000);
        assert!(c.holding());
        let flags = c.status(0, &p.state(), 0).fault_flags;
        assert_eq!(flags & JointStatusT::FAULT_WATCHDOG, JointStatusT::FAULT_WATCHDOG);
        run(&mut c, &mut p, 202_000, 3_000_000);
        let settled = p.state();
        run(&mut c, &mut p, 3_000_000, 4_000_000);
        for (a, b) in settled.iter().zip(p.state()) {
            assert!(
                (a.q_rad - b.q_rad).abs() < 1e-4 && b.qd_rad_s.abs() < 1e-3,
                "{a:?} {b:?}"
            );
        }
        // The hold is near where the legs were, far from the trajectory's end.
        assert!(p.state()[0].q_rad < 0.75, "{:?}", p.state());
    }

    #[test]
    fn bad_trajectories_are_rejected_whole_and_counted() {
        let cfg = PidConfig::default();
        let mut c = Controller::new(&cfg);
        let mut nan = traj(0, 0.8);
        nan.q[50][1] = f64::NAN;
        assert!(c.offer(&nan, 0).unwrap_err().contains("left_knee"));
        let high = traj(0, 3.0);
        assert!(c.offer(&high, 0).unwrap_err().contains("outside"));
        let mut names = traj(0, 0.8);
        names.joint_names.swap(0, 1);
        assert!(c.offer(&names, 0).is_err());
        assert_eq!((c.rejected, c.received), (3, 0));
        let flags = c.status(0, &[JointState::default(); 4], 0).fault_flags;
        assert_ne!(flags & JointStatusT::FAULT_BAD_COMMAND, 0);
        assert_ne!(flags & JointStatusT::FAULT_LIMIT, 0);
    }
}
