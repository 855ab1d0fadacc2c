//! `exoplan camera`: publishes a cloud (a rendered scenario or a file) at a fixed rate as
//! a depth-camera node would, stamped with the time of publication; optionally the
//! scenario's walker as the gait state (standing in for a lab's gait state machine).

use std::time::{Duration, Instant};

use lcm_transport::{Lcm, now_utime};
use perception::PointCloud;

use crate::config::Config;
use crate::messages;
use crate::pipeline::GaitState;

/// What the camera publishes.
pub struct Frames {
    /// The cloud of every frame.
    pub cloud: PointCloud,
    /// The `frame_id` of the messages.
    pub frame_id: String,
    /// A gait state to publish with every frame.
    pub gait: Option<GaitState>,
}

/// Publishes `frames` at `rate_hz` until `duration` passes (forever when `None`).
pub fn run(
    config: &Config,
    lcm: &Lcm,
    frames: &Frames,
    rate_hz: f64,
    duration: Option<Duration>,
) -> anyhow::Result<()> {
    anyhow::ensure!(
        rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= 1000.0,
        "--rate-hz {rate_hz} must be in (0, 1000]"
    );
    let ch = &config.lcm;
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    let mut msg = messages::cloud_to_msg(&frames.cloud, 0, &frames.frame_id);
    eprintln!(
        "exoplan camera: {} points at {rate_hz} Hz on {}{}",
        frames.cloud.len(),
        ch.point_cloud_channel,
        if frames.gait.is_some() {
            format!(", gait state on {}", ch.gait_state_channel)
        } else {
            String::new()
        }
    );
    let start = Instant::now();
    for k in 0u64.. {
        let due = start + period.mul_f64(k as f64);
        if duration.is_some_and(|d| due - start >= d) {
            break;
        }
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let now = now_utime();
        if let Some(g) = &frames.gait {
            lcm.publish_message(&ch.gait_state_channel, &messages::gait_to_msg(g, now))?;
        }
        msg.utime = now;
        lcm.publish_message(&ch.point_cloud_channel, &msg)?;
    }
    Ok(())
}
