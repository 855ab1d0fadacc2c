//! `exoplan pid`, the joint PID controller process: subscribes to the joint trajectory,
//! runs the [`controller::Controller`] at `rate_hz` on a [`controller::Plant`] (the simulated
//! legs by default: hips, knees and ankles) under the shared `[joints]` limits, and
//! publishes the joint status at `status_rate_hz`.
//!
//! Ticks are scheduled on the wall clock; a late tick is caught up with fixed `1/rate_hz`
//! steps, so the simulated joints keep real time. Undecodable messages on the trajectory
//! channel are counted and reported in the status; nothing a peer sends stops the loop.

use std::time::{Duration, Instant};

use lcm_transport::{Lcm, SubscribeOptions, now_utime};
use lcm_types::exo::JointTrajectoryT;

use crate::config::Config;
use controller::{Controller, Plant};

/// The trajectory channel's subscription: a queue ([`SubscribeOptions::default`]), not
/// the latest message only, for [`offer_queued`].
fn subscribe_trajectories(
    lcm: &Lcm,
    channel: &str,
) -> Result<lcm_transport::Subscription, lcm_transport::TransportError> {
    lcm.subscribe(&lcm_transport::escape(channel), SubscribeOptions::default())
}

/// Offers `controller` every message queued on the trajectory subscription `sub`, oldest
/// first: a garbage or refused message that comes after a good trajectory never hides it
/// (with a latest-only subscription it would, and the legs would start the step late, cut
/// short towards a reference already under way). Counts the undecodable ones in
/// `malformed`; says why a trajectory is refused once per reason in a row.
fn offer_queued(
    sub: &lcm_transport::Subscription,
    controller: &mut Controller,
    now: i64,
    malformed: &mut i64,
    last_rejection: &mut Option<String>,
) {
    while let Some(m) = sub.try_recv() {
        match m.decode::<JointTrajectoryT>() {
            Ok(t) => {
                // A rejected trajectory is usually repeated by its sender: say why once.
                if let Err(why) = controller.offer(&t, now)
                    && last_rejection.as_ref() != Some(&why)
                {
                    eprintln!("exoplan pid: trajectory rejected: {why}");
                    *last_rejection = Some(why);
                }
            }
            Err(e) => {
                *malformed += 1;
                if (*malformed as u64).is_power_of_two() {
                    eprintln!(
                        "exoplan pid: undecodable message on {} ({malformed} so far): {e}",
                        m.channel
                    );
                }
            }
        }
    }
}

/// Runs the controller on `plant` until `duration` passes (forever when `None`).
pub fn run(
    config: &Config,
    lcm: &Lcm,
    plant: &mut dyn Plant,
    duration: Option<Duration>,
) -> anyhow::Result<()> {
    let sub = subscribe_trajectories(lcm, &config.lcm.joint_trajectory_channel)?;
    run_on(config, lcm, &sub, plant, duration)
}

