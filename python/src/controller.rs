//! Python controllers: a Python callable behind `wallfollow_control::Controller`,
//! and the `Readings` it is handed (exactly what a Rust controller gets).

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};
use std::sync::{Arc, Mutex};
use wallfollow_control::{Controller, Decision, Mode, Readings, WheelCommand};

/// One range & bearing message as the board reports it.
#[pyclass(module = "wallfollow", name = "RabReading", frozen)]
pub struct PyRabReading {
    /// Bearing in the receiver's frame, rad (CCW positive, forward 0).
    #[pyo3(get)]
    bearing_rad: f64,
    /// Range estimated from the received intensity, m.
    #[pyo3(get)]
    range_m: f64,
    /// The sender's id (its index in the scenario); the robot's own id marks its
    /// own signal returned by a surface.
    #[pyo3(get)]
    sender: u32,
}

#[pymethods]
impl PyRabReading {
    fn __repr__(&self) -> String {
        format!(
            "RabReading(bearing_rad={}, range_m={}, sender={})",
            self.bearing_rad, self.range_m, self.sender
        )
    }
}

/// What a controller sees in one control period.
#[pyclass(module = "wallfollow", name = "Readings", frozen)]
pub struct PyReadings {
    /// Control period, s.
    #[pyo3(get)]
    dt_s: f64,
    /// Raw IR proximity values ps0..ps7 (0..4095, higher is closer; ps0
    /// front-right, clockwise seen from above), a tuple of 8 ints.
    #[pyo3(get)]
    ir_raw: Py<PyTuple>,
    /// Range & bearing messages received this period, in delivery order.
    #[pyo3(get)]
    rab: Py<PyList>,
    /// This robot's own id (its index in the scenario).
    #[pyo3(get)]
    self_id: u32,
}

impl PyReadings {
    pub fn new(py: Python<'_>, r: &Readings<'_>) -> PyResult<Py<PyReadings>> {
        let ir_raw = PyTuple::new(py, r.ir_raw)?.unbind();
        let rab = PyList::empty(py);
        for m in r.rab {
            rab.append(PyRabReading { bearing_rad: m.bearing_rad, range_m: m.range_m, sender: m.sender })?;
        }
        Py::new(py, PyReadings { dt_s: r.dt_s, ir_raw, rab: rab.unbind(), self_id: r.self_id })
    }
}

#[pymethods]
impl PyReadings {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "Readings(dt_s={}, ir_raw={}, rab={}, self_id={})",
            self.dt_s,
            self.ir_raw.bind(py).repr()?,
            self.rab.bind(py).repr()?,
            self.self_id
        ))
    }
}

/// The first exception a Python controller raised, kept until the step ends.
pub type ErrorSlot = Arc<Mutex<Option<PyErr>>>;

/// A Python callable `f(readings) -> (left_rad_s, right_rad_s)` as a controller.
/// Its mode in the logs is `python`. An exception (or a result that is not two
/// numbers) stops the robot for that period and is kept in `errors`, for the
/// simulation to raise once the step is done.
pub struct PyController {
    pub step: Py<PyAny>,
    pub robot: String,
    pub errors: ErrorSlot,
}

impl PyController {
    fn call(&self, py: Python<'_>, r: &Readings<'_>) -> PyResult<WheelCommand> {
        let readings = PyReadings::new(py, r)?;
        let out = self.step.bind(py).call1((readings,))?;
        let (left_rad_s, right_rad_s): (f64, f64) = out.extract().map_err(|_: PyErr| {
            let got = out.repr().map(|s| s.to_string()).unwrap_or_else(|_| "?".into());
            PyTypeError::new_err(format!(
                "robot {:?}: a controller must return (left_rad_s, right_rad_s), two numbers; got {got}",
                self.robot
            ))
        })?;
        Ok(WheelCommand { left_rad_s, right_rad_s })
    }
}

impl Controller for PyController {
    fn step(&mut self, r: &Readings<'_>) -> Decision {
        let wheels = Python::attach(|py| match self.call(py, r) {
            Ok(w) => w,
            Err(e) => {
                let mut slot = self.errors.lock().unwrap_or_else(|p| p.into_inner());
                slot.get_or_insert(e);
                WheelCommand::default()
            }
        });
        Decision { wheels, mode: Mode::Custom("python"), steered_to: None }
    }
}
