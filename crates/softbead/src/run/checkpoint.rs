//! The checkpoint: the simulation's parameters and state, and what the
//! writers of a run need to go on as if it had never stopped, as one JSON
//! document with a format tag and a **format version**.
//!
//! [`write_checkpoint`] and [`read_checkpoint`] work over any
//! [`Write`]/[`Read`]. A checkpoint of another format version is refused with
//! a [`CheckpointError::Version`] that names both versions; a checkpoint
//! without the `format` and `version` fields predates them and is version 1.
//!
//! Versions:
//! - 1: `params.dt` is the step the run took, which was shrunk to
//!   `strain / round(strain / run.dt)` when the strain was not a whole number
//!   of steps of `run.dt`.
//! - 2: `params.dt` is always the configured step; only a run's last step may
//!   be shorter, and no checkpoint is written after it (a resume takes it
//!   again at the full Δt). A version-1 checkpoint would go on with its shrunk
//!   step, so it is refused.

use crate::sim::{Parameters, Recovery, State};
use serde::{Deserialize, Serialize};
use std::io::{self, Read, Write};

/// Tag of the checkpoint format.
pub const CHECKPOINT_FORMAT: &str = "softbead-checkpoint";
/// Version of the checkpoint format this library writes and reads (module
/// docs).
pub const CHECKPOINT_VERSION: u32 = 2;

/// The version of a checkpoint written before checkpoints carried one.
pub const UNVERSIONED_CHECKPOINT: u32 = 1;

/// One `.pvd` entry as stored in a checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutputEntry {
    /// Strain of the output.
    pub strain: f64,
    /// The file, relative to the run directory.
    pub file: String,
}

/// What a checkpoint holds besides the simulation: enough for the writers to
/// go on as if the run had never stopped.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Bookkeeping {
    /// Steps taken (= `state.step`; rows of `series.csv` to keep).
    pub step: u64,
    /// Whether a resumed run repeats an uninterrupted one bit for bit: always
    /// now that the state keeps the Stokes solver's history
    /// (`State::stokes_history`); `false` only in checkpoints that older
    /// versions wrote on a signal between the regular ones (they continue
    /// correctly, to the solver tolerance).
    pub exact_restart: bool,
    /// Volume outputs written up to the checkpoint.
    pub fields: Vec<OutputEntry>,
    /// Surface outputs written up to the checkpoint.
    pub surface: Vec<OutputEntry>,
    /// Stage times accumulated up to the checkpoint
    /// ([`crate::sim::StageTimes`], as JSON; `null` before the first step).
    pub times: serde_json::Value,
    /// Wall-clock seconds spent up to the checkpoint (all sessions).
    pub wall_s: f64,
    /// Sessions (a run plus its resumes) up to this one.
    pub sessions: u32,
    /// An output is due but waits for the next step's flow field (the step
    /// that reached it ended in a remesh, which leaves no velocity on the new
    /// mesh).
    #[serde(default)]
    pub output_pending: bool,
    /// Problems overcome up to the checkpoint ([`crate::sim::Recovery`]).
    #[serde(default)]
    pub recoveries: Vec<Recovery>,
}

impl Bookkeeping {
    /// The bookkeeping of a run that has not taken a step.
    pub fn new_run() -> Self {
        Bookkeeping {
            step: 0,
            exact_restart: true,
            fields: Vec::new(),
            surface: Vec::new(),
            times: serde_json::Value::Null,
            wall_s: 0.0,
            sessions: 0,
            output_pending: false,
            recoveries: Vec::new(),
        }
    }
}

#[derive(Serialize)]
struct CheckpointRef<'a> {
    format: &'static str,
    version: u32,
    progress: &'a Bookkeeping,
    params: &'a Parameters,
    state: &'a State,
}

fn current_format() -> String {
    CHECKPOINT_FORMAT.to_string()
}

fn unversioned() -> u32 {
    UNVERSIONED_CHECKPOINT
}

/// The format tag and version, read first (so that a checkpoint of another
/// version is refused by its version, not by a parse error of its layout).
#[derive(Deserialize)]
struct Header {
    #[serde(default = "current_format")]
    format: String,
    #[serde(default = "unversioned")]
    version: u32,
}

/// A checkpoint as read back.
#[derive(Deserialize)]
pub struct Checkpoint {
    #[serde(default = "current_format")]
    format: String,
    #[serde(default = "unversioned")]
    version: u32,
    /// The writers' bookkeeping.
    pub progress: Bookkeeping,
    /// The simulation's parameters.
    pub params: Parameters,
    /// The simulation's state.
    pub state: State,
}

impl Checkpoint {
    /// The format version.
    pub fn version(&self) -> u32 {
        self.version
    }

    /// The format tag.
    pub fn format(&self) -> &str {
        &self.format
    }
}

/// Why a checkpoint could not be read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Reading or writing failed.
    #[error("{0}")]
    Io(#[from] io::Error),
    /// The text ends early (a file cut short).
    #[error("not a valid checkpoint: the file ends early (cut short?)")]
    Truncated,
    /// The text is not a checkpoint.
    #[error("not a valid checkpoint: {0}")]
    Invalid(String),
    /// Another format, or another version of this one.
    #[error(
        "checkpoint format {found_format:?} version {found}, this softbead reads \
         {CHECKPOINT_FORMAT:?} version {CHECKPOINT_VERSION}"
    )]
    Version {
        /// The format tag found.
        found_format: String,
        /// The version found.
        found: u32,
    },
    /// The bookkeeping and the state disagree.
    #[error("inconsistent checkpoint (step {progress} vs state step {state})")]
    Inconsistent {
        /// The bookkeeping's step.
        progress: u64,
        /// The state's step.
        state: u64,
    },
}

fn parse_error(e: serde_json::Error) -> CheckpointError {
    if e.is_eof() {
        CheckpointError::Truncated
    } else if e.is_io() {
        CheckpointError::Io(io::Error::other(e))
    } else {
        CheckpointError::Invalid(e.to_string())
    }
}

/// Writes a checkpoint (JSON, the current format version) to `w`.
pub fn write_checkpoint<W: Write>(
    w: W,
    progress: &Bookkeeping,
    params: &Parameters,
    state: &State,
) -> Result<(), CheckpointError> {
    let checkpoint = CheckpointRef {
        format: CHECKPOINT_FORMAT,
        version: CHECKPOINT_VERSION,
        progress,
        params,
        state,
    };
    serde_json::to_writer(w, &checkpoint).map_err(|e| CheckpointError::Io(io::Error::other(e)))
}

/// Reads a checkpoint from `r`; refuses another format version by name.
pub fn read_checkpoint<R: Read>(mut r: R) -> Result<Checkpoint, CheckpointError> {
    let mut text = Vec::new();
    r.read_to_end(&mut text)?;
    // The header first: a checkpoint of another version may not parse as
    // this version's layout.
    let header: Header = serde_json::from_slice(&text).map_err(parse_error)?;
    if header.format != CHECKPOINT_FORMAT || header.version != CHECKPOINT_VERSION {
        return Err(CheckpointError::Version {
            found_format: header.format,
            found: header.version,
        });
    }
    let checkpoint: Checkpoint = serde_json::from_slice(&text).map_err(parse_error)?;
    if checkpoint.progress.step != checkpoint.state.step {
        return Err(CheckpointError::Inconsistent {
            progress: checkpoint.progress.step,
            state: checkpoint.state.step,
        });
    }
    Ok(checkpoint)
}
