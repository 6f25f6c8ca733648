//! Trial logs: experiments that survive interruption and scale out over many processes.
//!
//! An experiment whose trials are independent (trial `k` a function of the configuration, the
//! seed and `k` only) runs any subset of its trials: a *shard* `K/N` runs the trials with
//! `k mod N = K` ([`Shard`]). Every finished trial is appended as one JSON line to a log
//! ([`TrialWriter`], written whole and flushed per line), whose first line is a header
//! ([`LogHeader`]: the experiment, its configuration, the number of trials, the shard). A run
//! that was killed leaves a log that [`open_log`] continues (`--resume`: a torn last line,
//! SIGKILL mid-write, is dropped and that trial runs again), and the logs of all shards merge
//! ([`merge_logs`]) into the list of every trial, from which the report is computed by the same
//! code as an unsharded run's. Files from different configurations are refused with an error
//! naming the file and the differing field; a merge that misses a trial or holds one twice is
//! refused with the list.
//!
//! The format (JSON Lines, one object a line):
//!
//! ```text
//! {"seagrasp_trials":1,"experiment":"grasp","trials":200,"config":{"seed":1,…},"shard":{"index":0,"count":4}}
//! {"trial":0,"wall_s":1.7,"record":{…}}
//! {"trial":4,"wall_s":1.2,"record":{…}}
//! ```
//!
//! `wall_s` is the trial's own wall-clock time on its worker thread; it is kept out of the
//! record, so the records (and reports built from them) are the same whichever process ran them.

use crate::ExperimentError;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The log format's version, the header's `seagrasp_trials` field.
pub const FORMAT_VERSION: u32 = 1;

/// Errors of trial logs and shards.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrialLogError {
    /// A shard that does not parse or is out of range.
    #[error("--shard {value}: {reason}")]
    Shard {
        /// The value given.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A file that could not be read or written.
    #[error("{what} {}", path.display())]
    Io {
        /// What was being done (`reading`, `creating`, `appending to`).
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file with no complete header line.
    #[error("{}: no header line (not a seagrasp trial log, or killed before its first line)", path.display())]
    NoHeader {
        /// The file.
        path: PathBuf,
    },
    /// A complete line that is not what the log holds there.
    #[error("{}:{line}: not a seagrasp trial-log {what}", path.display())]
    Line {
        /// The file.
        path: PathBuf,
        /// Line number, from 1.
        line: usize,
        /// `header` or `trial line`.
        what: &'static str,
        /// The cause.
        source: serde_json::Error,
    },
    /// A log written by another version of the format.
    #[error("{}: trial-log format {found}, this seagrasp reads {FORMAT_VERSION}", path.display())]
    Version {
        /// The file.
        path: PathBuf,
        /// Its version.
        found: u32,
    },
    /// A log of another experiment, configuration or shard than the one it is used with.
    #[error("{}: {field} is {found}, but {expected} in {reference}", path.display())]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// The differing field (`experiment`, `trials`, `config.seed`, `shard`).
        field: String,
        /// Its value in the reference, as JSON.
        expected: String,
        /// Its value in the file, as JSON.
        found: String,
        /// What it is compared with (another file, or `the command line`).
        reference: String,
    },
    /// A trial line whose trial the log's header does not allow.
    #[error("{}:{line}: trial {trial} {reason}", path.display())]
    Trial {
        /// The file.
        path: PathBuf,
        /// Line number, from 1.
        line: usize,
        /// The trial index.
        trial: usize,
        /// Why it does not belong (not below `trials`, another shard's, already logged).
        reason: String,
    },
    /// A merge that does not hold every trial exactly once.
    #[error("the logs do not hold each of the {trials} trials exactly once:{}", coverage_text(.missing, .duplicates))]
    Coverage {
        /// The experiment's number of trials.
        trials: usize,
        /// Trials no file holds.
        missing: Vec<usize>,
        /// Trials more than one file (or line) holds, with the files.
        duplicates: Vec<(usize, Vec<PathBuf>)>,
    },
    /// A merge of no files.
    #[error("no trial logs to merge")]
    NoFiles,
}

