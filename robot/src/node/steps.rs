//! What the node does with a frame: perceive it through the walker's view, publish the
//! foothold analysis, and plan the next step, by its own gait or a gait state machine's.

use gait::pipeline::plan_step;
use gait::view::Legs;
use gait::{GaitSource, GaitState, Step, choose_step};
use lcm_transport::now_utime;
use lcm_types::exo::SwingPlanT;
use perception::FootholdAnalysis;
use perception::memory::Odometry;
use std::sync::Arc;

use super::Node;
use crate::messages;

impl Node<'_> {
    pub(super) fn process(&mut self, utime: i64) {
        let c = self.config;
        let now = now_utime();
        // With the internal gait the measured legs are known: the self-filter removes
        // them, and the frame is fused at the pelvis their odometry gives.
        let poses = self.poses(now);
        let pelvis = poses
            .zip(self.sequencer.as_ref())
            .map(|(p, seq)| (p, p[seq.swing().other().index()].hip.x));
        let seen = self.view.see(
            &self.kept.cloud,
            pelvis.as_ref().map(|(poses, pelvis_y_m)| Legs {
                poses,
                pelvis_y_m: *pelvis_y_m,
            }),
            pelvis.map(|(_, pelvis_y_m)| Odometry {
                pelvis_y_m,
                yaw_rad: 0.0,
                t_s: utime.saturating_sub(self.start_utime) as f64 * 1e-6,
            }),
            c.pipeline(),
            &c.memory,
        );
        let frame = match seen {
            Ok(a) => a,
            Err(e) => {
                self.degraded = true;
                self.counters.last_error = format!("perception: {e}");
                return;
            }
        };
        self.counters.planned += 1;
        let mut footholds = std::mem::take(&mut self.kept.footholds_msg);
        messages::analysis_to_msg_into(&frame, utime, &mut footholds);
        self.publish(&c.lcm.footholds_channel, &footholds);
        self.kept.footholds_msg = footholds;
        if now >= self.step_end_utime {
            match c.gait.source {
                GaitSource::Internal => self.step_internal(&frame, utime, now),
                GaitSource::Lcm => self.step_lcm(&frame, utime, now),
            }
        }
        // Its buffers hold the next frame's analysis.
        self.view.recycle(frame);
    }

    /// The internal gait's next step, once the stance is known and double support is over.
    pub(super) fn step_internal(&mut self, frame: &FootholdAnalysis, utime: i64, now: i64) {
        let c = self.config;
        let Some(stance) = self.sequencer.as_ref().and_then(|s| s.ready(now)) else {
            return;
        };
        // No step from a stance the joints no longer confirm (the controller silent).
        if self.poses(now).is_none() {
            self.counters.last_error = format!(
                "no joint status for over stale_after_s = {} s: no step planned",
                c.node.stale_after_s
            );
            return;
        }
        let analysis = match self.view.plan_view(frame, c.pipeline()) {
            Ok(a) => a,
            Err(e) => {
                self.degraded = true;
                self.counters.last_error = format!("terrain memory: {e}");
                return;
            }
        };
        match choose_step(
            &analysis,
            &stance,
            c.pipeline(),
            self.planner,
            c.gait.footstep_options(&c.memory),
        )
        .step
        {
            Ok(safe) => {
                self.degraded = false;
                let start = self.send(&Step::Planned(safe.clone()), utime, now);
                if let Some(seq) = &mut self.sequencer {
                    seq.started(&safe.kinematics().joints, start);
                }
            }
            Err(no) => {
                self.degraded = true;
                let blocked = no.is_blocked();
                self.publish(
                    &c.lcm.swing_plan_channel,
                    &SwingPlanT {
                        utime,
                        backend: self.planner.name().to_owned(),
                        status: if blocked {
                            SwingPlanT::BLOCKED
                        } else {
                            SwingPlanT::INFEASIBLE
                        },
                        reason: no.to_string(),
                        clearance_m: f64::NAN,
                        ..SwingPlanT::default()
                    },
                );
                self.counters.last_error = format!("step not planned ({}): {no}", no.status());
            }
        }
    }

    /// A gait state machine's step: from a gait state in double support newer than the
    /// last step's end, or once from the `[node]` defaults.
    pub(super) fn step_lcm(&mut self, frame: &FootholdAnalysis, utime: i64, now: i64) {
        let c = self.config;
        let gait = match self.gait {
            Some((g, true, at)) if at >= self.step_end_utime => g,
            Some(_) => return,
            None if self.defaults_used => return,
            None => GaitState {
                swing: c.node.default_swing,
                support_heel_y_m: c.node.default_support_heel_y_m,
                goal_y_m: None,
            },
        };
        let step = match plan_step(frame, &gait, c.pipeline(), self.planner) {
            Ok((step, _)) => step,
            Err(e) => {
                self.degraded = true;
                self.counters.last_error = format!("planning: {e:#}");
                return;
            }
        };
        self.degraded = false;
        self.send(&step, utime, now);
        // A step not planned is tried again on the next frame of the same gait state (or
        // of the defaults, until one is planned).
        if matches!(step, Step::Planned(_)) {
            self.defaults_used |= self.gait.is_none();
        } else {
            self.step_end_utime = i64::MIN;
        }
    }

    /// Publishes the swing plan and, for a planned step, its joint trajectory starting
    /// `trajectory_lead_s` from `now`; returns that start.
    pub(super) fn send(&mut self, step: &Step, utime: i64, now: i64) -> i64 {
        let c = self.config;
        self.publish(
            &c.lcm.swing_plan_channel,
            &messages::step_to_plan_msg(step, self.planner.name(), utime),
        );
        let start = now + (c.node.trajectory_lead_s * 1e6) as i64;
        if let Step::Planned(safe) = step {
            let kinematics = safe.kinematics();
            let t = messages::trajectory_to_msg(&kinematics.joints, start);
            let duration = kinematics.joints.t_s.last().copied().unwrap_or(0.0);
            self.step_end_utime = gait::landing::end_utime(start, duration).unwrap_or(i64::MAX);
            self.counters.steps += 1;
            self.counters.last_error.clear();
            self.publish(&c.lcm.joint_trajectory_channel, &t);
            self.current = Some(Arc::new(t));
        } else {
            self.counters.last_error = match step {
                Step::Blocked { verdict } => format!("step not planned: swing track {verdict}"),
                Step::Infeasible { error, .. } => format!("step infeasible: {error}"),
                Step::Planned(_) => String::new(),
            };
        }
        start
    }
}
