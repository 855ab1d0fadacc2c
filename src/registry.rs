//! The backend registry: a backend's name, in the config (`[planner] backend`) or on the
//! command line (`--backend`), becomes a `Box<dyn SwingPlanner>` built from the backend's
//! own `[planner.<section>]` table, deserialised with its own settings type. The built-in
//! backends are registered by [`Registry::with_builtins`] through [`Registry::register`],
//! the same call a lab uses for its own backend (`examples/custom_backend/main.rs`); a lab's
//! binary then runs the whole CLI with its registry ([`crate::cli::main`]).

use planner_api::SwingPlanner;
use serde::Serialize;
use serde::de::DeserializeOwned;

use robot::config::PlannerConfig;

/// What a backend's builder may fail with; shown after the section's name.
pub type BuildError = Box<dyn std::error::Error + Send + Sync>;

type Builder = Box<dyn Fn(Option<&toml::Value>) -> Result<Box<dyn SwingPlanner>, BuildError> + Send + Sync>;

/// Why the registry cannot give a planner.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// No backend of that name is registered.
    #[error("unknown planner backend `{name}`; registered backends: {}", known.join(", "))]
    UnknownBackend {
        /// The name asked for.
        name: String,
        /// The registered names.
        known: Vec<String>,
    },
    /// A `[planner]` key that is neither `backend` nor a registered backend's section.
    #[error("[planner] `{key}` is neither `backend` nor the section of a registered backend ({})", known.join(", "))]
    UnknownSection {
        /// The key.
        key: String,
        /// The registered sections.
        known: Vec<String>,
    },
    /// The backend's section does not parse, or its builder refuses a value.
    #[error("in section [planner.{section}] (backend `{backend}`): {source}")]
    Setting {
        /// The backend.
        backend: String,
        /// Its section.
        section: String,
        /// What its settings type or builder said.
        source: BuildError,
    },
    /// A second backend with a registered name.
    #[error("a backend named `{0}` is already registered")]
    Duplicate(String),
}

/// One registered backend: its name, a line about it, its settings section and builder.
pub struct Backend {
    name: String,
    about: String,
    section: String,
    documented: Option<String>,
    defaults: toml::Table,
    build: Builder,
}

impl std::fmt::Debug for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Backend")
            .field("name", &self.name)
            .field("section", &self.section)
            .finish_non_exhaustive()
    }
}

impl Backend {
    /// A backend called `name` whose builder takes its settings type `S`, deserialised from
    /// `[planner.<name>]` (or `S::default()` when the file has no such section).
    pub fn new<S, F, E>(name: &str, about: &str, build: F) -> Self
    where
        S: Serialize + DeserializeOwned + Default + 'static,
        F: Fn(S) -> Result<Box<dyn SwingPlanner>, E> + Send + Sync + 'static,
        E: Into<BuildError>,
    {
        let defaults = match toml::Value::try_from(S::default()) {
            Ok(toml::Value::Table(t)) => t,
            _ => toml::Table::new(),
        };
        Self {
            name: name.to_owned(),
            about: about.to_owned(),
            section: name.to_owned(),
            documented: None,
            defaults,
            build: Box::new(move |value| {
                let settings = match value {
                    None => S::default(),
                    Some(v) => v.clone().try_into::<S>()?,
                };
                build(settings).map_err(Into::into)
            }),
        }
    }

    /// Reads its settings from `[planner.<section>]` instead (backends sharing one).
    pub fn section(mut self, section: &str) -> Self {
        self.section = section.to_owned();
        self
    }

    /// The section's defaults as `config --print-default` prints them: a TOML body, every
    /// key commented (without it, the defaults are printed bare).
    pub fn documented(mut self, text: &str) -> Self {
        self.documented = Some(text.to_owned());
        self
    }

    /// The backend's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The line about it.
    pub fn about(&self) -> &str {
        &self.about
    }

    /// Its settings section under `[planner]`.
    pub fn section_name(&self) -> &str {
        &self.section
    }

    /// Its settings' defaults, as a TOML table.
    pub fn defaults(&self) -> &toml::Table {
        &self.defaults
    }

    /// The documented defaults, when given.
    pub fn documented_defaults(&self) -> Option<&str> {
        self.documented.as_deref()
    }

    fn build(&self, planner: &PlannerConfig) -> Result<Box<dyn SwingPlanner>, Error> {
        (self.build)(planner.sections.get(&self.section)).map_err(|source| Error::Setting {
            backend: self.name.clone(),
            section: self.section.clone(),
            source,
        })
    }
}

/// The backends a program knows, by name.
#[derive(Debug, Default)]
pub struct Registry {
    backends: Vec<Backend>,
}

fn boxed(p: impl SwingPlanner + 'static) -> Box<dyn SwingPlanner> {
    Box::new(p)
}

impl Registry {
    /// A registry without backends.
    pub fn new() -> Self {
        Self::default()
    }