/// The text of [`TrialLogError::Coverage`].
fn coverage_text(missing: &[usize], duplicates: &[(usize, Vec<PathBuf>)]) -> String {
    let mut s = String::new();
    if !missing.is_empty() {
        let _ = write!(s, " missing {} ({})", missing.len(), ranges(missing));
    }
    if !duplicates.is_empty() {
        if !missing.is_empty() {
            s.push(';');
        }
        let _ = write!(s, " {} more than once:", duplicates.len());
        for (k, files) in duplicates.iter().take(10) {
            let names: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
            let _ = write!(s, " trial {k} in {};", names.join(", "));
        }
        if duplicates.len() > 10 {
            let _ = write!(s, " …");
        }
    }
    s
}

/// Sorted indices as ranges: `0-3, 7, 9-10`.
pub fn ranges(sorted: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < sorted.len() {
        let mut j = i;
        while j + 1 < sorted.len() && sorted[j + 1] == sorted[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            sorted[i].to_string()
        } else {
            format!("{}-{}", sorted[i], sorted[j])
        });
        i = j + 1;
    }
    parts.join(", ")
}

/// One of `count` shards of an experiment: it owns the trials `k` with `k mod count = index`
/// (Slurm's `SLURM_ARRAY_TASK_ID` of an array `--array=0-(count−1)`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// K, in 0 … count − 1.
    pub index: usize,
    /// N, at least 1.
    pub count: usize,
}

impl Shard {
    /// Shard `index` of `count`.
    ///
    /// # Errors
    /// [`TrialLogError::Shard`] for `count = 0` or `index ≥ count`.
    pub fn new(index: usize, count: usize) -> Result<Self, TrialLogError> {
        let value = format!("{index}/{count}");
        if count == 0 {
            return Err(TrialLogError::Shard {
                value,
                reason: "N must be at least 1".into(),
            });
        }
        if index >= count {
            return Err(TrialLogError::Shard {
                value,
                reason: "K must be < N (shards are numbered 0 … N−1)".into(),
            });
        }
        Ok(Self { index, count })
    }

    /// Parses `K/N`, or `slurm`: the shard of this Slurm array task, from
    /// `SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN` (0 when unset) of `SLURM_ARRAY_TASK_COUNT`,
    /// looked up by `env`.
    ///
    /// # Errors
    /// [`TrialLogError::Shard`] naming the value: not `K/N`, not numbers, out of range, or
    /// `slurm` outside an array task.
    pub fn parse(value: &str, env: impl Fn(&str) -> Option<String>) -> Result<Self, TrialLogError> {
        let bad = |reason: String| TrialLogError::Shard {
            value: value.to_string(),
            reason,
        };
        if value == "slurm" {
            let var = |name: &str| -> Result<usize, TrialLogError> {
                let v = env(name).ok_or_else(|| {
                    bad(format!(
                        "{name} is not set (not inside a Slurm job array task)"
                    ))
                })?;
                v.trim()
                    .parse()
                    .map_err(|_| bad(format!("{name} = {v:?} is not a whole number")))
            };
            let id = var("SLURM_ARRAY_TASK_ID")?;
            let count = var("SLURM_ARRAY_TASK_COUNT")?;
            let min = if env("SLURM_ARRAY_TASK_MIN").is_some() {
                var("SLURM_ARRAY_TASK_MIN")?
            } else {
                0
            };
            let index = id.checked_sub(min).ok_or_else(|| {
                bad(format!(
                    "SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"
                ))
            })?;
            return Self::new(index, count).map_err(|e| match e {
                TrialLogError::Shard { reason, .. } => bad(format!(
                    "task {index} of {count} from Slurm's variables: {reason}"
                )),
                other => other,
            });
        }
        let (k, n) = value
            .split_once('/')
            .ok_or_else(|| bad("expected K/N (such as 0/4) or `slurm`".into()))?;
        let num = |s: &str, what: &str| -> Result<usize, TrialLogError> {
            s.trim()
                .parse()
                .map_err(|_| bad(format!("{what} = {s:?} is not a whole number")))
        };
        let (index, count) = (num(k, "K")?, num(n, "N")?);
        Self::new(index, count).map_err(|e| match e {
            TrialLogError::Shard { reason, .. } => bad(reason),
            other => other,
        })
    }

