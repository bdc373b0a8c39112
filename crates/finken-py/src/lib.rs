//! Python bindings: conversion only; every piece of logic lives in finken-sim and
//! finken-core. The Python package `finken` (crates/finken-py/python) re-exports this
//! private module `finken._finken`.

use numpy::IntoPyArray;
use numpy::ndarray::{Array1, Array3};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use finken_sim::{Error, builtin};

create_exception!(
    _finken,
    FinkenError,
    PyException,
    "Base class of every finken error."
);
create_exception!(
    _finken,
    ScenarioError,
    FinkenError,
    "A scenario or arena that cannot be used; `file`, `line`, `column`, `field` say where."
);
create_exception!(
    _finken,
    SimulationError,
    FinkenError,
    "A run that failed (a file that could not be written, ...)."
);

/// Converts a finken error to the Python exception of its kind.
fn to_py(py: Python<'_>, e: Error) -> PyErr {
    match e {
        Error::Input(i) => {
            let err = ScenarioError::new_err(i.to_string());
            let value = err.value(py);
            let _ = value.setattr("file", i.location.file.display().to_string());
            let _ = value.setattr("line", i.location.line);
            let _ = value.setattr("column", i.location.column);
            let _ = value.setattr("field", i.field.clone());
            err
        }
        Error::UnknownScenario { .. } => {
            let err = ScenarioError::new_err(e.to_string());
            let value = err.value(py);
            let _ = value.setattr("field", "scenario");
            err
        }
        other => SimulationError::new_err(other.to_string()),
    }
}

/// The built-in scenario names.
#[pyfunction]
fn scenarios() -> Vec<&'static str> {
    builtin::scenario_names()
}

/// The TOML text of a built-in scenario.
#[pyfunction]
fn scenario_toml(name: &str) -> PyResult<&'static str> {
    builtin::SCENARIOS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| PyValueError::new_err(format!("no built-in scenario `{name}`")))
}

