//! The node over `memq://`, in process: double-support gating, one plan per step, the
//! lead time, and the repeat and heartbeat rates — each judged on what the node published,
//! with deadlines and no dependence on how fast the frames are processed.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use lcm_transport::{Lcm, SubscribeOptions, Subscription, escape, now_utime};
use lcm_types::exo::{FootholdAnalysisT, GaitStateT, JointTrajectoryT, PlannerStatusT, SwingPlanT};
use planner_api::kinematics::Side;
use world::Scenario;
use world::synth::Preset;

use exoplan::Registry;
use exoplan::config::{Config, GaitSource};
use exoplan::messages;
use exoplan::pipeline::GaitState;

/// Every wait ends by this deadline, with a message.
const DEADLINE: Duration = Duration::from_secs(120);

/// A step lasts this long here (s): the test's frames all arrive while it is under way.
const STEP_S: f64 = 30.0;

fn config() -> Config {
    let mut c = Config::default();
    // A step that starts 2 s after it is sent and lasts 30 s: the frames sent after its
    // start arrive during it, and none may be planned into a new step.
    c.exo = c
        .exo
        .with(|s| {
            s.step_duration_s = STEP_S;
            s.max_step_duration_s = STEP_S;
        })
        .unwrap();
    c.node = c
        .node
        .with(|s| {
            s.trajectory_lead_s = 2.0;
            s.trajectory_repeat_hz = 20.0;
            s.status_rate_hz = 10.0;
            s.stale_after_s = 30.0;
        })
        .unwrap();
    // A gait state machine drives these tests.
    c.gait = c.gait.with(|s| s.source = GaitSource::Lcm).unwrap();
    // A point cloud over LCM does not know its camera's pixel pitch: the density test
    // needs it from the configuration.
    c.perception = c
        .perception
        .with(|s| s.pixel_pitch_rad = Preset::D455Small.intrinsics().pixel_pitch_rad())
        .unwrap();
    c
}

fn frame() -> lcm_types::exo::PointCloudT {
    let mut s = Scenario::from_toml(include_str!("../scenarios/thesis-a.toml"), "thesis-a").unwrap();
    s.camera.preset = Preset::D455Small;
    messages::cloud_to_msg(&s.render().cloud, now_utime(), "camera")
}

fn gait(double_support: bool) -> GaitStateT {
    let g = GaitState {
        swing: Side::Right,
        support_heel_y_m: 0.235,
        goal_y_m: None,
    };
    GaitStateT {
        double_support,
        ..messages::gait_to_msg(&g, now_utime())
    }
}

fn all(lcm: &Lcm, channel: &str) -> Subscription {
    lcm.subscribe(&escape(channel), SubscribeOptions::default())
        .unwrap()
}

/// Publishes the gait state and a fresh frame every 50 ms until `done` holds of the
/// footholds received so far (their count), failing at the deadline.
fn feed_until(
    lcm: &Lcm,
    c: &Config,
    g: &GaitStateT,
    footholds: &Subscription,
    seen: &mut usize,
    want: usize,
) {
    let start = Instant::now();
    let mut cloud = frame();
    while *seen < want {
        assert!(
            start.elapsed() < DEADLINE,
            "only {seen} of {want} foothold analyses by the deadline"
        );
        lcm.publish_message(
            &c.lcm.gait_state_channel,
            &GaitStateT {
                utime: now_utime(),
                ..g.clone()
            },
        )
        .unwrap();
        cloud.utime = now_utime();
        lcm.publish_message(&c.lcm.point_cloud_channel, &cloud).unwrap();
        while let Some(m) = footholds.recv_timeout(Duration::from_millis(50)) {
            m.decode::<FootholdAnalysisT>().unwrap();
            *seen += 1;
        }
    }
}

struct StopOnDrop<'a>(&'a AtomicBool);

impl Drop for StopOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

