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

mod core;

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
    progress: Option<&(dyn Fn(f64, f64) -> bool + Sync)>,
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
    let total_s = total as f64 / sim.resolved.scenario.physics_hz;
    let mut last_report = start;
    if let Some(p) = progress
        && !p(0.0, total_s)
    {
        return Err(Error::Interrupted);
    }
    while sim.steps() < total {
        sim.step();
        if let Some(p) = progress
            && (last_report.elapsed().as_secs_f64() >= 0.2 || sim.steps() == total)
        {
            last_report = std::time::Instant::now();
            if !p(sim.time_s(), total_s) {
                return Err(Error::Interrupted);
            }
        }
        while next as f64 / track_hz <= sim.time_s() {
            next += 1;
            rec.time.push(sim.time_s());
            for i in 0..n {
                let p = sim.pose(i).translation;
                rec.positions.extend([p.x as f64, p.y as f64, p.z as f64]);
                rec.attitudes
                    .extend(sim.copters[i].imu_output()[0].map(|v| v as f64));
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

/// Loads a scenario: TOML text (with `origin` naming it in errors and anchoring relative
/// arena paths) if given, else a built-in name or a file path.
fn load_any(
    scenario: &str,
    toml_text: Option<&str>,
    origin: Option<&str>,
) -> Result<finken_sim::Resolved, Error> {
    match toml_text {
        Some(t) => Ok(builtin::load_text(
            t,
            std::path::Path::new(origin.unwrap_or("<python scenario>")),
        )?),
        None => builtin::load(scenario),
    }
}

/// Runs a built-in scenario (by name), a scenario file (by path) or TOML text; the GIL is
/// released while it runs, and taken back only to call `progress(sim_s, total_s)` (about
/// five times a second; a False return or an exception stops the run). Returns a dict of
/// numpy arrays and the summary (see finken.run).
#[pyfunction]
#[pyo3(signature = (scenario, seed=None, duration=None, threads=1, readings=true, toml=None, origin=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn run<'py>(
    py: Python<'py>,
    scenario: &str,
    seed: Option<u64>,
    duration: Option<f64>,
    threads: usize,
    readings: bool,
    toml: Option<String>,
    origin: Option<String>,
    progress: Option<Py<PyAny>>,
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
    let raised: std::sync::Mutex<Option<PyErr>> = std::sync::Mutex::new(None);
    let hook = |t: f64, total: f64| -> bool {
        let Some(cb) = progress.as_ref() else {
            return true;
        };
        Python::attach(|py| match cb.call1(py, (t, total)) {
            Ok(v) => !v.bind(py).is(pyo3::types::PyBool::new(py, false)),
            Err(e) => {
                if let Ok(mut r) = raised.lock() {
                    *r = Some(e);
                }
                false
            }
        })
    };
    let hook_ref: Option<&(dyn Fn(f64, f64) -> bool + Sync)> = if progress.is_some() {
        Some(&hook)
    } else {
        None
    };
    let result = py.detach(|| {
        load_any(&name, toml.as_deref(), origin.as_deref())
            .and_then(|r| simulate(r, seed, duration, threads, readings, hook_ref))
    });
    if let Some(e) = raised.lock().ok().and_then(|mut r| r.take()) {
        return Err(e);
    }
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
    fn new(
        py: Python<'_>,
        scenario: &Bound<'_, PyAny>,
        seed: Option<u64>,
        threads: usize,
    ) -> PyResult<Self> {
        if threads == 0 {
            return Err(PyValueError::new_err("threads must be at least 1"));
        }
        // a name or path, or a finken.Scenario (anything with to_toml() and origin)
        let loaded = if let Ok(name) = scenario.extract::<String>() {
            builtin::load(&name)
        } else if scenario.hasattr("to_toml")? {
            let text: String = scenario.call_method0("to_toml")?.extract()?;
            let origin: String = scenario.getattr("origin")?.extract()?;
            load_any("", Some(&text), Some(&origin))
        } else {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "scenario must be a name, a path or a finken.Scenario, not {}",
                scenario.get_type().name()?
            )));
        };
        let mut r = loaded.map_err(|e| to_py(py, e))?;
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

/// Validates scenario TOML text; raises ScenarioError naming the field.
#[pyfunction]
#[pyo3(signature = (text, origin=None))]
fn check_text(py: Python<'_>, text: &str, origin: Option<&str>) -> PyResult<()> {
    load_any("", Some(text), origin)
        .map(|_| ())
        .map_err(|e| to_py(py, e))
}

/// The text of a scenario: a built-in's TOML or a file's contents, and its origin.
#[pyfunction]
fn scenario_source(py: Python<'_>, name_or_path: &str) -> PyResult<(String, String)> {
    if let Some((n, t)) = builtin::SCENARIOS.iter().find(|(n, _)| *n == name_or_path) {
        return Ok((t.to_string(), format!("<built-in {n}>")));
    }
    let path = std::path::Path::new(name_or_path);
    if !path.exists() {
        return Err(to_py(
            py,
            Error::UnknownScenario {
                name: name_or_path.into(),
                known: builtin::scenario_names().join(", "),
            },
        ));
    }
    let text = finken_sim::scenario::read(path).map_err(|e| to_py(py, e))?;
    Ok((text, name_or_path.to_string()))
}

/// TOML text to a JSON object (for the Python Scenario's dict).
#[pyfunction]
#[pyo3(signature = (text, origin=None))]
fn toml_to_json(py: Python<'_>, text: &str, origin: Option<&str>) -> PyResult<String> {
    let src = finken_sim::scenario::Source {
        text,
        origin: std::path::PathBuf::from(origin.unwrap_or("<python scenario>")),
    };
    let v: toml::Value =
        toml::from_str(text).map_err(|e| to_py(py, Error::Input(src.toml_error(&e))))?;
    serde_json::to_string(&v).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// A JSON object to TOML text.
#[pyfunction]
fn json_to_toml(json: &str) -> PyResult<String> {
    let v: serde_json::Value =
        serde_json::from_str(json).map_err(|e| PyValueError::new_err(e.to_string()))?;
    toml::to_string(&v).map_err(|e| {
        PyValueError::new_err(format!(
            "the scenario cannot be written as TOML: {e} (None values and mixed lists have no TOML form)"
        ))
    })
}

/// A numpy column from an iterator.
fn col<'py, T: numpy::Element>(
    py: Python<'py>,
    it: impl Iterator<Item = T>,
) -> Bound<'py, numpy::PyArray1<T>> {
    Array1::from_iter(it).into_pyarray(py)
}