/// [`run`] on the trajectory subscription `sub`.
fn run_on(
    config: &Config,
    lcm: &Lcm,
    sub: &lcm_transport::Subscription,
    plant: &mut dyn Plant,
    duration: Option<Duration>,
) -> anyhow::Result<()> {
    let cfg = &config.pid;
    let channels = &config.lcm;
    let mut controller = Controller::new(cfg, &config.joints, plant.joint_names())?;
    let dt = 1.0 / cfg.rate_hz;
    let period = Duration::from_secs_f64(dt);
    let status_every = (cfg.rate_hz / cfg.status_rate_hz).round().max(1.0) as u64;
    let start = Instant::now();
    let start_utime = now_utime();
    let mut malformed: i64 = 0;
    let mut tick: u64 = 0;
    let mut last_rejection: Option<String> = None;
    eprintln!(
        "exoplan pid: {} Hz control, {} Hz status, trajectories on {}, status on {}",
        cfg.rate_hz, cfg.status_rate_hz, channels.joint_trajectory_channel, channels.joint_status_channel
    );
    loop {
        let due = start + period.mul_f64(tick as f64);
        if let Some(d) = duration
            && due.duration_since(start) >= d
        {
            return Ok(());
        }
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        // The tick's scheduled time, not the time it ran: a late tick caught up in a burst
        // still sees the reference of its own instant.
        let now = start_utime + (tick as f64 * dt * 1e6) as i64;
        offer_queued(sub, &mut controller, now, &mut malformed, &mut last_rejection);
        let tau = controller.tick(now, plant.state(), dt);
        plant.apply(tau, dt);
        if tick.is_multiple_of(status_every) {
            let transport = lcm.udpm_counters().malformed as i64;
            let status = controller.status(now, plant.state(), malformed + transport);
            if let Err(e) = lcm.publish_message(&channels.joint_status_channel, &status) {
                eprintln!("exoplan pid: publishing the status failed: {e}");
            }
        }
        tick += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use controller::SimulatedLegs;
    use planner_api::kinematics::JOINT_NAMES;

    /// A still trajectory of the six joints from `utime`, `q` rad each.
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

    /// A subscription that keeps every joint status of a short run.
    fn statuses(lcm: &Lcm, config: &Config) -> lcm_transport::Subscription {
        lcm.subscribe(
            &lcm_transport::escape(&config.lcm.joint_status_channel),
            SubscribeOptions {
                capacity: 10_000,
                ..SubscribeOptions::default()
            },
        )
        .unwrap()
    }

    /// The loop on the simulated legs for 0.3 s, a step starting 50 ms in and junk queued
    /// before it starts: the statuses it published, and when the step started.
    fn run_briefly() -> (Vec<lcm_types::exo::JointStatusT>, i64) {
        let config = Config::default();
        let lcm = Lcm::new("memq://").unwrap();
        let status = statuses(&lcm, &config);
        let sub = subscribe_trajectories(&lcm, &config.lcm.joint_trajectory_channel).unwrap();
        let step_utime = now_utime() + 50_000;
        lcm.publish_message(&config.lcm.joint_trajectory_channel, &still(step_utime, 0.1))
            .unwrap();
        lcm.publish(&config.lcm.joint_trajectory_channel, &[7; 40])
            .unwrap();
        let mut legs = SimulatedLegs::new([0.0; 6], config.pid.max_torque_nm);
        run_on(&config, &lcm, &sub, &mut legs, Some(Duration::from_millis(300))).unwrap();
        let statuses = std::iter::from_fn(|| status.try_recv())
            .map(|m| m.decode().unwrap())
            .collect();
        (statuses, step_utime)
    }

    #[test]
    fn the_loop_keeps_its_rates_on_its_own_schedule() {
        let pid = Config::default().pid;
        let before = now_utime();
        let (statuses, step_utime) = run_briefly();
        let after = now_utime();
        // 300 ticks at 1 kHz, a status every 10th, stamped at their scheduled instants.
        let period_us = (1e6 / pid.status_rate_hz).round() as i64;
        assert_eq!(statuses.len(), (0.3 * pid.status_rate_hz).round() as usize);
        assert!(statuses[0].utime >= before && statuses[statuses.len() - 1].utime <= after);
        for w in statuses.windows(2) {
            assert_eq!(
                w[1].utime - w[0].utime,
                period_us,
                "{} -> {}",
                w[0].utime,
                w[1].utime
            );
        }
        // The junk counted, the step taken and followed to its 0.1 rad.
        let last = &statuses[statuses.len() - 1];
        assert!(
            last.utime > step_utime + 100_000,
            "the step started late in the run"
        );
        assert_eq!((last.messages_malformed, last.trajectories_received), (1, 1));
        assert_eq!(last.commands_rejected, 0);
        assert!(
            last.q.iter().all(|q| (q - 0.1).abs() < 0.05),
            "not following the step: {:?}",
            last.q
        );
    }

    #[test]
    fn the_process_loop_runs_for_its_duration_and_reports() {
        let config = Config::default();
        let lcm = Lcm::new("memq://").unwrap();
        let status = statuses(&lcm, &config);
        let mut legs = SimulatedLegs::new([0.0; 6], config.pid.max_torque_nm);
        run(&config, &lcm, &mut legs, Some(Duration::from_millis(50))).unwrap();
        let n = std::iter::from_fn(|| status.try_recv()).count();
        assert_eq!(n, (0.05 * config.pid.status_rate_hz).round() as usize);
    }

    #[test]
    fn garbage_after_a_trajectory_does_not_hide_it() {
        let config = Config::default();
        let channel = &config.lcm.joint_trajectory_channel;
        let lcm = Lcm::new("memq://").unwrap();
        let sub = subscribe_trajectories(&lcm, channel).unwrap();
        let legs = SimulatedLegs::new([0.0; 6], config.pid.max_torque_nm);
        let mut controller = Controller::new(&config.pid, &config.joints, legs.joint_names()).unwrap();
        // A good step, then, before the next tick, junk and a trajectory refused (NaN).
        lcm.publish_message(channel, &still(1_000_000, 0.1)).unwrap();
        lcm.publish(channel, &[7; 40]).unwrap();
        lcm.publish_message(channel, &still(2_000_000, f64::NAN)).unwrap();
        let (mut malformed, mut said) = (0, None);
        offer_queued(&sub, &mut controller, 1_000_000, &mut malformed, &mut said);
        assert_eq!(
            controller.active_end_utime(),
            Some(2_000_000),
            "the good step is followed"
        );
        assert_eq!(malformed, 1, "the junk is counted");
        assert!(
            said.is_some_and(|w: String| w.contains("NaN")),
            "the refusal is said"
        );
        assert!(sub.try_recv().is_none(), "every queued message was offered");
    }
}