fn drain<M: lcm_types::Message>(sub: &Subscription) -> Vec<(i64, M)> {
    std::iter::from_fn(|| sub.try_recv())
        .map(|m| (m.recv_utime, m.decode::<M>().unwrap()))
        .collect()
}

#[test]
fn the_node_steps_only_in_double_support_once_per_step_after_its_lead_time() {
    let c = config();
    let lcm = Lcm::new("memq://").unwrap();
    let planner = Registry::with_builtins().build(&c.planner).unwrap();
    let footholds = all(&lcm, &c.lcm.footholds_channel);
    let trajectories = all(&lcm, &c.lcm.joint_trajectory_channel);
    let plans = all(&lcm, &c.lcm.swing_plan_channel);
    let statuses = all(&lcm, &c.lcm.planner_status_channel);
    let stop = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let node = scope
            .spawn(|| robot::node::run_until(&c, &lcm, planner.as_ref(), &|| stop.load(Ordering::Relaxed)));
        // However the checks below end (a failed assertion included), the node stops, so
        // the scope ends and the failure is reported instead of hanging.
        let _stop_on_exit = StopOnDrop(&stop);
        let mut seen = 0;

        // The gait state first: a frame before it would be planned with the defaults.
        let t0 = Instant::now();
        loop {
            assert!(t0.elapsed() < DEADLINE, "the node never took the gait state");
            let g = GaitStateT {
                utime: now_utime(),
                ..gait(false)
            };
            lcm.publish_message(&c.lcm.gait_state_channel, &g).unwrap();
            if let Some(m) = statuses.recv_timeout(Duration::from_millis(100))
                && !m.decode::<PlannerStatusT>().unwrap().using_default_gait
            {
                break;
            }
        }

        // Single support: frames are analysed, no step is planned.
        feed_until(&lcm, &c, &gait(false), &footholds, &mut seen, 4);
        assert!(
            drain::<JointTrajectoryT>(&trajectories).is_empty(),
            "a trajectory in single support"
        );
        assert!(
            drain::<SwingPlanT>(&plans).is_empty(),
            "a swing plan in single support"
        );

        // Double support: one step, starting the lead time after it was published.
        let t0 = Instant::now();
        let first = loop {
            assert!(t0.elapsed() < DEADLINE, "no trajectory in double support");
            let want = seen + 1;
            feed_until(&lcm, &c, &gait(true), &footholds, &mut seen, want);
            if let Some(m) = trajectories.recv_timeout(Duration::from_millis(10)) {
                break (m.recv_utime, m.decode::<JointTrajectoryT>().unwrap());
            }
        };
        // It starts the lead time after it was sent; memq delivers as it is published, so
        // the arrival is within a second of the send even on a busy machine.
        let lead_us = first.1.utime - first.0;
        let lead_s = c.node.trajectory_lead_s;
        assert!(
            lead_us <= (lead_s * 1e6) as i64 && lead_us > ((lead_s - 1.0) * 1e6) as i64,
            "the trajectory starts {lead_us} µs after it arrived, lead {lead_s} s"
        );
        let step_end = first.1.utime + (first.1.t_s.last().unwrap() * 1e6) as i64;
        assert!(
            (first.1.t_s.last().unwrap() - STEP_S).abs() < 1e-9,
            "a {STEP_S} s step"
        );

        // Frames once the step is under way: at least 6, for at least 3 s after it was
        // sent (the rates are judged over that span), all inside the step; analysed, never
        // re-planned.
        while now_utime() < first.1.utime {
            let target = seen + 1;
            feed_until(&lcm, &c, &gait(true), &footholds, &mut seen, target);
        }
        let during_from = seen;
        let target = seen + 6;
        feed_until(&lcm, &c, &gait(true), &footholds, &mut seen, target);
        while now_utime() < first.0 + 3_000_000 {
            let target = seen + 1;
            feed_until(&lcm, &c, &gait(true), &footholds, &mut seen, target);
        }
        assert!(now_utime() < step_end, "the test outlasted the {STEP_S} s step");
        assert!(seen - during_from >= 6);
        std::thread::sleep(Duration::from_millis(300));
        stop.store(true, Ordering::Relaxed);
        node.join().unwrap().unwrap();

        let repeats: Vec<(i64, JointTrajectoryT)> = drain(&trajectories);
        assert!(
            repeats.iter().all(|(_, t)| *t == first.1),
            "a second step was planned mid-step"
        );
        assert_eq!(
            drain::<SwingPlanT>(&plans).len(),
            1,
            "one swing plan for the one step"
        );

        // The repeat rate over the whole run after the first send, generously bounded.
        let last = repeats.last().map_or(first.0, |r| r.0);
        let span_s = (last - first.0) as f64 * 1e-6;
        let rate = repeats.len() as f64 / span_s;
        assert!(span_s > 2.0, "the repeats span only {span_s} s");
        assert!(
            rate > 0.25 * c.node.trajectory_repeat_hz && rate < 1.5 * c.node.trajectory_repeat_hz,
            "repeated at {rate:.1} Hz, configured {} Hz",
            c.node.trajectory_repeat_hz
        );

        // The heartbeat: counters never go back, its rate is the configured one, and the
        // last one counts the one step and the frames.
        let beats: Vec<(i64, PlannerStatusT)> = drain(&statuses);
        assert!(beats.len() >= 3, "{} heartbeats", beats.len());
        for w in beats.windows(2) {
            let (a, b) = (&w[0].1, &w[1].1);
            assert!(
                b.frames_received >= a.frames_received
                    && b.frames_planned >= a.frames_planned
                    && b.steps_planned >= a.steps_planned,
                "counters went back: {a:?} then {b:?}"
            );
        }
        let span_s = (beats.last().unwrap().0 - beats[0].0) as f64 * 1e-6;
        let rate = (beats.len() - 1) as f64 / span_s;
        assert!(
            rate > 0.25 * c.node.status_rate_hz && rate < 1.5 * c.node.status_rate_hz,
            "heartbeat at {rate:.1} Hz, configured {} Hz",
            c.node.status_rate_hz
        );
        let last = &beats.last().unwrap().1;
        assert_eq!(last.steps_planned, 1);
        assert!(!last.using_default_gait);
        assert!(
            last.frames_planned >= seen as i64 - 1,
            "{last:?} after {seen} analyses"
        );
    });
}

