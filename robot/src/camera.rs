//! `exoplan camera`: publishes a cloud (a rendered scenario or a file) or a depth image
//! at a fixed rate as a depth-camera node would, stamped with the time of publication;
//! optionally the scenario's walker as the gait state (standing in for a lab's gait
//! state machine).

use std::time::{Duration, Instant};

use lcm_transport::{Lcm, now_utime};
use lcm_types::exo::{DepthImageT, PointCloudT};
use perception::PointCloud;
use perception::io::{DepthImage, DepthIntrinsics};

use crate::config::Config;
use crate::messages;
use gait::GaitState;

/// One frame, as published.
pub enum Frame {
    /// A point cloud on the point-cloud channel.
    Cloud(PointCloudT),
    /// A depth image on the depth-image channel.
    Depth(DepthImageT),
}

impl Frame {
    /// A cloud frame.
    pub fn cloud(cloud: &PointCloud, frame_id: &str) -> Self {
        Self::Cloud(messages::cloud_to_msg(cloud, 0, frame_id))
    }

    /// A depth-image frame; the image must have the intrinsics' size.
    pub fn depth(image: &DepthImage, k: &DepthIntrinsics, frame_id: &str) -> anyhow::Result<Self> {
        anyhow::ensure!(
            (image.width, image.height) == (k.width, k.height),
            "the depth image is {}x{}, its intrinsics {}x{}",
            image.width,
            image.height,
            k.width,
            k.height
        );
        Ok(Self::Depth(DepthImageT {
            utime: 0,
            frame_id: frame_id.to_owned(),
            width: i32::try_from(image.width)?,
            height: i32::try_from(image.height)?,
            fx: k.fx,
            fy: k.fy,
            cx: k.cx,
            cy: k.cy,
            depth_scale_m: k.depth_scale_m,
            n: i32::try_from(image.depth.len())?,
            // The schema carries the unsigned depth bit for bit in int16.
            depth: image.depth.iter().map(|&d| d as i16).collect(),
        }))
    }

    fn describe(&self) -> String {
        match self {
            Self::Cloud(c) => format!("{} points", c.n),
            Self::Depth(d) => format!("{}x{} depth image", d.width, d.height),
        }
    }
}

/// What the camera publishes.
pub struct Frames {
    /// Every frame's content.
    pub frame: Frame,
    /// A gait state to publish with every frame.
    pub gait: Option<GaitState>,
}

/// Publishes `frames` at `rate_hz` until `duration` passes (forever when `None`).
pub fn run(
    config: &Config,
    lcm: &Lcm,
    frames: Frames,
    rate_hz: f64,
    duration: Option<Duration>,
) -> anyhow::Result<()> {
    anyhow::ensure!(
        rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= 1000.0,
        "--rate-hz {rate_hz} must be in (0, 1000]"
    );
    let ch = &config.lcm;
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    let Frames { mut frame, gait } = frames;
    let channel = match frame {
        Frame::Cloud(_) => &ch.point_cloud_channel,
        Frame::Depth(_) => &ch.depth_image_channel,
    };
    eprintln!(
        "exoplan camera: {} at {rate_hz} Hz on {channel}{}",
        frame.describe(),
        if gait.is_some() {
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
        if let Some(g) = &gait {
            lcm.publish_message(&ch.gait_state_channel, &messages::gait_to_msg(g, now))?;
        }
        match &mut frame {
            Frame::Cloud(m) => {
                m.utime = now;
                lcm.publish_message(channel, m)?;
            }
            Frame::Depth(m) => {
                m.utime = now;
                lcm.publish_message(channel, m)?;
            }
        }
    }
    Ok(())
}