    /// Whether trial `k` is this shard's.
    pub fn owns(&self, k: usize) -> bool {
        k % self.count == self.index
    }

    /// This shard's trials of an experiment of `trials` trials, ascending.
    pub fn indices(&self, trials: usize) -> Vec<usize> {
        (self.index..trials).step_by(self.count).collect()
    }
}

impl std::str::FromStr for Shard {
    type Err = TrialLogError;

    /// `K/N`, or `slurm` (from the process's environment, see [`Shard::parse`]).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s, |name| std::env::var(name).ok())
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A log's first line: what experiment, on what configuration, which shard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogHeader {
    /// The format's version ([`FORMAT_VERSION`]).
    pub seagrasp_trials: u32,
    /// The experiment (`grasp`, `distance`, `amphora`).
    pub experiment: String,
    /// The experiment's number of trials (all shards together).
    pub trials: usize,
    /// Everything else a trial depends on (seed, turbidity, detector, …), as JSON.
    pub config: serde_json::Map<String, serde_json::Value>,
    /// The shard this log is of; `None`: all trials.
    pub shard: Option<Shard>,
}

impl LogHeader {
    /// A header of the current format; `config` is serialised to a JSON object (a value that
    /// is not an object gives an empty map).
    pub fn new(
        experiment: &str,
        trials: usize,
        config: &impl Serialize,
        shard: Option<Shard>,
    ) -> Self {
        let config = match serde_json::to_value(config) {
            Ok(serde_json::Value::Object(m)) => m,
            _ => serde_json::Map::new(),
        };
        Self {
            seagrasp_trials: FORMAT_VERSION,
            experiment: experiment.to_string(),
            trials,
            config,
            shard,
        }
    }

    /// The configuration as the experiment's type.
    ///
    /// # Errors
    /// [`TrialLogError::Line`] (line 1 of `path`) when it does not deserialise.
    pub fn config_as<C: DeserializeOwned>(&self, path: &Path) -> Result<C, TrialLogError> {
        serde_json::from_value(serde_json::Value::Object(self.config.clone())).map_err(|source| {
            TrialLogError::Line {
                path: path.to_path_buf(),
                line: 1,
                what: "header",
                source,
            }
        })
    }

    /// Checks that `found` (the header of `path`) is of the same experiment, number of trials
    /// and configuration as `self` (described as `reference` in the error), and with
    /// `same_shard` of the same shard.
    ///
    /// # Errors
    /// [`TrialLogError::Mismatch`] naming the first differing field.
    pub fn check_same(
        &self,
        reference: &str,
        found: &LogHeader,
        path: &Path,
        same_shard: bool,
    ) -> Result<(), TrialLogError> {
        let mismatch = |field: String, expected: String, found: String| TrialLogError::Mismatch {
            path: path.to_path_buf(),
            field,
            expected,
            found,
            reference: reference.to_string(),
        };
        if self.experiment != found.experiment {
            let json = |s: &str| serde_json::Value::String(s.to_string()).to_string();
            return Err(mismatch(
                "experiment".into(),
                json(&self.experiment),
                json(&found.experiment),
            ));
        }
        if self.trials != found.trials {
            return Err(mismatch(
                "trials".into(),
                self.trials.to_string(),
                found.trials.to_string(),
            ));
        }
        let keys: std::collections::BTreeSet<&String> =
            self.config.keys().chain(found.config.keys()).collect();
        for key in keys {
            let (a, b) = (self.config.get(key), found.config.get(key));
            if a != b {
                let show =
                    |v: Option<&serde_json::Value>| v.map_or("absent".into(), |v| v.to_string());
                return Err(mismatch(format!("config.{key}"), show(a), show(b)));
            }
        }
        if same_shard && self.shard != found.shard {
            let show = |s: Option<Shard>| s.map_or("none (all trials)".into(), |s| s.to_string());
            return Err(mismatch(
                "shard".into(),
                show(self.shard),
                show(found.shard),
            ));
        }
        Ok(())
    }