/// A node in the default internal gait that receives gait states says, in its heartbeat,
/// that it ignores them and which setting makes it follow them — and plans nothing from
/// them.
#[test]
fn the_internal_gait_says_it_ignores_gait_states() {
    let mut c = config();
    c.gait = c.gait.with(|s| s.source = GaitSource::Internal).unwrap();
    let lcm = Lcm::new("memq://").unwrap();
    let planner = Registry::with_builtins().build(&c.planner).unwrap();
    let statuses = all(&lcm, &c.lcm.planner_status_channel);
    let trajectories = all(&lcm, &c.lcm.joint_trajectory_channel);
    let stop = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let node = scope
            .spawn(|| robot::node::run_until(&c, &lcm, planner.as_ref(), &|| stop.load(Ordering::Relaxed)));
        let _stop_on_exit = StopOnDrop(&stop);
        let start = Instant::now();
        let said = loop {
            assert!(
                start.elapsed() < DEADLINE,
                "no heartbeat said the gait state is ignored"
            );
            lcm.publish_message(&c.lcm.gait_state_channel, &gait(true))
                .unwrap();
            let beats: Vec<(i64, PlannerStatusT)> = drain(&statuses);
            if let Some((_, b)) = beats
                .iter()
                .find(|(_, b)| b.last_error.contains("ignoring exo.gait_state_t"))
            {
                break b.last_error.clone();
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        assert!(said.contains("[gait] source = \"lcm\""), "{said}");
        assert!(
            trajectories.try_recv().is_none(),
            "a step was planned from a gait state"
        );
        stop.store(true, Ordering::Relaxed);
        node.join().unwrap().unwrap();
    });
}
