//! What the walker sees, frame after frame — the one path of the node, the walk and the
//! profile: the self-filter removes the walker's own legs (their measured pose, the
//! camera's mount from the previous frame's floor), perception analyses each frame after
//! the ones before ([`FrameStream`]: the last floor tried first, the frame cropped around
//! it), the terrain memory (with `[memory] enabled`) fuses every frame at the pelvis
//! odometry gives, and a step is planned from [`View::plan_view`]: the map's view, or the
//! frame alone.

use perception::memory::{MemorySettings, Odometry, TerrainMap};
use perception::self_filter::{Mount, Removed, SelfFilterScratch, remove_solids_into};
use perception::{FootholdAnalysis, FrameStream, PerceptionError, PointCloud, analyze};
use planner_api::Checked;
use planner_api::kinematics::LegPose;

use crate::legs::leg_solids;
use crate::pipeline::Settings;

/// The walker's measured legs in the camera's view.
#[derive(Debug, Clone, Copy)]
pub struct Legs<'a> {
    /// Both legs, world frame.
    pub poses: &'a [LegPose; 2],
    /// The pelvis's world y (m): the camera's place.
    pub pelvis_y_m: f64,
}

/// The walker's view, kept from frame to frame (its buffers too: a stream of frames
/// allocates nothing once they have grown).
#[derive(Debug, Default)]
pub struct View {
    stream: FrameStream,
    map: Option<TerrainMap>,
    /// The camera's pose from the newest frame's floor, for the self-filter.
    mount: Option<Mount>,
    filtered: PointCloud,
    removed: Removed,
    scratch: SelfFilterScratch,
}

/// The camera's pose that a frame's floor gives.
fn mount_of(a: &FootholdAnalysis) -> Mount {
    Mount {
        robot_from_optical: a.frame.robot_from_camera.rotation.to_rotation_matrix(),
        height_m: a.frame.camera_height_m,
    }
}

impl View {
    /// A view with no frame yet, with a terrain memory when `[memory] enabled`.
    pub fn new(memory: &Checked<MemorySettings>) -> Self {
        Self {
            map: memory.enabled.then(|| TerrainMap::new(memory)),
            ..Self::default()
        }
    }

    /// The terrain memory, when on.
    pub fn map(&self) -> Option<&TerrainMap> {
        self.map.as_ref()
    }

    /// Sees `cloud` (the camera's frame): with `legs` in view and `[memory] legs`, they
    /// are removed first; the frame is analysed after the earlier ones and, with
    /// `odometry`, fused into the terrain memory where it puts the pelvis.
    pub fn see(
        &mut self,
        cloud: &PointCloud,
        legs: Option<Legs<'_>>,
        odometry: Option<Odometry>,
        settings: Settings<'_>,
        memory: &MemorySettings,
    ) -> Result<FootholdAnalysis, PerceptionError> {
        let legs = legs.filter(|_| memory.legs);
        let frame = match legs {
            None => {
                self.removed.shadow.clear();
                self.stream.analyze(cloud, settings.exo, settings.perception)?
            }
            Some(legs) => {
                // The camera barely moves between frames: the previous frame's floor, or
                // this frame's on the first one.
                let mount = match self.mount {
                    Some(m) => m,
                    None => mount_of(&analyze(cloud, settings.exo, settings.perception)?),
                };
                let robot =
                    leg_solids(settings.exo, memory, legs.poses).map(|l| l.moved_back(legs.pelvis_y_m));
                remove_solids_into(
                    cloud,
                    (&mount, &robot, memory.self_filter_margin_m),
                    &mut self.scratch,
                    &mut self.filtered,
                    &mut self.removed,
                );
                self.stream
                    .analyze(&self.filtered, settings.exo, settings.perception)?
            }
        };
        self.mount = Some(mount_of(&frame));
        if let (Some(map), Some(at)) = (&mut self.map, odometry) {
            map.fuse(&frame, at);
        }
        Ok(frame)
    }

    /// The analysis a step is planned from: with the terrain memory, `frame` plus every
    /// remembered cell it does not see, less the floor the legs hid in it; without, the
    /// frame itself.
    pub fn plan_view(
        &self,
        frame: &FootholdAnalysis,
        settings: Settings<'_>,
    ) -> Result<FootholdAnalysis, PerceptionError> {
        match &self.map {
            Some(map) => map.analysis_hidden(frame, &self.removed.shadow, settings.exo, settings.perception),
            None => Ok(frame.clone()),
        }
    }

    /// Gives `frame`'s buffers back for the next frame's analysis.
    pub fn recycle(&mut self, frame: FootholdAnalysis) {
        self.stream.recycle(frame);
    }
}
