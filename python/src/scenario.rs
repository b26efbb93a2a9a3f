//! `wallfollow.load` and the `Scenario` class: a scenario file read, overridden
//! and validated by `wallfollow_experiment::scenario`, exactly as the CLI does.

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyString};
use std::path::{Path, PathBuf};
use wallfollow_experiment::run::step_count;
use wallfollow_experiment::scenario::{self, Override, Scenario};

use crate::errors;

/// A validated scenario (what `wallfollow validate` accepts): the file, the
/// overrides and the seed it was loaded with, and the scenario itself.
#[pyclass(module = "wallfollow", name = "Scenario", frozen)]
pub struct PyScenario {
    pub inner: Scenario,
    /// The file, as given.
    pub path: PathBuf,
    /// The overrides applied, in order.
    pub overrides: Vec<Override>,
    /// The seed given (replacing `experiment.seed`), if any.
    pub seed: Option<u64>,
}

/// One override's value as the CLI's `--set` would spell it: strings as they are,
/// booleans as TOML's `true`/`false`, anything else as `str(value)`.
fn value_text(v: &Bound<'_, PyAny>) -> PyResult<String> {
    if let Ok(b) = v.cast::<PyBool>() {
        return Ok(if b.is_true() { "true" } else { "false" }.to_owned());
    }
    if let Ok(s) = v.cast::<PyString>() {
        return s.to_cow().map(|c| c.into_owned());
    }
    v.str()?.to_cow().map(|c| c.into_owned())
}

/// `overrides` as `PATH=VALUE` texts: a mapping of dotted paths to values, or a
/// sequence of `"PATH=VALUE"` strings (the CLI's `--set` arguments), in order.
pub fn override_texts(overrides: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    let Some(o) = overrides else { return Ok(Vec::new()) };
    if o.is_none() {
        return Ok(Vec::new());
    }
    if let Ok(d) = o.cast::<PyDict>() {
        return d.iter().map(|(k, v)| Ok(format!("{}={}", value_text(&k)?, value_text(&v)?))).collect();
    }
    if o.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(
            "overrides: a dict {\"path\": value} or a list of \"PATH=VALUE\" strings, not one string",
        ));
    }
    o.try_iter()?
        .map(|item| {
            let item = item?;
            item.cast::<PyString>()
                .map_err(|_| {
                    PyTypeError::new_err("overrides: each item of a list must be a \"PATH=VALUE\" string")
                })?
                .to_cow()
                .map(|c| c.into_owned())
        })
        .collect()
}

/// Loads `path` with `overrides` (texts) after `earlier`, as `wallfollow run PATH
/// --set ... --seed SEED` does; errors are the CLI's.
pub fn load_path(
    path: &Path,
    earlier: &[Override],
    texts: &[String],
    seed: Option<u64>,
) -> PyResult<PyScenario> {
    let to_py = |e: scenario::ScenarioError| errors::to_py(&e, e.kind(), None);
    let mut overrides = earlier.to_vec();
    overrides.extend(scenario::parse_overrides(path, texts).map_err(to_py)?);
    let inner = scenario::load(path, &overrides, seed).map_err(to_py)?;
    Ok(PyScenario { inner, path: path.to_path_buf(), overrides, seed })
}

/// The scenario a Python argument names: a `Scenario` (reloaded with further
/// `overrides` or another `seed` if given) or a path to a scenario file.
pub fn scenario_arg(
    obj: &Bound<'_, PyAny>,
    overrides: Option<&Bound<'_, PyAny>>,
    seed: Option<u64>,
) -> PyResult<Py<PyScenario>> {
    let py = obj.py();
    let texts = override_texts(overrides)?;
    if let Ok(s) = obj.cast::<PyScenario>() {
        if texts.is_empty() && seed.is_none() {
            return Ok(s.clone().unbind());
        }
        let s = s.get();
        return Py::new(py, load_path(&s.path, &s.overrides, &texts, seed.or(s.seed))?);
    }
    let path: PathBuf = obj.extract().map_err(|_: PyErr| {
        PyTypeError::new_err(
            "expected a wallfollow.Scenario or the path of a scenario file (str or os.PathLike)",
        )
    })?;
    Py::new(py, load_path(&path, &[], &texts, seed)?)
}