    /// The trials this log is to hold, ascending.
    pub fn indices(&self) -> Vec<usize> {
        match self.shard {
            Some(s) => s.indices(self.trials),
            None => (0..self.trials).collect(),
        }
    }
}

/// One finished trial as the log holds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogLine<R> {
    /// The trial's index `k`.
    pub trial: usize,
    /// The trial's wall-clock time on its worker thread, seconds.
    pub wall_s: f64,
    /// What the trial produced.
    pub record: R,
}

/// A log read back.
#[derive(Debug, Clone)]
pub struct TrialLog<R> {
    /// The file.
    pub path: PathBuf,
    /// Its header.
    pub header: LogHeader,
    /// Its finished trials, in the order they were written.
    pub lines: Vec<LogLine<R>>,
    /// Bytes up to the end of the last complete line.
    pub valid_len: u64,
    /// Whether a torn last line (no newline: the writer was killed mid-line) was dropped.
    pub torn_tail: bool,
}

/// Reads the header of the log at `path`.
///
/// # Errors
/// [`TrialLogError::Io`], [`TrialLogError::NoHeader`], [`TrialLogError::Line`] or
/// [`TrialLogError::Version`].
pub fn read_header(path: &Path) -> Result<LogHeader, TrialLogError> {
    let text = std::fs::read_to_string(path).map_err(|source| TrialLogError::Io {
        what: "reading",
        path: path.to_path_buf(),
        source,
    })?;
    let line = text
        .split_inclusive('\n')
        .next()
        .filter(|l| l.ends_with('\n'))
        .ok_or_else(|| TrialLogError::NoHeader {
            path: path.to_path_buf(),
        })?;
    parse_header(path, line)
}

fn parse_header(path: &Path, line: &str) -> Result<LogHeader, TrialLogError> {
    // The version first, so a newer format says so instead of failing on a field.
    #[derive(Deserialize)]
    struct Version {
        seagrasp_trials: u32,
    }
    let v: Version = serde_json::from_str(line).map_err(|source| TrialLogError::Line {
        path: path.to_path_buf(),
        line: 1,
        what: "header",
        source,
    })?;
    if v.seagrasp_trials != FORMAT_VERSION {
        return Err(TrialLogError::Version {
            path: path.to_path_buf(),
            found: v.seagrasp_trials,
        });
    }
    serde_json::from_str(line).map_err(|source| TrialLogError::Line {
        path: path.to_path_buf(),
        line: 1,
        what: "header",
        source,
    })
}

/// Reads the log at `path`: the header and every complete trial line; a last line without its
/// newline (torn by a kill mid-write) is dropped. Each trial must be below the header's
/// `trials`, its shard's and logged once.
///
/// # Errors
/// As [`read_header`]; [`TrialLogError::Line`] for a complete line that does not parse,
/// [`TrialLogError::Trial`] for a trial that does not belong.
pub fn read_log<R: DeserializeOwned>(path: &Path) -> Result<TrialLog<R>, TrialLogError> {
    let text = std::fs::read_to_string(path).map_err(|source| TrialLogError::Io {
        what: "reading",
        path: path.to_path_buf(),
        source,
    })?;
    let mut parts = text.split_inclusive('\n');
    let first =
        parts
            .next()
            .filter(|l| l.ends_with('\n'))
            .ok_or_else(|| TrialLogError::NoHeader {
                path: path.to_path_buf(),
            })?;
    let header = parse_header(path, first)?;
    let mut valid_len = first.len() as u64;
    let mut lines: Vec<LogLine<R>> = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    let mut torn_tail = false;
    for (i, part) in parts.enumerate() {
        let line = i + 2;
        if !part.ends_with('\n') {
            torn_tail = true;
            break;
        }
        if part.trim().is_empty() {
            valid_len += part.len() as u64;
            continue;
        }
        let l: LogLine<R> = serde_json::from_str(part).map_err(|source| TrialLogError::Line {
            path: path.to_path_buf(),
            line,
            what: "trial line",
            source,
        })?;
        let bad = |reason: String| TrialLogError::Trial {
            path: path.to_path_buf(),
            line,
            trial: l.trial,
            reason,
        };
        if l.trial >= header.trials {
            return Err(bad(format!("is not below trials = {}", header.trials)));
        }
        if let Some(s) = header.shard {
            if !s.owns(l.trial) {
                return Err(bad(format!(
                    "is shard {}/{}'s, not this log's {s}",
                    l.trial % s.count,
                    s.count
                )));
            }
        }
        if !seen.insert(l.trial) {
            return Err(bad("is logged twice".into()));
        }
        valid_len += part.len() as u64;
        lines.push(l);
    }
    Ok(TrialLog {
        path: path.to_path_buf(),
        header,
        lines,
        valid_len,
        torn_tail,
    })
}

