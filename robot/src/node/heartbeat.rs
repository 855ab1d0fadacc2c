//! The node's heartbeat: its state, counters and last error, and the fragmented frames
//! that never completed, reported with the fix.

use lcm_transport::{Subscription, now_utime};
use lcm_types::exo::PlannerStatusT;

use super::Node;
use crate::config::GaitSource;

impl Node<'_> {
    /// New incomplete fragmented messages since the last heartbeat, reported with the fix.
    pub(super) fn check_incomplete(&mut self) {
        let incomplete = self.lcm.udpm_counters().dropped;
        if incomplete > self.counters.incomplete_seen {
            let granted = self.lcm.recv_buffer().map_or(String::new(), |(_, g)| {
                format!(" (the kernel set a {}-byte receive buffer)", g / 2)
            });
            self.counters.last_error = format!(
                "{incomplete} fragmented messages never completed{granted}: frames larger than \
                 the receive buffer lose fragments; raise net.core.rmem_max and recv_buf_size in \
                 the URL, or send depth images (exo.depth_image_t) instead of clouds"
            );
            eprintln!("exoplan node: {}", self.counters.last_error);
            self.counters.incomplete_seen = incomplete;
        }
    }

    /// Why the node cannot step now, when it is waiting for something.
    pub(super) fn waiting(&self) -> Option<&str> {
        match (&self.sequencer, &self.gait) {
            (Some(seq), _) => seq.waiting_for.as_deref(),
            (None, None) => Some("no gait state received: one step planned from the [node] defaults"),
            (None, Some(_)) => None,
        }
    }

    /// The heartbeat, into `m` (its string's buffer kept).
    pub(super) fn status_into(&self, subs: &[&Subscription], m: &mut PlannerStatusT) {
        let k = &self.counters;
        let mut last_error = std::mem::take(&mut m.last_error);
        last_error.clear();
        last_error.push_str(match self.waiting() {
            Some(w) if k.last_error.is_empty() => w,
            _ => &k.last_error,
        });
        let udpm = self.lcm.udpm_counters();
        *m = PlannerStatusT {
            utime: now_utime(),
            state: if k.planned == 0 {
                PlannerStatusT::IDLE
            } else if self.degraded || self.waiting().is_some() {
                PlannerStatusT::DEGRADED
            } else {
                PlannerStatusT::RUNNING
            },
            using_default_gait: self.config.gait.source == GaitSource::Lcm && self.gait.is_none(),
            frames_received: k.received,
            frames_planned: k.planned,
            frames_dropped: subs[..2].iter().map(|s| s.dropped() as i64).sum(),
            frames_stale: k.stale,
            steps_planned: k.steps,
            messages_malformed: k.malformed + udpm.malformed as i64,
            messages_incomplete: udpm.dropped as i64,
            steps_landed: self.sequencer.as_ref().map_or(0, |s| s.landed() as i64),
            last_error,
        };
    }
}