/// Everything a run records, before it becomes numpy arrays.
struct Recording {
    time: Vec<f64>,
    positions: Vec<f64>,
    attitudes: Vec<f64>,
    n: usize,
    readings: Vec<(usize, f64, usize, f32, &'static str)>,
    summary: String,
    state_hash: String,
}

fn simulate(
    resolved: finken_sim::Resolved,
    seed: Option<u64>,
    duration: Option<f64>,
    threads: usize,
    record_readings: bool,
) -> Result<Recording, Error> {
    let opts = finken_sim::run::RunOptions {
        seed,
        duration_s: duration,
        threads,
        ..Default::default()
    };
    let resolved = finken_sim::run::apply_overrides(resolved, &opts);
    let track_hz = resolved.scenario.log.tracking_hz;
    let mut sim = finken_sim::Simulation::new(resolved)?;
    sim.set_threads(threads);
    sim.set_record_readings(record_readings);
    let n = sim.copters.len();
    let total = sim.total_steps();
    let mut rec = Recording {
        time: Vec::new(),
        positions: Vec::new(),
        attitudes: Vec::new(),
        n,
        readings: Vec::new(),
        summary: String::new(),
        state_hash: String::new(),
    };
    let start = std::time::Instant::now();
    let mut next = 0u64;
    while sim.steps() < total {
        sim.step();
        while next as f64 / track_hz <= sim.time_s() {
            next += 1;
            rec.time.push(sim.time_s());
            for i in 0..n {
                let p = sim.pose(i).translation;
                rec.positions.extend([p.x as f64, p.y as f64, p.z as f64]);
                rec.attitudes
                    .extend(sim.copters[i].imu_output[0].map(|v| v as f64));
            }
        }
        for (i, c) in sim.copters.iter_mut().enumerate() {
            for r in c.recent_readings.drain(..) {
                if record_readings {
                    rec.readings
                        .push((i, r.t_s, r.sonar.index(), r.metres, r.source.kind()));
                }
            }
        }
    }
    let s = finken_sim::run::summarize(&sim, start.elapsed());
    rec.state_hash = s.state_hash.clone();
    rec.summary = serde_json::to_string(&s).unwrap_or_default();
    Ok(rec)
}

/// Runs a built-in scenario (by name) or a scenario file (by path); the GIL is released
/// while it runs. Returns a dict of numpy arrays and the summary (see finken.run).
#[pyfunction]
#[pyo3(signature = (scenario, seed=None, duration=None, threads=1, readings=true))]
fn run<'py>(
    py: Python<'py>,
    scenario: &str,
    seed: Option<u64>,
    duration: Option<f64>,
    threads: usize,
    readings: bool,
) -> PyResult<Bound<'py, PyDict>> {
    if let Some(d) = duration
        && !(d.is_finite() && d > 0.0)
    {
        return Err(PyValueError::new_err(format!(
            "duration must be a positive number of seconds, not {d}"
        )));
    }
    if threads == 0 {
        return Err(PyValueError::new_err("threads must be at least 1"));
    }
    let name = scenario.to_string();
    let result = py.detach(move || {
        builtin::load(&name).and_then(|r| simulate(r, seed, duration, threads, readings))
    });
    let rec = result.map_err(|e| to_py(py, e))?;
    let t = rec.time.len();
    let shape_err = |e: numpy::ndarray::ShapeError| SimulationError::new_err(e.to_string());
    let out = PyDict::new(py);
    out.set_item("time", Array1::from_vec(rec.time).into_pyarray(py))?;
    out.set_item(
        "positions",
        Array3::from_shape_vec((t, rec.n, 3), rec.positions)
            .map_err(shape_err)?
            .into_pyarray(py),
    )?;
    out.set_item(
        "attitudes",
        Array3::from_shape_vec((t, rec.n, 3), rec.attitudes)
            .map_err(shape_err)?
            .into_pyarray(py),
    )?;
    let k = rec.readings.len();
    let mut copter = Vec::with_capacity(k);
    let mut time = Vec::with_capacity(k);
    let mut sonar = Vec::with_capacity(k);
    let mut metres = Vec::with_capacity(k);
    let mut source = Vec::with_capacity(k);
    for (c, ts, s, m, src) in rec.readings {
        copter.push(c as i64);
        time.push(ts);
        sonar.push(s as i64);
        metres.push(m as f64);
        source.push(src);
    }
    let r = PyDict::new(py);
    r.set_item("copter", Array1::from_vec(copter).into_pyarray(py))?;
    r.set_item("time", Array1::from_vec(time).into_pyarray(py))?;
    r.set_item("sonar", Array1::from_vec(sonar).into_pyarray(py))?;
    r.set_item("metres", Array1::from_vec(metres).into_pyarray(py))?;
    r.set_item("source", source)?;
    out.set_item("readings", r)?;
    out.set_item("summary_json", rec.summary)?;
    out.set_item("state_hash", rec.state_hash)?;
    Ok(out)
}

/// A simulation stepped from Python: for a pilot in the loop, for learning, for looking
/// at the state between steps.
#[pyclass(module = "finken._finken")]
struct Simulation {
    sim: finken_sim::Simulation,
}

#[pymethods]
impl Simulation {
    #[new]
    #[pyo3(signature = (scenario, seed=None, threads=1))]
    fn new(py: Python<'_>, scenario: &str, seed: Option<u64>, threads: usize) -> PyResult<Self> {
        if threads == 0 {
            return Err(PyValueError::new_err("threads must be at least 1"));
        }
        let mut r = builtin::load(scenario).map_err(|e| to_py(py, e))?;
        if let Some(s) = seed {
            r.scenario.seed = s;
        }
        let mut sim = finken_sim::Simulation::new(r).map_err(|e| to_py(py, Error::Input(e)))?;
        sim.set_threads(threads);
        Ok(Simulation { sim })
    }