/// Appends trial lines to a log, one whole line per write, flushed; shared by worker threads.
#[derive(Debug)]
pub struct TrialWriter {
    file: Mutex<std::fs::File>,
    path: PathBuf,
}

impl TrialWriter {
    /// Creates (or truncates) the log at `path` with `header` as its first line.
    ///
    /// # Errors
    /// [`TrialLogError::Io`].
    pub fn create(path: &Path, header: &LogHeader) -> Result<Self, TrialLogError> {
        let io = |what| {
            move |source| TrialLogError::Io {
                what,
                path: path.to_path_buf(),
                source,
            }
        };
        let mut file = std::fs::File::create(path).map_err(io("creating"))?;
        let mut line = serde_json::to_string(header).map_err(|source| TrialLogError::Line {
            path: path.to_path_buf(),
            line: 1,
            what: "header",
            source,
        })?;
        line.push('\n');
        file.write_all(line.as_bytes()).map_err(io("writing"))?;
        file.flush().map_err(io("writing"))?;
        Ok(Self {
            file: Mutex::new(file),
            path: path.to_path_buf(),
        })
    }

    /// Opens the log at `path` to append after its first `valid_len` bytes (a torn tail
    /// beyond them is cut off).
    ///
    /// # Errors
    /// [`TrialLogError::Io`].
    pub fn append(path: &Path, valid_len: u64) -> Result<Self, TrialLogError> {
        let io = |source| TrialLogError::Io {
            what: "appending to",
            path: path.to_path_buf(),
            source,
        };
        let file = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(io)?;
        file.set_len(valid_len).map_err(io)?;
        let mut file = file;
        std::io::Seek::seek(&mut file, std::io::SeekFrom::Start(valid_len)).map_err(io)?;
        Ok(Self {
            file: Mutex::new(file),
            path: path.to_path_buf(),
        })
    }

    /// The log's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends trial `trial`'s line: its wall-clock time and record.
    ///
    /// # Errors
    /// [`TrialLogError::Io`]; [`TrialLogError::Line`] when the record does not serialise.
    pub fn write<R: Serialize>(
        &self,
        trial: usize,
        wall_s: f64,
        record: &R,
    ) -> Result<(), TrialLogError> {
        let line = LogLine {
            trial,
            wall_s,
            record,
        };
        let mut text = serde_json::to_string(&line).map_err(|source| TrialLogError::Line {
            path: self.path.clone(),
            line: 0,
            what: "trial line",
            source,
        })?;
        text.push('\n');
        // A poisoned lock only means another writer panicked; the file itself is fine.
        let mut f = self
            .file
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        f.write_all(text.as_bytes())
            .and_then(|()| f.flush())
            .map_err(|source| TrialLogError::Io {
                what: "writing",
                path: self.path.clone(),
                source,
            })
    }
}

/// A log opened for a run: where to append, and the trials an earlier run finished.
#[derive(Debug)]
pub struct OpenedLog<R> {
    /// Appends this run's trials.
    pub writer: TrialWriter,
    /// The trials already in the log (empty for a new log), in the order written.
    pub done: Vec<LogLine<R>>,
    /// Whether a torn last line was dropped.
    pub torn_tail: bool,
}

