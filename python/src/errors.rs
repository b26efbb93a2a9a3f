//! The package's exceptions and how library errors become them: the message is
//! the one line `wallfollow` prints after `error: ` (the error and its causes
//! joined with `: `, control characters escaped), the class is the error's kind.

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use wallfollow_experiment::{ErrorKind, OneLine};

create_exception!(wallfollow, WallfollowError, PyException, "Base class of wallfollow's errors.");
create_exception!(
    wallfollow,
    ScenarioError,
    WallfollowError,
    "Invalid input (a scenario, an override, a sweep spec): the CLI exits 2 with this message."
);
create_exception!(
    wallfollow,
    RunError,
    WallfollowError,
    "A run or sweep that failed (I/O, a non-finite state): the CLI exits 1 with this message."
);

/// `e` and its causes as the CLI prints them (anyhow's `{:#}`: `context: error:
/// cause`), on one line.
pub fn message(e: &dyn std::error::Error, context: Option<&str>) -> String {
    let mut text = context.map(|c| format!("{c}: ")).unwrap_or_default();
    text.push_str(&e.to_string());
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    OneLine(&text).to_string()
}

/// The exception for a library error of kind `kind`.
pub fn to_py(e: &dyn std::error::Error, kind: ErrorKind, context: Option<&str>) -> PyErr {
    let text = message(e, context);
    match kind {
        ErrorKind::Input => ScenarioError::new_err(text),
        ErrorKind::Failure => RunError::new_err(text),
    }
}

/// A count of threads or jobs: >= 1, reduced to 4 x the cores (at least 8) as
/// the CLI does.
pub fn threads(n: usize) -> PyResult<usize> {
    if n == 0 {
        return Err(PyValueError::new_err("threads and jobs must be at least 1"));
    }
    Ok(n.min(wallfollow_campaign::max_parallelism()))
}