/// Reads, overrides and validates a scenario file.
///
/// `overrides`: `{"robots.follower.track.mirror_filter": "gated"}` or
/// `["experiment.duration_s=30"]`, applied in order as the CLI's `--set`.
/// `seed` replaces `experiment.seed`. Raises `ScenarioError` with the CLI's
/// one-line message (file, line or override, field).
#[pyfunction]
#[pyo3(signature = (path, overrides=None, seed=None))]
pub fn load(path: PathBuf, overrides: Option<&Bound<'_, PyAny>>, seed: Option<u64>) -> PyResult<PyScenario> {
    load_path(&path, &[], &override_texts(overrides)?, seed)
}

#[pymethods]
impl PyScenario {
    /// The scenario's `name`.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// The scenario's `description`, if any.
    #[getter]
    fn description(&self) -> Option<&str> {
        self.inner.description.as_deref()
    }

    /// The file it was loaded from, as given.
    #[getter]
    fn path(&self) -> &Path {
        &self.path
    }

    /// The overrides applied, as `PATH=VALUE` texts.
    #[getter]
    fn overrides(&self) -> Vec<String> {
        self.overrides.iter().map(Override::to_string).collect()
    }

    /// Simulated time, s.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.inner.duration_s
    }

    /// Control period and integration step, s.
    #[getter]
    fn dt_s(&self) -> f64 {
        self.inner.world.dt_s
    }

    /// Steps a run simulates.
    #[getter]
    fn steps(&self) -> u64 {
        step_count(&self.inner)
    }

    /// The world's seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.world.seed
    }

    /// The robots' names, in file order (index = R&B id).
    #[getter]
    fn robots(&self) -> Vec<String> {
        self.inner.robots.iter().map(|r| r.name.clone()).collect()
    }

    /// Each robot's controller kind (`wall_follow`, `track`, `braitenberg`), by name.
    #[getter]
    fn controllers(&self) -> Vec<(String, &'static str)> {
        self.inner.robots.iter().map(|r| (r.name.clone(), r.controller.kind())).collect()
    }

    /// Each robot's plot colour (r, g, b in 0..255), the CLI's plot's.
    #[getter]
    fn colors(&self) -> Vec<(u8, u8, u8)> {
        self.inner
            .robots
            .iter()
            .enumerate()
            .map(|(i, r)| match r.color {
                Some([r, g, b]) => (r, g, b),
                None => {
                    let c = wallfollow_plot::default_color(i);
                    (c.0, c.1, c.2)
                }
            })
            .collect()
    }

    /// Each robot's start pose (x m, y m, theta rad).
    #[getter]
    fn start_poses(&self) -> Vec<(f64, f64, f64)> {
        self.inner.world.robots.iter().map(|r| (r.pose.x, r.pose.y, r.pose.theta)).collect()
    }

    /// Each robot's body radius, m.
    #[getter]
    fn radii_m(&self) -> Vec<f64> {
        self.inner.world.robots.iter().map(|r| r.body.radius_m).collect()
    }

    /// The walls: (points as (x m, y m), closed).
    #[getter]
    fn walls(&self) -> Vec<(Vec<(f64, f64)>, bool)> {
        self.inner
            .world
            .walls
            .iter()
            .map(|w| (w.points.iter().map(|p| (p.x, p.y)).collect(), w.closed))
            .collect()
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}: {} robots, {} walls, {} s at dt {} s, seed {})",
            self.inner.name,
            self.inner.robots.len(),
            self.inner.world.walls.len(),
            self.inner.duration_s,
            self.inner.world.dt_s,
            self.inner.world.seed
        )
    }
}