    /// Advances by `dt` seconds (rounded up to whole physics steps; default one step).
    #[pyo3(signature = (dt=None))]
    fn step(&mut self, py: Python<'_>, dt: Option<f64>) -> PyResult<u64> {
        let hz = self.sim.resolved.scenario.physics_hz;
        let n = match dt {
            None => 1,
            Some(d) if (0.0..=1.0e6).contains(&d) => (d * hz - 1e-9).ceil().max(0.0) as u64,
            Some(d) => {
                return Err(PyValueError::new_err(format!(
                    "dt must be between 0 and 1e6 s, not {d}"
                )));
            }
        };
        let sim = &mut self.sim;
        py.detach(|| {
            for _ in 0..n {
                sim.step();
            }
        });
        Ok(n)
    }

    /// Simulated time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.sim.time_s()
    }

    /// Number of copters.
    #[getter]
    fn copters(&self) -> usize {
        self.sim.copters.len()
    }

    /// The copters' ids.
    #[getter]
    fn ids(&self) -> Vec<String> {
        self.sim.copters.iter().map(|c| c.spec.id.clone()).collect()
    }

    /// Positions, m, shape (N, 3).
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let v: Vec<f64> = (0..self.sim.copters.len())
            .flat_map(|i| self.sim.pose(i).translation.to_array().map(f64::from))
            .collect();
        let a = numpy::ndarray::Array2::from_shape_vec((self.sim.copters.len(), 3), v)
            .map_err(|e| SimulationError::new_err(e.to_string()))?;
        Ok(a.into_pyarray(py))
    }

    /// The sonar values each copter's behaviour sees now (front, right, back, left), m,
    /// shape (N, 4).
    fn sonars<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let v: Vec<f64> = self
            .sim
            .copters
            .iter()
            .flat_map(|c| c.onboard.filtered_readings().values.map(f64::from))
            .collect();
        let a = numpy::ndarray::Array2::from_shape_vec((self.sim.copters.len(), 4), v)
            .map_err(|e| SimulationError::new_err(e.to_string()))?;
        Ok(a.into_pyarray(py))
    }

    /// Whether each copter has crashed.
    fn crashed(&self) -> Vec<bool> {
        self.sim.copters.iter().map(|c| c.crash.is_some()).collect()
    }

    /// Sets a Mixed-Manual copter's sticks (RC units: 13000 is the full 10 degrees), or
    /// hands it back to its scripted pilot with `None`.
    #[pyo3(signature = (copter, sticks))]
    fn set_pilot(&mut self, copter: usize, sticks: Option<(f32, f32, f32)>) -> PyResult<()> {
        let n = self.sim.copters.len();
        let c = self.sim.copters.get_mut(copter).ok_or_else(|| {
            PyValueError::new_err(format!("copter {copter} out of range (0..{n})"))
        })?;
        if c.spec.mode != finken_sim::scenario::Mode::MixedManual {
            return Err(PyValueError::new_err(format!(
                "copter {copter} (`{}`) is not in mode mixed_manual",
                c.spec.id
            )));
        }
        c.onboard
            .set_external_pilot(sticks.map(|(r, p, y)| [r, p, y]));
        Ok(())
    }

    /// The state hash, as in the summary.
    #[getter]
    fn state_hash(&self) -> String {
        format!("{:016x}", self.sim.state_hash())
    }
}

/// Validates a scenario or arena file; returns a one-line description.
#[pyfunction]
fn check(py: Python<'_>, path: &str) -> PyResult<String> {
    builtin::check(std::path::Path::new(path)).map_err(|e| to_py(py, e))
}

/// The private extension module behind the `finken` package.
#[pymodule]
fn _finken(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_toml, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_class::<Simulation>()?;
    m.add("FinkenError", m.py().get_type::<FinkenError>())?;
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    Ok(())
}
