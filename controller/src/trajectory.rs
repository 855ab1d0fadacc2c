//! Checks of a received `exo.joint_trajectory_t`: the well-formedness every controller
//! needs ([`check_trajectory`]) and the shared joint limits ([`admissible`], the same check
//! the planner's study applies to the steps it would publish).

use lcm_types::exo::JointTrajectoryT;
use planner_api::JointLimits;
use planner_api::kinematics::joint_by_name;

/// Why a joint trajectory is refused; the text names the field, the sample and the figure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("joint_trajectory_t: {0}")]
pub struct Error(pub String);

/// Checks a received joint trajectory: known joint names, each once, as many as
/// `num_joints` and as every sample has; increasing times from 0; finite angles and rates.
pub fn check_trajectory(m: &JointTrajectoryT) -> Result<(), Error> {
    let joints = usize::try_from(m.num_joints).unwrap_or(0);
    if !(joints >= 1 && m.joint_names.len() == joints) {
        return Err(Error(format!(
            "num_joints = {} but {} names",
            m.num_joints,
            m.joint_names.len()
        )));
    }
    for (k, name) in m.joint_names.iter().enumerate() {
        if joint_by_name(name).is_none() {
            return Err(Error(format!(
                "unknown joint `{name}` (known: {:?})",
                planner_api::kinematics::JOINT_NAMES
            )));
        }
        if m.joint_names[..k].contains(name) {
            return Err(Error(format!("joint `{name}` named twice")));
        }
    }
    let n = usize::try_from(m.n).unwrap_or(0);
    if n < 2 {
        return Err(Error(format!("n = {} (need at least 2 samples)", m.n)));
    }
    if !(m.t_s.len() == n && m.q.len() == n && m.qd.len() == n) {
        return Err(Error(format!(
            "n = {n} but {} times, {} q, {} qd",
            m.t_s.len(),
            m.q.len(),
            m.qd.len()
        )));
    }
    if !(m.t_s[0].is_finite() && m.t_s[0].abs() < 1e-9) {
        return Err(Error(format!("t_s[0] = {} (must be 0)", m.t_s[0])));
    }
    for i in 1..n {
        if !(m.t_s[i].is_finite() && m.t_s[i] > m.t_s[i - 1]) {
            return Err(Error(format!("t_s[{i}] = {} does not increase", m.t_s[i])));
        }
    }
    for (i, (q, qd)) in m.q.iter().zip(&m.qd).enumerate() {
        if !(q.len() == joints && qd.len() == joints) {
            return Err(Error(format!(
                "sample {i} has {} q and {} qd for {joints} joints",
                q.len(),
                qd.len()
            )));
        }
        if let Some(j) = (0..joints).find(|&j| !q[j].is_finite() || !qd[j].is_finite()) {
            return Err(Error(format!(
                "sample {i}, joint {}: q = {}, qd = {} (non-finite)",
                m.joint_names[j], q[j], qd[j]
            )));
        }
    }
    Ok(())
}

/// Whether a controller accepts `m` under `limits`: well formed ([`check_trajectory`]) and
/// every sample within the limits, every chord's rate under the rate limit.
pub fn admissible(limits: &JointLimits, m: &JointTrajectoryT) -> Result<(), Error> {
    check_trajectory(m)?;
    within_limits(limits, m)
}

/// Every sample of a well-formed `m` (one [`check_trajectory`] accepted) within `limits`,
/// every chord's rate under the rate limit.
pub fn within_limits(limits: &JointLimits, m: &JointTrajectoryT) -> Result<(), Error> {
    limits
        .check(
            &m.joint_names,
            m.t_s
                .iter()
                .zip(m.q.iter().zip(&m.qd))
                .map(|(&t, (q, qd))| (t, q.as_slice(), qd.as_slice())),
        )
        .map_err(|e| Error(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(r: Result<(), Error>) -> String {
        r.unwrap_err().to_string()
    }

    #[test]
    fn received_trajectories_are_checked() {
        let names = planner_api::kinematics::JOINT_NAMES;
        let good = JointTrajectoryT {
            utime: 1,
            num_joints: 4,
            joint_names: names[..4].iter().map(|s| (*s).to_owned()).collect(),
            n: 2,
            t_s: vec![0.0, 0.01],
            q: vec![vec![0.1; 4]; 2],
            qd: vec![vec![0.0; 4]; 2],
        };
        check_trajectory(&good).unwrap();
        let mut nan = good.clone();
        nan.qd[1][3] = f64::NAN;
        let mut late = good.clone();
        late.t_s[0] = 0.5;
        let mut back = good.clone();
        back.t_s[1] = 0.0;
        let short = JointTrajectoryT {
            n: 1,
            t_s: vec![0.0],
            q: vec![vec![0.0; 4]],
            qd: vec![vec![0.0; 4]],
            ..good.clone()
        };
        let mut unknown = good.clone();
        unknown.joint_names[2] = "right_elbow".into();
        let mut twice = good.clone();
        twice.joint_names[2] = "left_hip".into();
        let mut ragged = good.clone();
        ragged.q[1].pop();
        let mut miscounted = good.clone();
        miscounted.num_joints = 6;
        for (bad, says) in [
            (unknown, "unknown joint `right_elbow`"),
            (twice, "`left_hip` named twice"),
            (ragged, "sample 1 has 3 q"),
            (miscounted, "num_joints = 6 but 4 names"),
            (nan, "right_knee"),
            (late, "t_s[0] = 0.5"),
            (back, "t_s[1] = 0 does not increase"),
            (short, "at least 2"),
        ] {
            assert!(err(check_trajectory(&bad)).contains(says), "{says}");
        }
    }
}