/// Reads a finken MCAP log into arrays (see finken.read_log).
#[pyfunction]
fn read_log<'py>(py: Python<'py>, path: &str) -> PyResult<Bound<'py, PyDict>> {
    let p = path.to_string();
    let log = py
        .detach(move || finken_sim::logread::read(std::path::Path::new(&p)))
        .map_err(|e| to_py(py, e))?;
    let (t, n) = (log.time.len(), log.copter_ids.len());
    let shape_err = |e: numpy::ndarray::ShapeError| SimulationError::new_err(e.to_string());
    let arr3 = |v: Vec<f64>, w: usize| {
        Array3::from_shape_vec((t, n, w), v)
            .map(|a| a.into_pyarray(py))
            .map_err(shape_err)
    };
    let d = PyDict::new(py);
    d.set_item("scenario", &log.scenario)?;
    d.set_item("seed", log.seed)?;
    d.set_item("scenario_toml", &log.scenario_toml)?;
    d.set_item("summary_json", &log.summary_json)?;
    d.set_item("copter_ids", &log.copter_ids)?;
    d.set_item("complete", log.complete)?;
    d.set_item("error", &log.error)?;
    d.set_item("time", Array1::from_vec(log.time).into_pyarray(py))?;
    d.set_item("positions", arr3(log.positions, 3)?)?;
    d.set_item("orientations", arr3(log.orientations, 4)?)?;
    d.set_item("velocities", arr3(log.velocities, 3)?)?;
    d.set_item("attitudes", arr3(log.attitudes, 3)?)?;
    d.set_item("sonar_raw", arr3(log.sonar_raw, 4)?)?;
    d.set_item(
        "height",
        numpy::ndarray::Array2::from_shape_vec((t, n), log.height)
            .map_err(shape_err)?
            .into_pyarray(py),
    )?;
    d.set_item(
        "crashed",
        numpy::ndarray::Array2::from_shape_vec((t, n), log.crashed)
            .map_err(shape_err)?
            .into_pyarray(py),
    )?;
    let r = PyDict::new(py);
    let rd = &log.readings;
    r.set_item("copter", col(py, rd.iter().map(|x| x.copter as i64)))?;
    r.set_item("time", col(py, rd.iter().map(|x| x.t)))?;
    r.set_item("sonar", col(py, rd.iter().map(|x| x.sonar as i64)))?;
    r.set_item("metres", col(py, rd.iter().map(|x| x.metres)))?;
    r.set_item(
        "source",
        rd.iter().map(|x| x.source.as_str()).collect::<Vec<_>>(),
    )?;
    d.set_item("readings", r)?;
    let ev = PyDict::new(py);
    let e = &log.events;
    ev.set_item("copter", col(py, e.iter().map(|x| x.copter as i64)))?;
    ev.set_item("time", col(py, e.iter().map(|x| x.t)))?;
    ev.set_item(
        "kind",
        e.iter().map(|x| x.kind.as_str()).collect::<Vec<_>>(),
    )?;
    ev.set_item(
        "cause",
        e.iter().map(|x| x.cause.as_str()).collect::<Vec<_>>(),
    )?;
    d.set_item("events", ev)?;
    let tl = PyDict::new(py);
    let m = &log.telemetry;
    tl.set_item("copter", col(py, m.iter().map(|x| x.copter as i64)))?;
    tl.set_item("sent", col(py, m.iter().map(|x| x.sent)))?;
    tl.set_item("received", col(py, m.iter().map(|x| x.received)))?;
    tl.set_item("height", col(py, m.iter().map(|x| x.height)))?;
    let flat = |k: usize, f: &dyn Fn(&finken_sim::logread::TelemetryRow) -> Vec<f64>| {
        numpy::ndarray::Array2::from_shape_vec((m.len(), k), m.iter().flat_map(f).collect())
            .map(|a| a.into_pyarray(py))
            .map_err(shape_err)
    };
    tl.set_item("sonars_cm", flat(4, &|x| x.sonars_cm.to_vec())?)?;
    tl.set_item("attitude", flat(3, &|x| x.attitude.to_vec())?)?;
    d.set_item("telemetry", tl)?;
    Ok(d)
}

/// The private extension module behind the `finken` package.
#[pymodule]
fn _finken(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_toml, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(check_text, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_source, m)?)?;
    m.add_function(wrap_pyfunction!(toml_to_json, m)?)?;
    m.add_function(wrap_pyfunction!(json_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(read_log, m)?)?;
    core::register(m)?;
    m.add_class::<Simulation>()?;
    m.add("FinkenError", m.py().get_type::<FinkenError>())?;
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    Ok(())
}
