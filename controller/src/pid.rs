//! The joint controller: follows a received joint trajectory (cubic Hermite through its
//! samples) with a PID per joint plus a model feed-forward (inertia, damping, gravity),
//! under position, rate and torque limits, with a watchdog.
//!
//! - It drives the plant's joints; a trajectory names the joints it moves (any of the
//!   plant's, each once), and the plant's other joints hold where their reference was
//!   when it arrived (the `fixed` ankle's four-joint trajectories leave the ankles still).
//!
//! - A trajectory starts at its `utime`; before that the reference holds its first
//!   sample, after its end its last one. The reference moves at most `max_rate_rad_s`, so
//!   a trajectory that begins away from the legs is approached, not jumped to.
//! - A trajectory with non-finite values, unknown or repeated joints, a sample outside
//!   the shared `[joints]` limits or a rate above their limit ([`crate::trajectory::admissible`], the same
//!   check the planner's bench applies) is rejected whole and counted (`FAULT_BAD_COMMAND` /
//!   `FAULT_LIMIT`); the previous command stays in force.
//! - When no trajectory (new or repeated) has arrived within `watchdog_s`, the controller
//!   holds the position measured at that moment, at zero rate, and raises `FAULT_WATCHDOG`
//!   until a valid trajectory arrives.

use lcm_types::exo::{JointStatusT, JointTrajectoryT};
use planner_api::kinematics::JOINT_NAMES;
use planner_api::{Checked, JointLimits};

use crate::Error;
use crate::plant::{JointState, LINKS, gravity_nm};
use crate::settings::PidConfig;
use crate::trajectory::{check_trajectory, within_limits};

/// A validated trajectory, mapped onto the plant's joints.
#[derive(Debug, Clone, PartialEq)]
struct Active {
    start_utime: i64,
    names: Vec<String>,
    t_s: Vec<f64>,
    q: Vec<Vec<f64>>,
    qd: Vec<Vec<f64>>,
    /// Per plant joint, its column in `q`, or `None` to hold `rest`.
    columns: Vec<Option<usize>>,
    /// Where the joints the trajectory does not name hold; `None` until the first tick
    /// after it arrived sets it to the reference then.
    rest: Option<Vec<f64>>,
}

/// Desired angle, rate and acceleration of each joint.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Desired {
    /// Angles (rad).
    pub q: Vec<f64>,
    /// Rates (rad/s).
    pub qd: Vec<f64>,
    /// Accelerations (rad/s²).
    pub qdd: Vec<f64>,
}

impl Desired {
    /// Holds still at `q`, reusing the buffers.
    fn hold(&mut self, q: &[f64]) {
        self.q.clear();
        self.q.extend_from_slice(q);
        self.qd.clear();
        self.qd.resize(q.len(), 0.0);
        self.qdd.clear();
        self.qdd.resize(q.len(), 0.0);
    }
}

