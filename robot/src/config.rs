//! The one configuration file (TOML). Every section has defaults; unknown keys are errors.

use std::path::Path;

use anyhow::Context;
pub use gait::settings::{DEFAULT_LOOKAHEAD_STEPS, GaitConfig, GaitSource, MAX_LOOKAHEAD_STEPS, Policy};
use perception::PerceptionSettings;
use planner_api::kinematics::{self, Side};
use planner_api::{Checked, ExoParams, JointLimits, SettingError, Validate};

pub use controller::PidConfig;
use serde::{Deserialize, Serialize};

/// The documented default configuration, every key commented. A test proves that it
/// parses to [`Config::default`] and that it names every key.
pub const DEFAULT_TOML: &str = include_str!("default-config.toml");

/// The backend exoplan plans with unless the config says otherwise.
pub const DEFAULT_BACKEND: &str = "qp";

/// The planner backend and each backend's own settings section, kept as TOML: a backend
/// deserialises its `[planner.<section>]` with its own settings type when the registry
/// builds it (`crate::registry`), so this file knows no backend. Keys other than
/// `backend` are checked by the registry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlannerConfig {
    /// Which backend plans.
    pub backend: String,
    /// The backends' sections, by name.
    #[serde(flatten)]
    pub sections: toml::Table,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            backend: DEFAULT_BACKEND.into(),
            sections: toml::Table::new(),
        }
    }
}

/// LCM connection and channel names (used by the LCM processes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LcmConfig {
    /// Provider URL; empty means `LCM_DEFAULT_URL` or liblcm's default.
    pub url: String,
    /// Point clouds in.
    pub point_cloud_channel: String,
    /// Depth images in.
    pub depth_image_channel: String,
    /// Gait state in.
    pub gait_state_channel: String,
    /// Foothold analysis out.
    pub footholds_channel: String,
    /// Swing plan out.
    pub swing_plan_channel: String,
    /// Joint trajectory out.
    pub joint_trajectory_channel: String,
    /// Joint status out (PID process).
    pub joint_status_channel: String,
    /// Planner heartbeat out.
    pub planner_status_channel: String,
}

impl Default for LcmConfig {
    fn default() -> Self {
        Self {
            url: String::new(),
            point_cloud_channel: "EXO_POINT_CLOUD".into(),
            depth_image_channel: "EXO_DEPTH_IMAGE".into(),
            gait_state_channel: "EXO_GAIT_STATE".into(),
            footholds_channel: "EXO_FOOTHOLDS".into(),
            swing_plan_channel: "EXO_SWING_PLAN".into(),
            joint_trajectory_channel: "EXO_JOINT_TRAJECTORY".into(),
            joint_status_channel: "EXO_JOINT_STATUS".into(),
            planner_status_channel: "EXO_PLANNER_STATUS".into(),
        }
    }
}

/// The planner node (used by `exoplan node`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeConfig {
    /// Swing leg while no gait state has arrived.
    pub default_swing: Side,
    /// Support heel y (m) while no gait state has arrived.
    pub default_support_heel_y_m: f64,
    /// A new step's joint trajectory starts this long after it is planned (s), so the
    /// controller receives it before it begins.
    pub trajectory_lead_s: f64,
    /// The current joint trajectory is repeated at this rate (Hz): the controller's
    /// watchdog sees a live planner.
    pub trajectory_repeat_hz: f64,
    /// Frames older than this (by their utime) are counted and skipped (s).
    pub stale_after_s: f64,
    /// Heartbeat rate (Hz).
    pub status_rate_hz: f64,
}

impl Default for NodeConfig {
    fn default() -> Self {
        Self {
            default_swing: kinematics::DEFAULT_SWING,
            default_support_heel_y_m: kinematics::DEFAULT_SUPPORT_HEEL_Y_M,
            trajectory_lead_s: 0.3,
            trajectory_repeat_hz: 20.0,
            stale_after_s: 0.5,
            status_rate_hz: 1.0,
        }
    }
}

impl Validate for NodeConfig {
    const SECTION: &'static str = "node";

    fn validate(&self) -> Result<(), SettingError> {
        for (k, v, lo, hi) in [
            (
                "default_support_heel_y_m",
                self.default_support_heel_y_m,
                -kinematics::MAX_SUPPORT_HEEL_Y_M,
                kinematics::MAX_SUPPORT_HEEL_Y_M,
            ),
            ("trajectory_lead_s", self.trajectory_lead_s, 0.0, 5.0),
            ("trajectory_repeat_hz", self.trajectory_repeat_hz, 1.0, 1000.0),
            ("stale_after_s", self.stale_after_s, 0.001, 60.0),
            ("status_rate_hz", self.status_rate_hz, 0.01, 100.0),
        ] {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(Self::invalid(k, v, format!("in [{lo}, {hi}]")));
            }
        }
        Ok(())
    }
}

impl Validate for LcmConfig {
    const SECTION: &'static str = "lcm";

    /// The URL, when one is given, as liblcm reads it.
    fn validate(&self) -> Result<(), SettingError> {
        if self.url.is_empty() {
            return Ok(());
        }
        lcm_transport::Url::parse(&self.url)
            .map(|_| ())
            .map_err(|e| Self::invalid("url", format!("{:?}", self.url), format!("an LCM URL ({e})")))
    }
}

