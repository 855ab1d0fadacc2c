//! The one configuration file (TOML). Every section has defaults; unknown keys are errors.

use std::path::Path;

use anyhow::Context;
use planner_api::ExoParams;
use serde::{Deserialize, Serialize};

/// The documented default configuration, every key commented. A test proves that it
/// parses to [`Config::default`] and that it names every key.
pub const DEFAULT_TOML: &str = include_str!("default-config.toml");

/// exoplan's configuration.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// The user's and the exoskeleton's parameters.
    pub exo: ExoParams,
}

impl Config {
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

    /// Checks every section; errors name the key (as `section.key`) and the value.
    pub fn validate(&self) -> anyhow::Result<()> {
        self.exo.validate().context("in section [exo]")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_documented_default_is_the_default() {
        let parsed = Config::from_toml(DEFAULT_TOML, "default").unwrap();
        assert_eq!(parsed, Config::default());
    }

    /// Every key of the serialized default appears in the template, preceded by a comment.
    #[test]
    fn every_key_is_documented() {
        let value = toml::Value::try_from(Config::default()).unwrap();
        let lines: Vec<&str> = DEFAULT_TOML.lines().collect();
        let toml::Value::Table(sections) = value else {
            panic!("not a table")
        };
        for (section, body) in sections {
            assert!(
                lines.contains(&format!("[{section}]").as_str()),
                "section [{section}] missing"
            );
            let toml::Value::Table(keys) = body else { continue };
            for key in keys.keys() {
                let at = lines
                    .iter()
                    .position(|l| l.starts_with(&format!("{key} =")))
                    .unwrap_or_else(|| panic!("key {section}.{key} missing from the template"));
                assert!(
                    at > 0 && lines[at - 1].starts_with('#'),
                    "key {section}.{key} has no comment"
                );
            }
        }
    }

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
    }
}