impl Active {
    /// The reference at `now_utime` into `d`; joints the trajectory does not name hold at
    /// `rest`, or at `current` before the first tick has set it.
    fn at(&self, now_utime: i64, current: &[f64], d: &mut Desired) {
        let t = (now_utime - self.start_utime) as f64 * 1e-6;
        let last = self.t_s.len() - 1;
        d.hold(self.rest.as_deref().unwrap_or(current));
        let (i, s, h) = if t <= 0.0 {
            (0, 0.0, 1.0)
        } else if t >= self.t_s[last] {
            (last - 1, 1.0, 1.0)
        } else {
            let i = self.t_s.partition_point(|&s| s <= t).clamp(1, last) - 1;
            let h = self.t_s[i + 1] - self.t_s[i];
            (i, (t - self.t_s[i]) / h, h)
        };
        let inside = t > 0.0 && t < self.t_s[last];
        for (j, col) in self.columns.iter().enumerate() {
            let Some(c) = *col else { continue };
            if !inside {
                d.q[j] = if t <= 0.0 { self.q[0][c] } else { self.q[last][c] };
                continue;
            }
            let (p0, p1, m0, m1) = (
                self.q[i][c],
                self.q[i + 1][c],
                self.qd[i][c] * h,
                self.qd[i + 1][c] * h,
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
    }

    fn end_utime(&self) -> i64 {
        self.start_utime + (self.t_s[self.t_s.len() - 1] * 1e6) as i64
    }

    /// The same trajectory (a repeat), whatever the plant's joints held when it came.
    fn same_as(&self, m: &JointTrajectoryT) -> bool {
        self.start_utime == m.utime
            && self.names == m.joint_names
            && self.t_s == m.t_s
            && self.q == m.q
            && self.qd == m.qd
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

/// The controller of a plant's joints.
#[derive(Debug, Clone)]
pub struct Controller {
    cfg: PidConfig,
    limits: JointLimits,
    names: Vec<&'static str>,
    /// Per plant joint, its index in [`JOINT_NAMES`] (the model's order).
    model: Vec<usize>,
    q_min: Vec<f64>,
    q_max: Vec<f64>,
    active: Option<Active>,
    last_rx_utime: Option<i64>,
    hold: Option<Vec<f64>>,
    reference: Option<Vec<f64>>,
    integral: Vec<f64>,
    error: Vec<f64>,
    tau: Vec<f64>,
    /// Per-tick buffers: the trajectory's reference and the rate-limited one.
    desired: Desired,
    limited: Desired,
    flags: i32,
    /// Valid trajectories received (new or repeated).
    pub received: i64,
    /// Trajectories rejected.
    pub rejected: i64,
    /// The last rejection's reason.
    pub last_rejection: Option<String>,
}

impl Controller {
    /// A controller of the joints `names` (a plant's, each one of [`JOINT_NAMES`]) with
    /// `cfg`'s gains and the shared `limits` (both checked once, as they were made).
    pub fn new(
        cfg: &Checked<PidConfig>,
        limits: &Checked<JointLimits>,
        names: &[&'static str],
    ) -> Result<Self, Error> {
        let mut model = Vec::with_capacity(names.len());
        let (mut q_min, mut q_max) = (Vec::new(), Vec::new());
        for (k, name) in names.iter().enumerate() {
            let i = JOINT_NAMES.iter().position(|n| n == name).ok_or_else(|| {
                Error::Plant(format!("the plant's joint `{name}` is none of {JOINT_NAMES:?}"))
            })?;
            if names[..k].contains(name) {
                return Err(Error::Plant(format!("the plant names joint `{name}` twice")));
            }
            let (lo, hi) = limits
                .range_of(name)
                .unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
            model.push(i);
            q_min.push(lo);
            q_max.push(hi);
        }
        let n = names.len();
        Ok(Self {
            cfg: (**cfg).clone(),
            limits: (**limits).clone(),
            names: names.to_vec(),
            model,
            q_min,
            q_max,
            active: None,
            last_rx_utime: None,
            hold: None,
            reference: None,
            integral: vec![0.0; n],
            error: vec![0.0; n],
            tau: vec![0.0; n],
            desired: Desired::default(),
            limited: Desired::default(),
            flags: 0,
            received: 0,
            rejected: 0,
            last_rejection: None,
        })
    }

    /// The plant's joints, in order.
    pub fn joint_names(&self) -> &[&'static str] {
        &self.names
    }

    /// Offers a received trajectory at `now_utime`.
    pub fn offer(&mut self, m: &JointTrajectoryT, now_utime: i64) -> Result<Offer, String> {
        let checked = check_trajectory(m)
            .map_err(|e| (JointStatusT::FAULT_BAD_COMMAND, e.to_string()))
            .and_then(
                |()| match m.joint_names.iter().find(|n| !self.names.contains(&n.as_str())) {
                    Some(n) => Err((
                        JointStatusT::FAULT_BAD_COMMAND,
                        format!("joint `{n}` is not one of this plant's {:?}", self.names),
                    )),
                    None => Ok(()),
                },
            )
            .and_then(|()| {
                within_limits(&self.limits, m).map_err(|e| (JointStatusT::FAULT_LIMIT, e.to_string()))
            });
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
        let was_holding = self.hold.take();
        if self.active.as_ref().is_some_and(|a| a.same_as(m)) && was_holding.is_none() {
            return Ok(Offer::Repeat);
        }
        let columns = self
            .names
            .iter()
            .map(|n| m.joint_names.iter().position(|c| c == n))
            .collect();
        // Unnamed joints hold where they are being held now.
        let rest = was_holding.or_else(|| self.reference.clone());
        self.active = Some(Active {
            start_utime: m.utime,
            names: m.joint_names.clone(),
            t_s: m.t_s.clone(),
            q: m.q.clone(),
            qd: m.qd.clone(),
            columns,
            rest,
        });
        Ok(Offer::New)
    }

    /// Whether the watchdog holds the legs.
    pub fn holding(&self) -> bool {
        self.hold.is_some()
    }

    /// The position the watchdog holds, if it does.
    pub fn hold_position(&self) -> Option<&[f64]> {
        self.hold.as_deref()
    }

    /// When the trajectory followed now ends (µs), if any.
    pub fn active_end_utime(&self) -> Option<i64> {
        self.active.as_ref().map(Active::end_utime)
    }

    /// One control period: the torques to apply for `dt_s` given the measured `state`
    /// (one per plant joint), one per plant joint.
    pub fn tick(&mut self, now_utime: i64, state: &[JointState], dt_s: f64) -> &[f64] {
        let n = self.names.len();
        let timed_out = self
            .last_rx_utime
            .is_none_or(|t| (now_utime - t) as f64 * 1e-6 > self.cfg.watchdog_s);
        let measured = || state.iter().map(|s| s.q_rad).collect::<Vec<f64>>();
        if timed_out {
            self.flags |= JointStatusT::FAULT_WATCHDOG;
            if self.hold.is_none() {
                self.hold = Some(measured());
                // The reference restarts from where the legs are: no jump back.
                self.reference = Some(measured());
                self.integral.iter_mut().for_each(|i| *i = 0.0);
            }
        }
        let reference = self.reference.get_or_insert_with(measured);
        if let Some(a) = &mut self.active
            && a.rest.is_none()
        {
            a.rest = Some(reference.clone());
        }
        let desired = &mut self.desired;
        match (&self.hold, &self.active) {
            (Some(h), _) => desired.hold(h),
            (None, Some(a)) => a.at(now_utime, reference, desired),
            (None, None) => desired.hold(reference),
        }
        // Rate-limited reference.
        let max_rate = self.limits.max_rate_rad_s;
        let step = max_rate * dt_s;
        let r = &mut self.limited;
        r.clone_from(desired);
        for (j, rj) in reference.iter_mut().enumerate() {
            let gap = desired.q[j] - *rj;
            if gap.abs() > step {
                r.q[j] = *rj + step * gap.signum();
                r.qd[j] = max_rate * gap.signum();
                r.qdd[j] = 0.0;
            }
            *rj = r.q[j];
        }
        // The gravity model sees every joint it knows; joints the plant lacks are at 0.
        let mut full = [0.0; 6];
        for (j, &m) in self.model.iter().enumerate() {
            full[m] = r.q[j];
        }
        let g = gravity_nm(&full);
        let limit = self.cfg.max_torque_nm;
        for j in 0..n {
            let link = LINKS[self.model[j]];
            let e = r.q[j] - state[j].q_rad;
            self.error[j] = desired.q[j] - state[j].q_rad;
            let ff = link.inertia_kg_m2 * r.qdd[j] + link.damping_nm_s * r.qd[j] - g[self.model[j]];
            let unsat = ff + self.cfg.kp * e + self.cfg.kd * (r.qd[j] - state[j].qd_rad_s);
            // Anti-windup: integrate only while the output is not saturated.
            let candidate = self.integral[j] + e * dt_s;
            let total = unsat + self.cfg.ki * candidate;
            if total.abs() < limit {
                self.integral[j] = candidate;
            }
            self.tau[j] = (unsat + self.cfg.ki * self.integral[j]).clamp(-limit, limit);
        }
        // Measured beyond a limit (by more than 0.05 rad of overshoot): flagged.
        let outside = (0..n).any(|j| {
            let q = state[j].q_rad;
            q < self.q_min[j] - 0.05 || q > self.q_max[j] + 0.05
        });
        if outside {
            self.flags |= JointStatusT::FAULT_LIMIT;
        }
        &self.tau
    }

    /// The status message at `now_utime`.
    pub fn status(&self, now_utime: i64, state: &[JointState], malformed: i64) -> JointStatusT {
        JointStatusT {
            utime: now_utime,
            num_joints: self.names.len() as i32,
            joint_names: self.names.iter().map(|n| (*n).to_owned()).collect(),
            q: state.iter().map(|s| s.q_rad).collect(),
            qd: state.iter().map(|s| s.qd_rad_s).collect(),
            tau_nm: state.iter().map(|s| s.tau_nm).collect(),
            tracking_error_rad: self.error.clone(),
            fault_flags: self.flags,
            trajectories_received: self.received,
            commands_rejected: self.rejected,
            messages_malformed: malformed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Plant, SimulatedLegs};
    use crate::trajectory::admissible;

    const FOUR: [&str; 4] = ["left_hip", "left_knee", "right_hip", "right_knee"];

    /// Smoothstep from 0.2 rad to `q_end` on every joint named, over 1 s.
    fn traj_of(names: &[&str], utime: i64, q_end: f64) -> JointTrajectoryT {
        let n = 101;
        let m = names.len();
        let t_s: Vec<f64> = (0..n).map(|i| f64::from(i) * 0.01).collect();
        let s = |t: f64| 3.0 * t * t - 2.0 * t * t * t;
        let sd = |t: f64| 6.0 * t - 6.0 * t * t;
        JointTrajectoryT {
            utime,
            num_joints: m as i32,
            joint_names: names.iter().map(|s| (*s).to_owned()).collect(),
            n,
            q: t_s.iter().map(|&t| vec![0.2 + (q_end - 0.2) * s(t); m]).collect(),
            qd: t_s.iter().map(|&t| vec![(q_end - 0.2) * sd(t); m]).collect(),
            t_s,
        }
    }

    fn traj(utime: i64, q_end: f64) -> JointTrajectoryT {
        traj_of(&JOINT_NAMES, utime, q_end)
    }

    fn controller() -> Controller {
        Controller::new(
            &Checked::<PidConfig>::default(),
            &Checked::<JointLimits>::default(),
            &JOINT_NAMES,
        )
        .unwrap()
    }

    fn run(c: &mut Controller, p: &mut SimulatedLegs, from_us: i64, to_us: i64) -> f64 {
        let mut worst: f64 = 0.0;
        let mut t = from_us;
        while t < to_us {
            let tau = c.tick(t, p.state(), 1e-3);
            p.apply(tau, 1e-3);
            worst = c.error.iter().fold(worst, |w, e| w.max(e.abs()));
            t += 1000;
        }
        worst
    }

    /// Two joints on piecewise cubics, another cubic from t = 0.25 s on (angle, rate,
    /// acceleration at `t` s): a sample's cubic extrapolated into another segment is off.
    fn cubic(k: usize, t: f64) -> (f64, f64, f64) {
        let [a, b, c, d] = [[0.1, 0.4, -0.9, 0.5], [-0.2, -0.3, 1.2, -0.7]][k];
        let u = (t - 0.25).max(0.0);
        (
            a + b * t + c * t * t + d * t * t * t + 2.0 * u * u * u,
            b + 2.0 * c * t + 3.0 * d * t * t + 6.0 * u * u,
            2.0 * c + 6.0 * d * t + 12.0 * u,
        )
    }

    #[test]
    fn the_reference_is_exact_on_a_cubic_between_uneven_samples() {
        // Cubic Hermite interpolation reproduces a cubic exactly between two samples, at
        // any spacing; a knot at a sample (0.25 s) changes the cubic.
        let t_s = vec![0.0, 0.1, 0.25, 0.5, 1.0];
        let start_utime = 1_000_000;
        let active = Active {
            start_utime,
            names: vec!["a".into(), "b".into()],
            q: t_s.iter().map(|&t| vec![cubic(0, t).0, cubic(1, t).0]).collect(),
            qd: t_s.iter().map(|&t| vec![cubic(0, t).1, cubic(1, t).1]).collect(),
            t_s,
            columns: vec![Some(1), None, Some(0)],
            rest: Some(vec![0.3, 0.7, 0.9]),
        };
        let mut d = Desired::default();
        for t in [0.013_f64, 0.1, 0.17, 0.25, 0.37, 0.5, 0.81, 0.999] {
            active.at(start_utime + (t * 1e6) as i64, &[0.0; 3], &mut d);
            let t = (t * 1e6).trunc() * 1e-6;
            for (j, k) in [(0, 1), (2, 0)] {
                let (q, qd, qdd) = cubic(k, t);
                assert!((d.q[j] - q).abs() < 1e-12, "t = {t}: q {} vs {q}", d.q[j]);
                assert!((d.qd[j] - qd).abs() < 1e-9, "t = {t}: qd {} vs {qd}", d.qd[j]);
                assert!(
                    (d.qdd[j] - qdd).abs() < 1e-7,
                    "t = {t}: qdd {} vs {qdd}",
                    d.qdd[j]
                );
            }
            // The joint it does not name holds its rest, still.
            assert_eq!((d.q[1], d.qd[1], d.qdd[1]), (0.7, 0.0, 0.0));
        }
        // Before its start the first sample, after its end the last, both still.
        for (t, at) in [(-0.2_f64, 0.0), (0.0, 0.0), (1.0, 1.0), (1.5, 1.0)] {
            active.at(start_utime + (t * 1e6) as i64, &[0.0; 3], &mut d);
            assert_eq!(d.q, vec![cubic(1, at).0, 0.7, cubic(0, at).0], "t = {t}");
            assert_eq!(
                (d.qd.clone(), d.qdd.clone()),
                (vec![0.0; 3], vec![0.0; 3]),
                "t = {t}"
            );
        }
        // Without a rest yet, the unnamed joint holds where it is.
        let fresh = Active {
            rest: None,
            ..active.clone()
        };
        fresh.at(start_utime, &[0.0, -0.4, 0.0], &mut d);
        assert_eq!(d.q[1], -0.4);
        assert_eq!(active.end_utime(), start_utime + 1_000_000);
    }

    /// Every joint still at `q` rad for 1 s from `utime`.
    fn still(utime: i64, q: f64) -> JointTrajectoryT {
        JointTrajectoryT {
            utime,
            num_joints: 6,
            joint_names: JOINT_NAMES.iter().map(|n| (*n).to_owned()).collect(),
            n: 2,
            t_s: vec![0.0, 1.0],
            q: vec![vec![q; 6]; 2],
            qd: vec![vec![0.0; 6]; 2],
        }
    }

    /// Every joint measured still at `q` rad.
    fn at_rest(q: f64) -> [JointState; 6] {
        [JointState {
            q_rad: q,
            ..JointState::default()
        }; 6]
    }

    #[test]
    fn a_repeat_is_the_same_trajectory_in_every_field() {
        let mut c = controller();
        assert_eq!(c.joint_names(), JOINT_NAMES);
        let first = traj(100_000, 0.8);
        assert_eq!(c.offer(&first, 0), Ok(Offer::New));
        assert_eq!(c.active_end_utime(), Some(1_100_000));
        assert_eq!(c.offer(&first, 10_000), Ok(Offer::Repeat));
        let mut later = first.clone();
        later.utime += 1;
        let mut names = first.clone();
        names.joint_names.swap(0, 2);
        let mut times = first.clone();
        times.t_s[50] += 1e-3;
        let mut angles = first.clone();
        angles.q[50][3] += 1e-3;
        let mut rates = first.clone();
        rates.qd[50][3] += 1e-3;
        for (what, other) in [
            ("utime", later),
            ("names", names),
            ("times", times),
            ("angles", angles),
            ("rates", rates),
        ] {
            assert_eq!(c.offer(&other, 20_000), Ok(Offer::New), "{what}");
            assert_eq!(c.offer(&first, 30_000), Ok(Offer::New), "back from {what}");
        }
        assert_eq!((c.received, c.rejected), (12, 0));
    }

    #[test]
    fn a_valid_trajectory_clears_the_faults_of_refused_ones_and_the_watchdog() {
        let mut c = controller();
        let mut nan = traj(0, 0.8);
        nan.q[50][1] = f64::NAN;
        c.offer(&nan, 0).unwrap_err();
        c.offer(&traj(0, 3.0), 0).unwrap_err();
        c.tick(1_000_000, &at_rest(0.2), 1e-3);
        let all = JointStatusT::FAULT_WATCHDOG | JointStatusT::FAULT_BAD_COMMAND | JointStatusT::FAULT_LIMIT;
        assert_eq!(c.status(0, &at_rest(0.2), 0).fault_flags, all);
        c.offer(&traj(1_000_000, 0.8), 1_000_000).unwrap();
        assert_eq!(c.status(0, &at_rest(0.2), 0).fault_flags, 0);
        assert_eq!((c.received, c.rejected), (1, 2));
    }

    #[test]
    fn the_reference_approaches_a_distant_start_at_the_rate_limit() {
        let mut c = controller();
        let max_rate = JointLimits::default().max_rate_rad_s;
        let step = max_rate * 1e-3;
        // The legs at 0, the trajectory's first sample at 0.2 rad.
        c.offer(&traj(0, 0.8), 0).unwrap();
        for k in 1..20 {
            c.tick((k - 1) * 1000, &at_rest(0.0), 1e-3);
            let want = (k as f64 * step).min(0.2);
            for (j, r) in c.reference.as_ref().unwrap().iter().enumerate() {
                assert!((r - want).abs() < 1e-12, "tick {k}, joint {j}: {r} vs {want}");
            }
            if want < 0.2 {
                assert!(
                    c.limited.qd.iter().all(|&qd| qd == max_rate),
                    "{:?}",
                    c.limited.qd
                );
            }
        }
    }

    #[test]
    fn the_integral_grows_only_while_the_torque_is_not_saturated() {
        let pid = PidConfig::default();
        let mut c = controller();
        // A 1 mrad error held (the legs do not move): within one tick's rate limit.
        c.offer(&still(0, 0.201), 0).unwrap();
        let state = at_rest(0.2);
        let g = gravity_nm(&[0.201; 6]);
        for k in 1..=50 {
            let tau = c.tick((k - 1) * 1000, &state, 1e-3).to_vec();
            let integral = k as f64 * 1e-3 * 1e-3;
            for j in 0..6 {
                let e = 0.201 - 0.2;
                assert!(
                    (c.integral[j] - integral).abs() < 1e-15,
                    "tick {k}: {:?}",
                    c.integral
                );
                let want = -g[j] + pid.kp * e + pid.ki * integral;
                assert!(
                    (tau[j] - want).abs() < 1e-9,
                    "tick {k}, joint {j}: {} vs {want}",
                    tau[j]
                );
            }
        }
        // With a torque limit below what the error asks for: clamped, nothing integrated.
        let weak = Checked::new(PidConfig {
            max_torque_nm: 0.1,
            ..PidConfig::default()
        })
        .unwrap();
        let mut c = Controller::new(&weak, &Checked::<JointLimits>::default(), &JOINT_NAMES).unwrap();
        c.offer(&still(0, 0.201), 0).unwrap();
        for k in 0..50 {
            let tau = c.tick(k * 1000, &state, 1e-3).to_vec();
            assert!(tau.iter().all(|t| t.abs() == 0.1), "{tau:?}");
        }
        assert_eq!(c.integral, vec![0.0; 6]);
    }

    #[test]
    fn the_integral_waits_for_the_torque_it_would_add_to_fit_the_limit() {
        // The knees 1 mrad behind a reference that keeps hip and knee alike (no gravity
        // on the knees): 0.4 N·m of proportional torque, and the first tick's integral
        // adds 2e-5 N·m to it.
        let pid = PidConfig::default();
        let kp_torque = pid.kp * 0.001;
        let step = pid.ki * 0.001 * 1e-3;
        let g = gravity_nm(&[0.001; 6]);
        assert_eq!((g[1], g[3]), (0.0, 0.0));
        for (limit_nm, integrates) in [(kp_torque + step / 2.0, false), (10.0, true)] {
            let cfg = Checked::new(PidConfig {
                max_torque_nm: limit_nm,
                ..PidConfig::default()
            })
            .unwrap();
            let mut c = Controller::new(&cfg, &Checked::<JointLimits>::default(), &JOINT_NAMES).unwrap();
            c.offer(&still(0, 0.001), 0).unwrap();
            let tau = c.tick(0, &at_rest(0.0), 1e-3).to_vec();
            for j in [1, 3] {
                let integral = if integrates { 0.001 * 1e-3 } else { 0.0 };
                assert!(
                    (c.integral[j] - integral).abs() < 1e-18,
                    "limit {limit_nm}: {:?}",
                    c.integral
                );
                let want = kp_torque + pid.ki * integral;
                assert!(
                    (tau[j] - want).abs() < 1e-12,
                    "limit {limit_nm}: {} vs {want}",
                    tau[j]
                );
            }
        }
    }

    #[test]
    fn limits_hold_exactly_at_their_bounds() {
        // The watchdog fires after its period, not at it (0.25 s: exact in µs).
        let cfg = Checked::new(PidConfig {
            watchdog_s: 0.25,
            ..PidConfig::default()
        })
        .unwrap();
        let mut c = Controller::new(&cfg, &Checked::<JointLimits>::default(), &JOINT_NAMES).unwrap();
        c.offer(&still(0, 0.2), 0).unwrap();
        c.tick(250_000, &at_rest(0.2), 1e-3);
        assert!(!c.holding());
        c.tick(250_001, &at_rest(0.2), 1e-3);
        assert!(c.holding());
        // A gap of exactly one tick's rate-limited step is taken whole, at the
        // trajectory's own rate (still).
        let step = JointLimits::default().max_rate_rad_s * 1e-3;
        let mut c = controller();
        c.offer(&still(0, step), 0).unwrap();
        c.tick(0, &at_rest(0.0), 1e-3);
        assert_eq!(c.limited.qd, vec![0.0; 6]);
        assert_eq!(c.reference.as_deref(), Some(&[step; 6][..]));
        // A joint measured exactly the overshoot past its range is not flagged.
        let limits = JointLimits::default();
        for (j, name) in JOINT_NAMES.iter().enumerate() {
            let (lo, hi) = limits.range_of(name).unwrap();
            for q in [lo - 0.05, hi + 0.05] {
                let mut c = controller();
                let mut state = at_rest(0.2);
                state[j].q_rad = q;
                c.tick(0, &state, 1e-3);
                assert_eq!(
                    c.status(0, &state, 0).fault_flags & JointStatusT::FAULT_LIMIT,
                    0,
                    "{name} at {q}"
                );
            }
        }
    }

    #[test]
    fn on_its_reference_the_torque_is_the_model_feed_forward() {
        // The legs exactly on a moving reference: no error, no PID term.
        let t_s: Vec<f64> = (0..=10).map(|i| f64::from(i) * 0.1).collect();
        let m = JointTrajectoryT {
            utime: 0,
            num_joints: 6,
            joint_names: JOINT_NAMES.iter().map(|n| (*n).to_owned()).collect(),
            n: t_s.len() as i32,
            q: t_s.iter().map(|&t| vec![cubic(0, t).0; 6]).collect(),
            qd: t_s.iter().map(|&t| vec![cubic(0, t).1; 6]).collect(),
            t_s,
        };
        let mut c = controller();
        c.offer(&m, 370_000).unwrap();
        let (q, qd, qdd) = cubic(0, 0.37);
        let state = [JointState {
            q_rad: q,
            qd_rad_s: qd,
            tau_nm: 0.0,
        }; 6];
        let tau = c.tick(370_000, &state, 1e-3).to_vec();
        let g = gravity_nm(&[q; 6]);
        for j in 0..6 {
            let link = LINKS[j];
            let want = link.inertia_kg_m2 * qdd + link.damping_nm_s * qd - g[j];
            assert!((tau[j] - want).abs() < 1e-6, "joint {j}: {} vs {want}", tau[j]);
        }
    }

    #[test]
    fn a_joint_measured_past_its_range_by_more_than_the_overshoot_is_flagged() {
        let limits = JointLimits::default();
        for (j, name) in JOINT_NAMES.iter().enumerate() {
            let (lo, hi) = limits.range_of(name).unwrap();
            for (q, flagged) in [
                (lo - 0.06, true),
                (lo - 0.04, false),
                (hi + 0.04, false),
                (hi + 0.06, true),
            ] {
                let mut c = controller();
                let mut state = at_rest(0.2);
                state[j].q_rad = q;
                c.tick(0, &state, 1e-3);
                let flags = c.status(0, &state, 0).fault_flags;
                assert_eq!(flags & JointStatusT::FAULT_LIMIT != 0, flagged, "{name} at {q}");
            }
        }
    }

    #[test]
    fn tracks_a_smooth_trajectory_closely() {
        let mut c = controller();
        let mut p = SimulatedLegs::new([0.2; 6], PidConfig::default().max_torque_nm);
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
        assert_eq!(c.status(0, p.state(), 0).fault_flags, 0);
    }

    #[test]
    fn joints_a_trajectory_does_not_name_hold_still() {
        let mut c = controller();
        let mut p = SimulatedLegs::new(
            [0.2, 0.2, 0.2, 0.2, 0.3, -0.1],
            PidConfig::default().max_torque_nm,
        );
        for k in 0..24 {
            c.offer(&traj_of(&FOUR, 100_000, 0.8), k * 50_000).unwrap();
            run(&mut c, &mut p, k * 50_000, (k + 1) * 50_000);
        }
        let s = p.state();
        assert!(s[..4].iter().all(|s| (s.q_rad - 0.8).abs() < 0.005), "{s:?}");
        assert!(
            (s[4].q_rad - 0.3).abs() < 0.005 && (s[5].q_rad + 0.1).abs() < 0.005,
            "{s:?}"
        );
        let status = c.status(0, s, 0);
        assert_eq!(status.joint_names, JOINT_NAMES);
        assert_eq!((status.num_joints, status.q.len()), (6, 6));
    }

    #[test]
    fn watchdog_holds_the_pose_the_legs_had_when_commands_stopped() {
        let mut c = controller();
        let mut p = SimulatedLegs::new([0.2; 6], PidConfig::default().max_torque_nm);
        c.offer(&traj(0, 0.8), 0).unwrap();
        // Commands stop at t = 0; the watchdog fires after 0.2 s, mid-motion.
        run(&mut c, &mut p, 0, 200_000);
        assert!(!c.holding());
        let before: Vec<f64> = p.state().iter().map(|s| s.q_rad).collect();
        run(&mut c, &mut p, 200_000, 202_000);
        assert!(c.holding());
        let hold = c.hold_position().unwrap().to_vec();
        assert_eq!((hold.len(), before.len()), (6, 6));
        // The hold is the measured pose at the instant the watchdog fired (within the
        // 2 ms it took), well short of the trajectory's 0.8 rad.
        for (h, b) in hold.iter().zip(&before) {
            assert!(
                (h - b).abs() < 0.01 && *h < 0.6,
                "hold {hold:?} vs before {before:?}"
            );
        }
        let flags = c.status(0, p.state(), 0).fault_flags;
        assert_eq!(flags & JointStatusT::FAULT_WATCHDOG, JointStatusT::FAULT_WATCHDOG);
        run(&mut c, &mut p, 202_000, 3_000_000);
        assert_eq!(p.state().len(), hold.len());
        for (s, h) in p.state().iter().zip(&hold) {
            assert!(
                (s.q_rad - h).abs() < 2e-3 && s.qd_rad_s.abs() < 1e-3,
                "{s:?} vs {h}"
            );
        }
    }

    #[test]
    fn bad_trajectories_are_rejected_whole_and_counted() {
        let mut c = controller();
        let mut nan = traj(0, 0.8);
        nan.q[50][1] = f64::NAN;
        assert!(c.offer(&nan, 0).unwrap_err().contains("left_knee"));
        let high = traj(0, 3.0);
        assert!(c.offer(&high, 0).unwrap_err().contains("outside"));
        let mut names = traj(0, 0.8);
        names.joint_names.swap(0, 1);
        names.joint_names[0] = "left_elbow".into();
        assert!(c.offer(&names, 0).unwrap_err().contains("left_elbow"));
        assert_eq!((c.rejected, c.received), (3, 0));
        let flags = c.status(0, &[JointState::default(); 6], 0).fault_flags;
        assert_ne!(flags & JointStatusT::FAULT_BAD_COMMAND, 0);
        assert_ne!(flags & JointStatusT::FAULT_LIMIT, 0);
    }

    #[test]
    fn a_trajectory_faster_than_the_rate_limit_is_rejected_naming_the_joint() {
        let limits = Checked::<JointLimits>::default();
        // Inside every position limit (0.2 -> 0.9 rad), but 0.7 rad in 0.1 s peaks at
        // 10.5 rad/s on the right knee only.
        let mut fast = traj_of(&FOUR, 0, 0.2);
        for (i, (q, qd)) in fast.q.iter_mut().zip(&mut fast.qd).enumerate().take(11) {
            let t = i as f64 / 10.0;
            q[3] = 0.2 + 0.7 * (3.0 * t * t - 2.0 * t * t * t);
            qd[3] = 0.7 * (6.0 * t - 6.0 * t * t) * 10.0;
        }
        for q in &mut fast.q[11..] {
            q[3] = 0.9;
        }
        let why = admissible(&limits, &fast).unwrap_err().to_string();
        assert!(
            why.contains("right_knee") && why.contains("rate") && why.contains("10.50"),
            "{why}"
        );
        let mut c = controller();
        assert_eq!(c.offer(&fast, 0).unwrap_err(), why);
        assert_ne!(
            c.status(0, &[JointState::default(); 6], 0).fault_flags & JointStatusT::FAULT_LIMIT,
            0
        );
        // The same motion over 1 s is within the limit and accepted.
        let slow = traj_of(&FOUR, 0, 0.9);
        admissible(&limits, &slow).unwrap();
        assert_eq!(c.offer(&slow, 0), Ok(Offer::New));
    }

    #[test]
    fn a_jump_declared_as_still_is_rejected_as_a_rate() {
        // Within every range and every declared rate zero, but the right knee jumps by
        // 0.3 rad between two samples 10 ms apart: the legs would be slammed.
        let mut jump = traj_of(&FOUR, 0, 0.2);
        for (i, (q, qd)) in jump.q.iter_mut().zip(&mut jump.qd).enumerate() {
            qd.iter_mut().for_each(|v| *v = 0.0);
            if i >= 50 {
                q[3] = 0.5;
            }
        }
        let why = admissible(&Checked::<JointLimits>::default(), &jump)
            .unwrap_err()
            .to_string();
        assert!(why.contains("right_knee") && why.contains("30.00 rad/s"), "{why}");
        assert_eq!(controller().offer(&jump, 0).unwrap_err(), why);
    }

    #[test]
    fn a_plant_with_unknown_joints_is_an_error() {
        let e = Controller::new(
            &Checked::<PidConfig>::default(),
            &Checked::<JointLimits>::default(),
            &["left_hip", "tail"],
        )
        .unwrap_err();
        assert!(e.to_string().contains("tail"), "{e}");
        let e = Controller::new(
            &Checked::<PidConfig>::default(),
            &Checked::<JointLimits>::default(),
            &["left_hip", "left_hip"],
        )
        .unwrap_err();
        assert!(e.to_string().contains("twice"), "{e}");
        // Settings are checked as they are made, naming the key.
        let bad = PidConfig {
            max_torque_nm: f64::NAN,
            ..PidConfig::default()
        };
        let e = Checked::new(bad).unwrap_err();
        assert!(e.to_string().contains("[pid] `max_torque_nm` = NaN"), "{e}");
    }
}
