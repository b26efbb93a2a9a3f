//! `wallfollow.Simulation`: a scenario's world stepped from Python, its ground
//! truth read after any step, and robots driven by Python controllers.

use pyo3::exceptions::{PyKeyError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use wallfollow_experiment::run::{self, provenance_name};
use wallfollow_experiment::scenario::Scenario;
use wallfollow_sim::{Provenance, Simulation};

use crate::controller::{ErrorSlot, PyController, PyReadings};
use crate::errors;
use crate::scenario::{PyScenario, scenario_arg};

/// A running world built from a scenario, exactly as `wallfollow run` builds it
/// (its controllers, its wire).
#[pyclass(module = "wallfollow", name = "Simulation")]
pub struct PySimulation {
    /// Only ever used through `&mut self` (`get_mut`): the mutex makes the class
    /// `Sync` as PyO3 asks, and is never contended.
    sim: Mutex<Simulation>,
    scenario: Py<PyScenario>,
    names: Vec<String>,
    /// Which robots run a Python controller.
    python: Vec<bool>,
    threads: usize,
    errors: ErrorSlot,
}

impl PySimulation {
    fn sim(&mut self) -> PyResult<&mut Simulation> {
        self.sim.get_mut().map_err(|_| PyRuntimeError::new_err("the simulation panicked earlier"))
    }

    fn index(&self, robot: &str) -> PyResult<usize> {
        self.names.iter().position(|n| n == robot).ok_or_else(|| {
            PyKeyError::new_err(format!("unknown robot {robot:?} (robots are: {})", self.names.join(", ")))
        })
    }

    fn scenario_ref<'a>(&'a self, py: Python<'a>) -> &'a Scenario {
        &self.scenario.bind(py).get().inner
    }

    /// The exception a Python controller raised in the last step, if any.
    fn raised(&self) -> PyResult<()> {
        let mut slot = self.errors.lock().unwrap_or_else(|p| p.into_inner());
        match slot.take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

#[pymethods]
impl PySimulation {
    /// `Simulation(scenario_or_path, overrides=None, seed=None, threads=1)`: the
    /// world of a `Scenario` or of a scenario file (loaded as `wallfollow.load`
    /// does), at time 0. `threads` for sensing and control (results do not
    /// depend on it).
    #[new]
    #[pyo3(signature = (scenario, overrides=None, seed=None, threads=1))]
    fn new(
        scenario: &Bound<'_, PyAny>,
        overrides: Option<&Bound<'_, PyAny>>,
        seed: Option<u64>,
        threads: usize,
    ) -> PyResult<Self> {
        let py = scenario.py();
        let threads = errors::threads(threads)?;
        let sc = scenario_arg(scenario, overrides, seed)?;
        let s = &sc.bind(py).get().inner;
        let mut sim =
            run::build(s).map_err(|e| errors::to_py(&e, wallfollow_experiment::ErrorKind::Failure, None))?;
        sim.set_threads(threads);
        let names: Vec<String> = s.robots.iter().map(|r| r.name.clone()).collect();
        Ok(PySimulation {
            sim: Mutex::new(sim),
            python: vec![false; names.len()],
            names,
            scenario: sc,
            threads,
            errors: Arc::default(),
        })
    }

    /// Advances the world by `n` control periods (each `dt_s` s). Without Python
    /// controllers the GIL is released meanwhile. Ctrl-C (`KeyboardInterrupt`)
    /// stops it between steps, the steps done kept. A Python controller's exception
    /// is raised after the step in which it happened (its robot stood still in
    /// that step).
    #[pyo3(signature = (n=1))]
    fn step(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        let any_python = self.python.iter().any(|&p| p);
        let threads = self.threads;
        if !any_python {
            // in chunks, checking for Ctrl-C between them: a chunk doubles while
            // it takes less than the poll period (the same steps as one `step_n`)
            let sim = self.sim()?;
            let (mut left, mut chunk) = (n, 1u64);
            while left > 0 {
                let k = chunk.min(left);
                let started = Instant::now();
                py.detach(|| sim.step_n(k));
                left -= k;
                py.check_signals()?;
                if started.elapsed() < crate::interrupt::POLL {
                    chunk = chunk.saturating_mul(2);
                }
            }
            return Ok(());
        }
        for _ in 0..n {
            let sim = self.sim()?;
            if threads == 1 {
                // the controllers run on this thread, which holds the GIL
                sim.step();
            } else {
                // the controllers run on worker threads that take the GIL in turn
                py.detach(|| sim.step());
            }
            self.raised()?;
            py.check_signals()?;
        }
        Ok(())
    }

    /// Steps done.
    #[getter]
    fn steps(&mut self) -> PyResult<u64> {
        Ok(self.sim()?.steps())
    }

    /// Simulated time, s.
    #[getter]
    fn time_s(&mut self) -> PyResult<f64> {
        Ok(self.sim()?.time_s())
    }

    /// Control period, s.
    #[getter]
    fn dt_s(&mut self) -> PyResult<f64> {
        Ok(self.sim()?.dt_s())
    }

    /// The robots' names, in scenario order (index = R&B id).
    #[getter]
    fn robots(&self) -> Vec<String> {
        self.names.clone()
    }

    /// The scenario the world was built from.
    #[getter]
    fn scenario(&self, py: Python<'_>) -> Py<PyScenario> {
        self.scenario.clone_ref(py)
    }

    /// A robot's pose: (x m, y m, theta rad), world frame.
    fn pose(&mut self, robot: &str) -> PyResult<(f64, f64, f64)> {
        let i = self.index(robot)?;
        let p = self.sim()?.states()[i].pose;
        Ok((p.x, p.y, p.theta))
    }

    /// Every robot's state as numpy arrays (one entry per robot, scenario order):
    /// `robot` (names), `x`, `y` (m), `theta` (rad), `mode` (the controller's,
    /// as in trajectory.csv), `left_rad_s`, `right_rad_s` (applied wheel speeds,
    /// rad/s), `clearance_m` (to the nearest wall or body, m), `contacts` (so
    /// far), `touching` (now), `ir_max` (largest raw IR reading).
    #[getter]
    fn states<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let np = py.import("numpy")?;
        let names = self.names.clone();
        let st = self.sim()?.states();
        let d = PyDict::new(py);
        let f = |get: &dyn Fn(&wallfollow_sim::RobotState) -> f64| -> PyResult<Bound<'py, PyAny>> {
            np.call_method1("array", (st.iter().map(get).collect::<Vec<f64>>(),))
        };
        d.set_item("robot", np.call_method1("array", (names,))?)?;
        d.set_item("x", f(&|s| s.pose.x)?)?;
        d.set_item("y", f(&|s| s.pose.y)?)?;
        d.set_item("theta", f(&|s| s.pose.theta)?)?;
        let modes: Vec<&str> = st.iter().map(|s| s.decision.mode.as_str()).collect();
        d.set_item("mode", np.call_method1("array", (modes,))?)?;
        d.set_item("left_rad_s", f(&|s| s.wheels.left_rad_s)?)?;
        d.set_item("right_rad_s", f(&|s| s.wheels.right_rad_s)?)?;
        d.set_item("clearance_m", f(&|s| s.clearance_m)?)?;
        let contacts: Vec<u64> = st.iter().map(|s| s.contacts).collect();
        d.set_item("contacts", np.call_method1("array", (contacts,))?)?;
        let touching: Vec<bool> = st.iter().map(|s| s.touching).collect();
        d.set_item("touching", np.call_method1("array", (touching,))?)?;
        let ir_max: Vec<u16> = st.iter().map(|s| s.ir_raw.iter().copied().max().unwrap_or(0)).collect();
        d.set_item("ir_max", np.call_method1("array", (ir_max,))?)?;
        Ok(d)
    }

    /// What `robot`'s controller was handed in the last step, exactly (raw IR
    /// values, R&B readings after the scenario's wire); before the first step,
    /// zero IR and no readings.
    fn readings(&mut self, py: Python<'_>, robot: &str) -> PyResult<Py<PyReadings>> {
        let i = self.index(robot)?;
        let sim = self.sim()?;
        PyReadings::new(py, &sim.readings(i))
    }

    /// What `robot` received in the last step with its ground truth, one dict
    /// per detection in delivery order, the fields of detections.csv: `index`,
    /// `sender` (name), `bearing_rad`, `range_m` (as measured), `provenance`
    /// (`direct`, `wall`, `corner`, `body`), `surface` (`wall<i>.segment<j>`, a
    /// robot's name, or "" for direct), `true_bearing_rad` (rad), `path_m` (m),
    /// `steered` (whether the controller steered on it).
    fn ground_truth_detections<'py>(
        &mut self,
        py: Python<'py>,
        robot: &str,
    ) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let i = self.index(robot)?;
        let names = self.names.clone();
        let sim = self.sim()?;
        let steered = sim.states()[i].decision.steered_to;
        let mut out = Vec::new();
        for (k, d) in sim.detections(i).iter().enumerate() {
            let e = PyDict::new(py);
            let sender = names.get(d.reading.sender as usize).map_or("?", String::as_str);
            let surface = match d.provenance {
                Provenance::Direct => String::new(),
                Provenance::Wall(id) | Provenance::Corner(id) => {
                    format!("wall{}.segment{}", id.wall, id.segment)
                }
                Provenance::Body(j) => names.get(j as usize).cloned().unwrap_or_default(),
            };
            e.set_item("index", k)?;
            e.set_item("sender", sender)?;
            e.set_item("bearing_rad", d.reading.bearing_rad)?;
            e.set_item("range_m", d.reading.range_m)?;
            e.set_item("provenance", provenance_name(&d.provenance))?;
            e.set_item("surface", surface)?;
            e.set_item("true_bearing_rad", d.true_bearing_rad)?;
            e.set_item("path_m", d.path_m)?;
            e.set_item("steered", steered == Some(k))?;
            out.push(e);
        }
        Ok(out)
    }

    /// Drives `robot` from the next step on with a Python controller: a callable
    /// `f(readings) -> (left_rad_s, right_rad_s)` or an object with such a `step`
    /// method (wheel angular speeds, rad/s, before the wheel limit and motor
    /// gain). `None` puts back the scenario's own controller, fresh. The robot's
    /// mode in states and logs is `python`. Deterministic: the same scenario,
    /// seed and Python code give the same run.
    fn set_controller(&mut self, py: Python<'_>, robot: &str, controller: &Bound<'_, PyAny>) -> PyResult<()> {
        let i = self.index(robot)?;
        let boxed: wallfollow_sim::BoxedController = if controller.is_none() {
            self.python[i] = false;
            self.scenario_ref(py).robots[i].controller.build()
        } else {
            let step =
                if controller.hasattr("step")? { controller.getattr("step")? } else { controller.clone() };
            if !step.is_callable() {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "robot {robot:?}: a controller is a callable f(readings) -> (left_rad_s, right_rad_s) \
                     or an object with such a step method"
                )));
            }
            self.python[i] = true;
            Box::new(PyController {
                step: step.unbind(),
                robot: robot.to_owned(),
                errors: self.errors.clone(),
            })
        };
        self.sim()?.set_controller(i, boxed);
        Ok(())
    }

    fn __repr__(&mut self) -> PyResult<String> {
        let names = self.names.join(", ");
        let sim = self.sim()?;
        Ok(format!("Simulation({} steps, t = {} s, robots: {names})", sim.steps(), sim.time_s()))
    }
}