/// Opens the log at `path` for a run of `header`'s configuration: with `resume`, an existing
/// log of the same experiment, configuration and shard is continued (its torn tail cut off; a
/// missing or header-less file starts anew); without, a new log is written, but one that
/// already holds finished trials is refused, so that they are not lost by a forgotten
/// `--resume`.
///
/// # Errors
/// [`TrialLogError::Mismatch`] for a log of another configuration or shard, a log that holds
/// trials without `resume` ([`TrialLogError::Trial`]), and the errors of [`read_log`].
pub fn open_log<R: DeserializeOwned>(
    path: &Path,
    header: &LogHeader,
    resume: bool,
) -> Result<OpenedLog<R>, TrialLogError> {
    let existing = match read_log::<serde_json::Value>(path) {
        Ok(log) => Some(log),
        Err(TrialLogError::NoHeader { .. }) => None,
        Err(TrialLogError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {
            None
        }
        Err(e) => return Err(e),
    };
    match existing {
        Some(log) if resume => {
            header.check_same("the command line", &log.header, path, true)?;
            let done = log
                .lines
                .into_iter()
                .enumerate()
                .map(|(i, l)| {
                    let record = serde_json::from_value(l.record).map_err(|source| {
                        TrialLogError::Line {
                            path: path.to_path_buf(),
                            line: i + 2,
                            what: "trial line",
                            source,
                        }
                    })?;
                    Ok(LogLine {
                        trial: l.trial,
                        wall_s: l.wall_s,
                        record,
                    })
                })
                .collect::<Result<Vec<_>, TrialLogError>>()?;
            Ok(OpenedLog {
                writer: TrialWriter::append(path, log.valid_len)?,
                done,
                torn_tail: log.torn_tail,
            })
        }
        Some(log) if !log.lines.is_empty() => Err(TrialLogError::Trial {
            path: path.to_path_buf(),
            line: 2,
            trial: log.lines[0].trial,
            reason: format!(
                "and {} more finished trials are in this log: --resume continues it; remove it to start over",
                log.lines.len() - 1
            ),
        }),
        _ => Ok(OpenedLog {
            writer: TrialWriter::create(path, header)?,
            done: Vec::new(),
            torn_tail: false,
        }),
    }
}

/// The logs of an experiment merged: the common header (without a shard) and every trial,
/// ascending.
#[derive(Debug, Clone)]
pub struct Merged<R> {
    /// The experiment and configuration all logs share; `shard` is `None`.
    pub header: LogHeader,
    /// Every trial 0 … trials − 1, in order.
    pub lines: Vec<LogLine<R>>,
}

/// Merges the logs at `paths` (the shards of one experiment, in any order; torn tails
/// dropped): they must share the experiment, number of trials and configuration, and hold every
/// trial exactly once between them.
///
/// # Errors
/// [`TrialLogError::NoFiles`]; [`TrialLogError::Mismatch`] naming the first file that differs
/// from the first and the field; [`TrialLogError::Coverage`] listing the missing and the
/// duplicated trials; the errors of [`read_log`].
pub fn merge_logs<R: DeserializeOwned>(paths: &[PathBuf]) -> Result<Merged<R>, TrialLogError> {
    let first = paths.first().ok_or(TrialLogError::NoFiles)?;
    let logs = paths
        .iter()
        .map(|p| read_log::<R>(p))
        .collect::<Result<Vec<_>, _>>()?;
    let mut header = logs[0].header.clone();
    let reference = first.display().to_string();
    for log in &logs[1..] {
        header.check_same(&reference, &log.header, &log.path, false)?;
    }
    header.shard = None;
    let mut by_trial: BTreeMap<usize, (LogLine<R>, Vec<PathBuf>)> = BTreeMap::new();
    for log in logs {
        let path = log.path;
        for l in log.lines {
            match by_trial.entry(l.trial) {
                std::collections::btree_map::Entry::Occupied(mut e) => {
                    e.get_mut().1.push(path.clone())
                }
                std::collections::btree_map::Entry::Vacant(e) => {
                    e.insert((l, vec![path.clone()]));
                }
            }
        }
    }
    let missing: Vec<usize> = (0..header.trials)
        .filter(|k| !by_trial.contains_key(k))
        .collect();
    let duplicates: Vec<(usize, Vec<PathBuf>)> = by_trial
        .iter()
        .filter(|(_, (_, files))| files.len() > 1)
        .map(|(&k, (_, files))| (k, files.clone()))
        .collect();
    if !missing.is_empty() || !duplicates.is_empty() {
        return Err(TrialLogError::Coverage {
            trials: header.trials,
            missing,
            duplicates,
        });
    }
    Ok(Merged {
        header,
        lines: by_trial.into_values().map(|(l, _)| l).collect(),
    })
}

/// Runs the trials `indices` (each below `trials`) on rayon's threads: `run(k)` for each, then
/// `done(k, wall_s, &record)` (to log it) as each finishes. Before starting a trial it asks
/// `stop`; once that is true no further trial starts and the ones running finish. Returns the
/// finished trials with their wall-clock times, in the order of `indices`.
///
/// # Errors
/// [`ExperimentError::InvalidArgument`] (field `trial`) for an index not below `trials`; the
/// first error of `run` or `done`.
pub fn run_trials<R: Send>(
    trials: usize,
    indices: &[usize],
    stop: &(dyn Fn() -> bool + Sync),
    run: &(dyn Fn(usize) -> Result<R, ExperimentError> + Sync),
    done: &(dyn Fn(usize, f64, &R) -> Result<(), ExperimentError> + Sync),
) -> Result<Vec<LogLine<R>>, ExperimentError> {
    use rayon::prelude::*;
    if let Some(&k) = indices.iter().find(|&&k| k >= trials) {
        return Err(ExperimentError::InvalidArgument {
            field: "trial",
            value: k.to_string(),
            reason: format!("not below trials = {trials}"),
        });
    }
    let finished: Vec<Option<LogLine<R>>> = indices
        .par_iter()
        .map(|&k| {
            if stop() {
                return Ok(None);
            }
            let t0 = std::time::Instant::now();
            let record = run(k)?;
            let wall_s = t0.elapsed().as_secs_f64();
            done(k, wall_s, &record)?;
            Ok(Some(LogLine {
                trial: k,
                wall_s,
                record,
            }))
        })
        .collect::<Result<_, ExperimentError>>()?;
    Ok(finished.into_iter().flatten().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition() {
        let s: Shard = "2/4".parse().unwrap();
        assert_eq!(s, Shard { index: 2, count: 4 });
        assert_eq!(s.indices(11), vec![2, 6, 10]);
        for (v, msg) in [
            ("4/4", "--shard 4/4: K must be < N"),
            ("1/0", "--shard 1/0: N must be at least 1"),
            ("a/4", "--shard a/4: K = \"a\""),
            ("3", "--shard 3: expected K/N"),
        ] {
            let e = v.parse::<Shard>().map(|_| ()).err().map(|e| e.to_string());
            assert!(
                e.as_deref().is_some_and(|e| e.starts_with(msg)),
                "{v}: {e:?}"
            );
        }
        let env = |n: &str| match n {
            "SLURM_ARRAY_TASK_ID" => Some("3".to_string()),
            "SLURM_ARRAY_TASK_COUNT" => Some("4".to_string()),
            _ => None,
        };
        assert_eq!(
            Shard::parse("slurm", env).ok(),
            Some(Shard { index: 3, count: 4 })
        );
        assert!(Shard::parse("slurm", |_| None).is_err());
        let all: Vec<usize> = {
            let mut v: Vec<usize> = (0..3)
                .flat_map(|k| Shard { index: k, count: 3 }.indices(10))
                .collect();
            v.sort_unstable();
            v
        };
        assert_eq!(all, (0..10).collect::<Vec<_>>());
    }

    #[test]
    fn ranges_compress() {
        assert_eq!(ranges(&[0, 1, 2, 3, 7, 9, 10]), "0-3, 7, 9-10");
        assert_eq!(ranges(&[]), "");
    }
}
