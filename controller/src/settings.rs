//! The `[pid]` section: the controller's gains, rates, torque limit and watchdog.

use planner_api::{SettingError, Validate};
use serde::{Deserialize, Serialize};

/// Joint PID gains, torque limit and watchdog (used by the PID process; its joint limits
/// are the shared `[joints]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidConfig {
    /// Control rate (Hz).
    pub rate_hz: f64,
    /// Status publication rate (Hz).
    pub status_rate_hz: f64,
    /// Proportional gain (N·m/rad).
    pub kp: f64,
    /// Integral gain (N·m/(rad·s)).
    pub ki: f64,
    /// Derivative gain (N·m·s/rad).
    pub kd: f64,
    /// Torque limit (N·m).
    pub max_torque_nm: f64,
    /// Hold position when no trajectory arrives within this time (s).
    pub watchdog_s: f64,
}

impl Default for PidConfig {
    fn default() -> Self {
        Self {
            rate_hz: 1000.0,
            status_rate_hz: 100.0,
            kp: 400.0,
            ki: 20.0,
            kd: 40.0,
            max_torque_nm: 120.0,
            watchdog_s: 0.2,
        }
    }
}

impl Validate for PidConfig {
    const SECTION: &'static str = "pid";

    /// Checks every value; the error names the key and the value.
    fn validate(&self) -> Result<(), SettingError> {
        for (k, v) in [
            ("rate_hz", self.rate_hz),
            ("status_rate_hz", self.status_rate_hz),
            ("max_torque_nm", self.max_torque_nm),
            ("watchdog_s", self.watchdog_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Self::invalid(k, v, "a finite value > 0"));
            }
        }
        for (k, v) in [("kp", self.kp), ("ki", self.ki), ("kd", self.kd)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Self::invalid(k, v, "a finite value >= 0"));
            }
        }
        Ok(())
    }
}
