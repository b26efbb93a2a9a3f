//! The one error type of scenario loading, and where in the input it points.

use std::fmt;
use std::path::PathBuf;

use crate::OneLine;

/// Where a problem is in the input: a line of the scenario file, a `--set`
/// override, or nowhere in particular (a default value, an absent table).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// A place in the scenario file.
    Line {
        /// 1-based line.
        line: usize,
        /// 1-based column (in characters), given for syntax errors.
        column: Option<usize>,
    },
    /// A `--set PATH=VALUE` override, as the user wrote it.
    Override(String),
    /// No particular place.
    Unknown,
}

/// Renders what follows the file name: `:12`, `:12:5`, `: --set a.b=1` or nothing.
impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line { line, column: None } => write!(f, ":{line}"),
            Location::Line { line, column: Some(c) } => write!(f, ":{line}:{c}"),
            Location::Override(text) => write!(f, ": --set {}", OneLine(text)),
            Location::Unknown => Ok(()),
        }
    }
}

/// What is wrong with a field ([`ScenarioError::Invalid`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Problem {
    /// The input does not fit the format, whatever the values: an unknown or missing
    /// field, a value of the wrong type or length, a name of nothing that exists
    /// (robot, controller, colour). A sweep whose grid causes it is refused.
    Shape,
    /// The value has the right type but is not allowed (out of range, a robot in a
    /// wall, a duplicate name). A sweep records the runs of such a grid point as
    /// failed and runs the others.
    Value,
}

/// Why a scenario could not be loaded. Each displays as one line (user text with
/// its control characters escaped, [`OneLine`]) that starts with the file name, e.g.
/// `scenarios/x.toml:12: robots.follower.track.target: unknown robot "leadr" (robots are: leader, follower)`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The file could not be read. The I/O error is part of the message (not a
    /// `source()`), so an error chain prints it once.
    #[error("{}: cannot read the scenario file: {error}", OneLine(&path.display().to_string()))]
    Io {
        /// The path given.
        path: PathBuf,
        /// What the operating system said.
        error: std::io::Error,
    },
    /// The file is not valid TOML.
    #[error("{}{location}: TOML syntax error: {}", OneLine(origin), OneLine(message))]
    Syntax {
        /// File name (or other origin) of the text.
        origin: String,
        /// Line and column of the offending text.
        location: Location,
        /// What is wrong, one line.
        message: String,
    },
    /// A `--set PATH=VALUE` override cannot be applied (unknown robot, a path
    /// through a value that is not a table, a malformed path).
    #[error("{}: --set {}: {}", OneLine(origin), OneLine(text), OneLine(message))]
    Override {
        /// File name of the scenario.
        origin: String,
        /// The override as written, `PATH=VALUE`.
        text: String,
        /// Its path.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A field is missing, unknown, of the wrong type, or has a value that is not
    /// allowed.
    #[error("{}{location}: {}: {}", OneLine(origin), OneLine(field), OneLine(message))]
    Invalid {
        /// File name of the scenario.
        origin: String,
        /// Where the offending value came from.
        location: Location,
        /// Dotted path of the field, robots addressed by name where known
        /// (`robots.follower.track.target`, `arena.walls[1].points`).
        field: String,
        /// What is wrong.
        message: String,
        /// Whether the shape of the input or only a value is wrong.
        problem: Problem,
    },
}

impl ScenarioError {
    /// Always [`ErrorKind::Input`](crate::ErrorKind::Input): a scenario error is bad input.
    pub fn kind(&self) -> crate::ErrorKind {
        crate::ErrorKind::Input
    }

    /// Whether the error is only a value that is not allowed ([`Problem::Value`]),
    /// the shape of the input being right; false for every other error (I/O,
    /// syntax, overrides that cannot be applied, [`Problem::Shape`]).
    pub fn is_value_error(&self) -> bool {
        matches!(self, ScenarioError::Invalid { problem: Problem::Value, .. })
    }

    /// The 1-based line of the scenario file the error points at, if any.
    pub fn line(&self) -> Option<usize> {
        match self {
            ScenarioError::Syntax { location: Location::Line { line, .. }, .. }
            | ScenarioError::Invalid { location: Location::Line { line, .. }, .. } => Some(*line),
            _ => None,
        }
    }

    /// The dotted field the error is about (for an override that cannot be applied:
    /// its path).
    pub fn field(&self) -> Option<&str> {
        match self {
            ScenarioError::Invalid { field, .. } => Some(field),
            ScenarioError::Override { path, .. } => Some(path),
            _ => None,
        }
    }

    /// The `--set PATH=VALUE` override the error is caused by, if any.
    pub fn override_text(&self) -> Option<&str> {
        match self {
            ScenarioError::Override { text, .. } => Some(text),
            ScenarioError::Invalid { location: Location::Override(text), .. } => Some(text),
            _ => None,
        }
    }

    /// Where the error points.
    pub fn location(&self) -> Location {
        match self {
            ScenarioError::Syntax { location, .. } | ScenarioError::Invalid { location, .. } => {
                location.clone()
            }
            ScenarioError::Override { text, .. } => Location::Override(text.clone()),
            ScenarioError::Io { .. } => Location::Unknown,
        }
    }
}
