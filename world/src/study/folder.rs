//! A walk study's output folder: `study.toml` (what the study is: suite, backends, shard,
//! configuration), `walks.partial.csv` while it runs (every finished walk appended and
//! flushed, so an interrupt loses only the walks under way) and `walks.csv` when it ends.
//! A resumed study keeps the rows of the same study and walks the rest; shards of one
//! study merge into the rows of one run.

use std::collections::BTreeSet;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, anyhow, bail, ensure};
use robot::config::Config;
use serde::{Deserialize, Serialize};

use super::shard::Shard;
use super::walks::{self, Job, Key, WalkRow};

/// What a study is: the same identity, the same walks.
#[derive(Debug, Clone, PartialEq)]
pub struct Identity {
    /// The exoplan that walked it (its version).
    pub version: String,
    /// `--suite`.
    pub suite: String,
    /// `--seed` (of generated suites).
    pub seed: u64,
    /// The suite's courses, in its order (the whole suite, every shard).
    pub courses: Vec<String>,
    /// `--backends`.
    pub backends: Vec<String>,
    /// `--shard`.
    pub shard: Shard,
    /// The configuration the walks ran with.
    pub config: Config,
}

/// `study.toml` as written: the shard as `K/N`.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Stored {
    version: String,
    suite: String,
    seed: u64,
    courses: Vec<String>,
    backends: Vec<String>,
    shard: String,
    config: Config,
}

impl Identity {
    /// `study.toml`.
    pub fn to_toml(&self) -> anyhow::Result<String> {
        let stored = Stored {
            version: self.version.clone(),
            suite: self.suite.clone(),
            seed: self.seed,
            courses: self.courses.clone(),
            backends: self.backends.clone(),
            shard: self.shard.to_string(),
            config: self.config.clone(),
        };
        Ok(toml::to_string(&stored)?)
    }

    /// Reads `study.toml` text (`what` names it in errors).
    pub fn from_toml(text: &str, what: &str) -> anyhow::Result<Self> {
        let s: Stored = toml::from_str(text).with_context(|| format!("{what} is not a study.toml"))?;
        Ok(Self {
            version: s.version,
            suite: s.suite,
            seed: s.seed,
            courses: s.courses,
            backends: s.backends,
            shard: s.shard.parse().map_err(|e: String| anyhow!("{what}: {e}"))?,
            config: s.config,
        })
    }
}

/// The files of a study's folder.
fn files(out: &Path) -> [PathBuf; 3] {
    ["study.toml", "walks.csv", "walks.partial.csv"].map(|f| out.join(f))
}

/// A study under way in its folder: the rows it keeps, and the partial file its walks are
/// appended to.
pub struct Running {
    /// The rows of an earlier run of the same study, kept.
    pub kept: Vec<WalkRow>,
    partial: Mutex<std::fs::File>,
    out: PathBuf,
    identity: Identity,
}

impl Running {
    /// Starts the study `identity` of the walks `jobs` in `out`. With `resume`, the rows
    /// of an earlier run of the same study there (finished or interrupted) are kept;
    /// otherwise, or with nothing to resume, it starts afresh.
    pub fn start(out: &Path, identity: &Identity, jobs: &[Job<'_>], resume: bool) -> anyhow::Result<Self> {
        std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
        let [study, csv, partial] = files(out);
        let text = identity.to_toml()?;
        let mut kept = Vec::new();
        if resume && !study.exists() && (csv.exists() || partial.exists()) {
            bail!(
                "--resume: {} holds walks but no study.toml, so what they are a study of is unknown; \
                 move them away or write this study to another --out",
                out.display()
            );
        }
        if resume && study.exists() {
            let before = Identity::from_toml(&read(&study)?, &study.display().to_string())?;
            if before != *identity {
                bail!(
                    "--resume: {} is another study ({}); resume it with the same suite, backends, shard and \
                     configuration, or write this one to another --out",
                    out.display(),
                    difference(&before, identity)
                );
            }
            kept = if csv.exists() {
                walks::parse_csv(&read(&csv)?, &csv.display().to_string(), false)?
            } else if partial.exists() {
                walks::parse_csv(&read(&partial)?, &partial.display().to_string(), true)?
            } else {
                Vec::new()
            };
            let wanted: BTreeSet<Key> = jobs.iter().map(Job::key).collect();
            if let Some(r) = kept.iter().find(|r| !wanted.contains(&r.key())) {
                bail!(
                    "--resume: {} holds course {} with {} and {}, which this study does not walk",
                    out.display(),
                    r.course,
                    r.backend,
                    r.footsteps
                );
            }
        }
        // In an order an interrupt cannot spoil: the kept rows to a fresh partial file (in
        // one rename), then the old finished file away, then what the study is.
        let fresh = out.join("walks.partial.csv.new");
        let mut body = walks::csv_header();
        for r in &kept {
            body.push_str(&walks::csv_line(r)?);
        }
        std::fs::write(&fresh, body).with_context(|| format!("cannot write {}", fresh.display()))?;
        std::fs::rename(&fresh, &partial).with_context(|| format!("cannot write {}", partial.display()))?;
        match std::fs::remove_file(&csv) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(e).with_context(|| format!("cannot remove {}", csv.display()));
            }
            _ => {}
        }
        std::fs::write(&study, text).with_context(|| format!("cannot write {}", study.display()))?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&partial)
            .with_context(|| format!("cannot append to {}", partial.display()))?;
        Ok(Self {
            kept,
            partial: Mutex::new(file),
            out: out.to_owned(),
            identity: identity.clone(),
        })
    }

    /// The keys of the kept rows: the walks not to walk again.
    pub fn done(&self) -> BTreeSet<Key> {
        self.kept.iter().map(WalkRow::key).collect()
    }

    /// Appends a finished walk's row and flushes it to disk.
    pub fn append(&self, row: &WalkRow) -> anyhow::Result<()> {
        let line = walks::csv_line(row)?;
        let mut file = self
            .partial
            .lock()
            .map_err(|_| anyhow!("a walk failed while writing walks.partial.csv"))?;
        file.write_all(line.as_bytes())?;
        file.sync_data()?;
        Ok(())
    }

    /// Ends the study with its new rows: writes it ([`write()`]) and removes the partial
    /// file; returns the rows as read back from `walks.csv`.
    pub fn finish(self, new: Vec<WalkRow>) -> anyhow::Result<Vec<WalkRow>> {
        let [_, _, partial] = files(&self.out);
        let mut rows = self.kept;
        rows.extend(new);
        let rows = write(&self.out, &self.identity, &rows)?;
        drop(self.partial);
        std::fs::remove_file(&partial).with_context(|| format!("cannot remove {}", partial.display()))?;
        Ok(rows)
    }
}