/// exoplan's configuration.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// The user's and the exoskeleton's parameters.
    pub exo: Checked<ExoParams>,
    /// The joint limits, shared by the planner's gates and the joint controller.
    pub joints: Checked<JointLimits>,
    /// Perception.
    pub perception: Checked<PerceptionSettings>,
    /// The planner backend (its sections checked by the registry that builds it).
    pub planner: PlannerConfig,
    /// LCM.
    pub lcm: Checked<LcmConfig>,
    /// The joint PID controller.
    pub pid: Checked<PidConfig>,
    /// The planner node.
    pub node: Checked<NodeConfig>,
    /// The node's step sequencing.
    pub gait: Checked<GaitConfig>,
    /// The terrain memory.
    pub memory: Checked<perception::memory::MemorySettings>,
}

impl Config {
    /// The sections the pipeline reads.
    pub fn pipeline(&self) -> gait::Settings<'_> {
        gait::Settings {
            exo: &self.exo,
            joints: &self.joints,
            perception: &self.perception,
        }
    }

    /// The LCM URL: the configuration's, else `LCM_DEFAULT_URL`, else liblcm's default.
    pub fn lcm_url(&self) -> String {
        if !self.lcm.url.is_empty() {
            return self.lcm.url.clone();
        }
        std::env::var(lcm_transport::url::ENV_VAR)
            .ok()
            .filter(|s| !s.trim().is_empty())
            .unwrap_or_else(|| lcm_transport::url::DEFAULT_URL.to_owned())
    }

    /// Parses and validates a configuration text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> anyhow::Result<Self> {
        let config: Config =
            toml::from_str(text).with_context(|| format!("{origin}: not a valid exoplan config"))?;
        config
            .validate()
            .with_context(|| format!("{origin}: invalid value"))?;
        Ok(config)
    }

    /// Reads, parses and validates a configuration file.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read config {}", path.display()))?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// Checks every section but the backends' own (the registry checks those: see
    /// Checks what no single section can (each section checked itself as it was read):
    /// the terrain memory lies within what perception voxelises, the crop around the
    /// region.
    pub fn validate(&self) -> Result<(), SettingError> {
        if !self.memory.enabled {
            return Ok(());
        }
        let region = self.perception.region(&self.exo);
        let margin = self.perception.crop_margin_m;
        let within = |key, value: f64, limit: f64, what: &str| match value <= limit {
            true => Ok(()),
            false => Err(perception::memory::MemorySettings::invalid(
                key,
                value,
                format!(
                    "at most {limit:.3} m, what perception sees {what} with [perception] \
                     `crop_margin_m` = {margin}: widen the margin or shrink the map"
                ),
            )),
        };
        within(
            "half_width_m",
            self.memory.half_width_m,
            region.half_width_m + margin,
            "beside the walker",
        )?;
        within("ahead_m", self.memory.ahead_m, region.horizon_m + margin, "ahead")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let err = Config::from_toml("[exo]\nfoot_lenght_m = 0.2\n", "t.toml").unwrap_err();
        assert!(format!("{err:#}").contains("foot_lenght_m"), "{err:#}");
        let err = Config::from_toml("[exoo]\n", "t.toml").unwrap_err();
        assert!(format!("{err:#}").contains("exoo"), "{err:#}");
        let err = Config::from_toml("[exo]\nhip_height_m = 2.0\n", "t.toml").unwrap_err();
        let text = format!("{err:#}");
        assert!(text.contains("hip_height_m") && text.contains('2'), "{text}");
        let err = Config::from_toml("[exo]\nfoot_length_m = \"long\"\n", "t.toml").unwrap_err();
        assert!(format!("{err:#}").contains("foot_length_m"), "{err:#}");
        let err = Config::from_toml("[perception.ground]\nthreshold_m = -1.0\n", "t.toml").unwrap_err();
        assert!(format!("{err:#}").contains("threshold_m"), "{err:#}");
        // A map wider than the crop perception makes is named; an unbounded crop takes it.
        let wide = "[memory]\nenabled = true\nhalf_width_m = 1.5\n";
        let err = Config::from_toml(wide, "t.toml").unwrap_err();
        assert!(format!("{err:#}").contains("crop_margin_m"), "{err:#}");
        Config::from_toml(&format!("{wide}[perception]\ncrop_margin_m = inf\n"), "t.toml").unwrap();
        let long = "[memory]\nenabled = true\nahead_m = 5.0\n";
        assert!(format!("{:#}", Config::from_toml(long, "t.toml").unwrap_err()).contains("ahead_m"));
        // The joint limits: an inverted range and a NaN name their keys; the old [pid]
        // copies are gone.
        let err = Config::from_toml("[joints]\nknee_min_deg = 160.0\n", "t.toml").unwrap_err();
        assert!(
            format!("{err:#}").contains("[joints] `knee_min_deg` = 160"),
            "{err:#}"
        );
        let err = Config::from_toml("[joints]\nmax_rate_rad_s = nan\n", "t.toml").unwrap_err();
        assert!(format!("{err:#}").contains("max_rate_rad_s"), "{err:#}");
        let err = Config::from_toml("[pid]\nmax_rate_rad_s = 6.0\n", "t.toml").unwrap_err();
        assert!(format!("{err:#}").contains("max_rate_rad_s"), "{err:#}");
        let err = Config::from_toml("[exo]\nankle = \"floppy\"\n", "t.toml").unwrap_err();
        assert!(format!("{err:#}").contains("floppy"), "{err:#}");
        let err = Config::from_toml("[exo]\nmax_step_duration_s = 0.5\n", "t.toml").unwrap_err();
        assert!(format!("{err:#}").contains("max_step_duration_s"), "{err:#}");
    }
}