    /// exoplan's own backends: `random` (the thesis's algorithm 10), `nelder-mead` and
    /// `particle-swarm` (argmin on the same cost; all three read `[planner.random]`), `qp`
    /// with `qp-bezier` and `qp-cubic` (`[planner.qp]`, the last two with its `shape`
    /// fixed, for studies that compare the shapes) and `qp-thesis` (`[planner.qp-thesis]`: the thesis's family solved
    /// exactly).
    pub fn with_builtins() -> Self {
        use backend_random::{Config as RandomConfig, Method, RandomPlanner};
        let mut r = Self::new();
        let random = |method: Method| {
            move |c: RandomConfig| RandomPlanner::new(RandomConfig { method, ..c }).map(boxed)
        };
        let builtins = [
            Backend::new(
                "random",
                "the thesis's randomized search (algorithm 10)",
                random(Method::Thesis),
            ),
            Backend::new(
                "nelder-mead",
                "argmin's Nelder–Mead on algorithm 10's cost",
                random(Method::NelderMead),
            ),
            Backend::new(
                "particle-swarm",
                "argmin's particle swarm on algorithm 10's cost",
                random(Method::ParticleSwarm),
            ),
        ];
        for b in builtins {
            // Distinct names in an empty registry: registering cannot fail.
            let _ = r.register(
                b.section("random")
                    .documented(backend_random::DOCUMENTED_DEFAULTS),
            );
        }
        let qp = |name: &'static str, shape: Option<backend_qp::Shape>| {
            move |c: backend_qp::Config| {
                let shape = shape.unwrap_or(c.shape);
                backend_qp::QpPlanner::new(backend_qp::Config { shape, ..c }).map(|p| boxed(p.named(name)))
            }
        };
        let qps = [
            Backend::new(
                "qp",
                "the swing height as a convex QP solved by Clarabel, of [planner.qp] shape",
                qp("qp", None),
            ),
            Backend::new(
                "qp-bezier",
                "qp with shape = \"bezier\": one Bezier curve",
                qp("qp-bezier", Some(backend_qp::Shape::Bezier)),
            ),
            Backend::new(
                "qp-cubic",
                "qp with shape = \"cubic\": the thesis's cubicpolytraj through waypoints",
                qp("qp-cubic", Some(backend_qp::Shape::Cubic)),
            ),
        ];
        for b in qps {
            let _ = r.register(b.section("qp").documented(backend_qp::DOCUMENTED_DEFAULTS));
        }
        let _ = r.register(
            Backend::new(
                "qp-thesis",
                "the thesis's own curve family solved exactly: the lowest peak over (mult, height)",
                |c: backend_qp::ThesisConfig| backend_qp::ThesisOptimum::new(c).map(boxed),
            )
            .documented(backend_qp::THESIS_DOCUMENTED_DEFAULTS),
        );
        r
    }

    /// Adds `backend`; a name already registered is an error.
    pub fn register(&mut self, backend: Backend) -> Result<&mut Self, Error> {
        if self.get(&backend.name).is_some() {
            return Err(Error::Duplicate(backend.name));
        }
        self.backends.push(backend);
        Ok(self)
    }

    /// The registered backends, in registration order.
    pub fn backends(&self) -> &[Backend] {
        &self.backends
    }

    /// The registered names.
    pub fn names(&self) -> Vec<&str> {
        self.backends.iter().map(|b| b.name.as_str()).collect()
    }

    fn get(&self, name: &str) -> Option<&Backend> {
        self.backends.iter().find(|b| b.name == name)
    }

    fn unknown(&self, name: &str) -> Error {
        Error::UnknownBackend {
            name: name.to_owned(),
            known: self.names().into_iter().map(str::to_owned).collect(),
        }
    }

    /// Builds the configured backend (`planner.backend`) from its section.
    pub fn build(&self, planner: &PlannerConfig) -> Result<Box<dyn SwingPlanner>, Error> {
        self.build_named(&planner.backend, planner)
    }

    /// Builds the backend `name` from its section of `planner`.
    pub fn build_named(&self, name: &str, planner: &PlannerConfig) -> Result<Box<dyn SwingPlanner>, Error> {
        self.get(name).ok_or_else(|| self.unknown(name))?.build(planner)
    }

    /// Checks the whole `[planner]` section: every key is `backend` or a registered
    /// backend's section, every section present is valid for every backend reading it, and
    /// the configured backend is registered.
    pub fn check(&self, planner: &PlannerConfig) -> Result<(), Error> {
        for key in planner.sections.keys() {
            if !self.backends.iter().any(|b| &b.section == key) {
                let mut known: Vec<String> = self.backends.iter().map(|b| b.section.clone()).collect();
                known.sort();
                known.dedup();
                return Err(Error::UnknownSection {
                    key: key.clone(),
                    known,
                });
            }
        }
        for b in self
            .backends
            .iter()
            .filter(|b| planner.sections.contains_key(&b.section))
        {
            b.build(planner)?;
        }
        self.build(planner).map(drop)
    }

    /// The documented default configuration: every section, the registered backends'
    /// included, every key commented.
    pub fn default_toml(&self) -> String {
        let mut out = String::from(robot::config::DEFAULT_TOML);
        out.push_str("\n[planner]\n# The swing planner, one of the registered backends:\n");
        for b in &self.backends {
            out.push_str(&format!(
                "#   {}: {} ([planner.{}])\n",
                b.name, b.about, b.section
            ));
        }
        // The default backend when registered, else the first: what is printed checks.
        let default = PlannerConfig::default().backend;
        let backend = match self.get(&default) {
            Some(_) => default.as_str(),
            None => self
                .backends
                .first()
                .map_or(default.as_str(), |b| b.name.as_str()),
        };
        out.push_str(&format!("backend = \"{backend}\"\n"));
        let mut printed: Vec<&str> = Vec::new();
        for b in &self.backends {
            if printed.contains(&b.section.as_str()) {
                continue;
            }
            printed.push(&b.section);
            let users: Vec<&str> = self
                .backends
                .iter()
                .filter(|o| o.section == b.section)
                .map(|o| o.name.as_str())
                .collect();
            out.push_str(&format!(
                "\n[planner.{}]\n# Settings of {}.\n",
                b.section,
                users.join(", ")
            ));
            match &b.documented {
                Some(text) => out.push_str(text),
                None => out.push_str(&toml::to_string(&b.defaults).unwrap_or_default()),
            }
        }
        out
    }
}

#[cfg(test)]
mod tests;