/// Writes a finished study to `out`: `study.toml` and `walks.csv` (sorted); returns the
/// rows as read back from the file, so that what is summarised is what is on disk.
pub fn write(out: &Path, identity: &Identity, rows: &[WalkRow]) -> anyhow::Result<Vec<WalkRow>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let [study, csv, _] = files(out);
    std::fs::write(&study, identity.to_toml()?)
        .with_context(|| format!("cannot write {}", study.display()))?;
    let text = walks::csv(rows)?;
    // Written whole or not at all: an interrupt here leaves the partial file to resume.
    let fresh = out.join("walks.csv.new");
    std::fs::write(&fresh, &text).with_context(|| format!("cannot write {}", fresh.display()))?;
    std::fs::rename(&fresh, &csv).with_context(|| format!("cannot write {}", csv.display()))?;
    walks::parse_csv(&text, &csv.display().to_string(), false)
}

fn read(path: &Path) -> anyhow::Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))
}

/// What differs between two studies, in words.
fn difference(a: &Identity, b: &Identity) -> String {
    let mut out = Vec::new();
    if a.version != b.version {
        out.push(format!("exoplan {} there, {} here", a.version, b.version));
    }
    if a.suite != b.suite {
        out.push(format!("suite {} there, {} here", a.suite, b.suite));
    }
    if a.seed != b.seed {
        out.push(format!("seed {} there, {} here", a.seed, b.seed));
    }
    if a.courses != b.courses {
        out.push(format!(
            "{} courses there, {} here (or others of the same count)",
            a.courses.len(),
            b.courses.len()
        ));
    }
    if a.backends != b.backends {
        out.push(format!(
            "backends {} there, {} here",
            a.backends.join(","),
            b.backends.join(",")
        ));
    }
    if a.shard != b.shard {
        out.push(format!("shard {} there, {} here", a.shard, b.shard));
    }
    if a.config != b.config {
        out.push("another configuration".to_owned());
    }
    out.join("; ")
}

/// Merges the folders of the shards of one study: each holds a finished shard of the
/// same suite, backends and configuration, and together they are every shard once.
/// Returns the merged identity (the whole study) and its rows, sorted.
pub fn merge(dirs: &[PathBuf]) -> anyhow::Result<(Identity, Vec<WalkRow>)> {
    ensure!(
        !dirs.is_empty(),
        "bench merge needs the folders of a study's shards"
    );
    let mut parts = Vec::new();
    let mut first: Option<Identity> = None;
    let mut shards = Vec::new();
    for dir in dirs {
        let [study, csv, partial] = files(dir);
        ensure!(
            study.exists(),
            "{} has no study.toml: it is not the folder of a bench over courses",
            dir.display()
        );
        let identity = Identity::from_toml(&read(&study)?, &study.display().to_string())?;
        if !csv.exists() {
            bail!(
                "{} has no walks.csv: its shard {} has not finished{}",
                dir.display(),
                identity.shard,
                if partial.exists() {
                    " (walks.partial.csv holds what it walked; run it again with --resume)"
                } else {
                    ""
                }
            );
        }
        let rows = walks::parse_csv(&read(&csv)?, &csv.display().to_string(), false)?;
        match &first {
            None => first = Some(identity.clone()),
            Some(f) => {
                let same = Identity {
                    shard: f.shard,
                    ..identity.clone()
                };
                ensure!(
                    same == *f,
                    "{} is a shard of another study than {} ({})",
                    dir.display(),
                    dirs[0].display(),
                    difference(f, &same)
                );
            }
        }
        shards.push((identity.shard, dir.display().to_string()));
        parts.push((csv.display().to_string(), rows));
    }
    let n = shards[0].0.n();
    for k in 1..=n {
        let of_k: Vec<&String> = shards
            .iter()
            .filter(|(s, _)| s.n() == n && s.k() == k)
            .map(|(_, d)| d)
            .collect();
        match of_k.len() {
            1 => {}
            0 => bail!("shard {k}/{n} is missing from the folders merged"),
            _ => bail!(
                "shard {k}/{n} is there twice: {}",
                of_k.iter().map(|d| d.as_str()).collect::<Vec<_>>().join(", ")
            ),
        }
    }
    if let Some((s, d)) = shards.iter().find(|(s, _)| s.n() != n) {
        bail!("{d} is shard {s}, the others are of {n}");
    }
    let identity = Identity {
        shard: Shard::ALL,
        ..first.ok_or_else(|| anyhow!("no shard"))?
    };
    Ok((identity, walks::merge(parts)?))
}
