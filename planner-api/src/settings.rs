//! Settings, checked once: every section of the configuration validates itself
//! ([`Validate`]) into one error shape ([`SettingError`], naming the section, the key, the
//! value and what is accepted), and [`Checked`] is the proof that a section passed — what
//! the code that runs per frame and per step takes, so that it never checks again.

use std::ops::Deref;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A setting out of its range: its section and key as the configuration file spells them,
/// its value, and what is accepted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("[{section}] `{key}` = {value} is invalid: expected {expected}")]
pub struct SettingError {
    /// The section (`exo`, `perception.ground`, `planner.qp`, ...).
    pub section: &'static str,
    /// The key.
    pub key: &'static str,
    /// Its value, as written.
    pub value: String,
    /// What is accepted.
    pub expected: String,
}

impl SettingError {
    /// `key` of `section` is `value`, and should be `expected`.
    pub fn new(
        section: &'static str,
        key: &'static str,
        value: impl std::fmt::Display,
        expected: impl Into<String>,
    ) -> Self {
        Self {
            section,
            key,
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}

/// A section's settings that check themselves.
pub trait Validate {
    /// Its section in the configuration file.
    const SECTION: &'static str;

    /// Checks every key; the error names the first one out of range.
    fn validate(&self) -> Result<(), SettingError>;

    /// These settings, once they validate.
    fn checked(self) -> Result<Checked<Self>, SettingError>
    where
        Self: Sized,
    {
        Checked::new(self)
    }

    /// `key` is `value` and should be `expected`: the error of this section.
    fn invalid(
        key: &'static str,
        value: impl std::fmt::Display,
        expected: impl Into<String>,
    ) -> SettingError {
        SettingError::new(Self::SECTION, key, value, expected)
    }
}

/// Settings that passed their [`Validate::validate`]: made only by [`Checked::new`] (or a
/// checked change of checked settings), read through `Deref`. Deserialising one validates
/// it, so a configuration file is checked once, as it is read.
#[derive(Debug, Clone, PartialEq)]
pub struct Checked<T>(T);

impl<T: Validate> Checked<T> {
    /// `settings`, once they validate.
    pub fn new(settings: T) -> Result<Self, SettingError> {
        settings.validate()?;
        Ok(Self(settings))
    }

    /// A copy with `change` made, checked again.
    pub fn with(&self, change: impl FnOnce(&mut T)) -> Result<Self, SettingError>
    where
        T: Clone,
    {
        let mut changed = self.0.clone();
        change(&mut changed);
        Self::new(changed)
    }
}

impl<T> Checked<T> {
    /// The settings themselves.
    pub fn into_inner(self) -> T {
        self.0
    }
}

impl<T> Deref for Checked<T> {
    type Target = T;

    fn deref(&self) -> &T {
        &self.0
    }
}

impl<T> AsRef<T> for Checked<T> {
    fn as_ref(&self) -> &T {
        &self.0
    }
}

impl<T: Validate + Default> Default for Checked<T> {
    /// The defaults, which every section's tests prove valid.
    fn default() -> Self {
        let settings = T::default();
        debug_assert!(
            settings.validate().is_ok(),
            "[{}]'s defaults are invalid",
            T::SECTION
        );
        Self(settings)
    }
}

impl<T: Serialize> Serialize for Checked<T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(serializer)
    }
}

impl<'de, T: Deserialize<'de> + Validate> Deserialize<'de> for Checked<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        Self::new(T::deserialize(deserializer)?).map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    struct Speed {
        max_mps: f64,
    }

    impl Validate for Speed {
        const SECTION: &'static str = "speed";
        fn validate(&self) -> Result<(), SettingError> {
            match self.max_mps >= 0.0 {
                true => Ok(()),
                false => Err(Self::invalid("max_mps", self.max_mps, "at least 0")),
            }
        }
    }

    /// Only valid settings are checked; a change is checked again; reading one from a file
    /// checks it, naming the section and the key.
    #[test]
    fn only_valid_settings_are_checked() {
        let ok = Checked::new(Speed { max_mps: 1.0 }).unwrap();
        assert_eq!(ok.max_mps, 1.0);
        let e = Checked::new(Speed { max_mps: -1.0 }).unwrap_err();
        assert_eq!(
            e.to_string(),
            "[speed] `max_mps` = -1 is invalid: expected at least 0"
        );
        assert!(ok.with(|s| s.max_mps = -2.0).is_err());
        assert_eq!(ok.with(|s| s.max_mps = 2.0).unwrap().max_mps, 2.0);
        let read: Result<Checked<Speed>, _> = toml::from_str("max_mps = -3.0");
        assert!(read.unwrap_err().to_string().contains("[speed] `max_mps` = -3"));
    }
}
