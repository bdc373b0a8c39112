//! finken-core from Python, vectorised over numpy arrays: the same Rust functions the copter
//! runs, applied to every element (stateless functions) or along a time series (filters and
//! controllers, one state carried from row to row). Inputs are float64 arrays (the Python
//! wrapper `finken.core` converts); finken-core computes in f32, as on the copter.
//! Parameters arrive as JSON objects with finken-core's field names and defaults.

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use finken_core::height::{HeightController, HeightGains};
use finken_core::repulsion::{PaperParams, PaperRepulsion};
use finken_core::schedule::{FiringSchedule, SonarScheduler};
use finken_core::sonar_filter::{ConsistencyCheck, FirmwareSonarFilter, KalmanParams, SonarKalman};
use finken_core::wall_avoid::{WallAvoid, WallAvoidParams};
use finken_core::{Attitude, ParamError, Sonar, SonarArray};

fn params<T: serde::de::DeserializeOwned>(json: &str, what: &str) -> PyResult<T> {
    serde_json::from_str(json).map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

fn param_err(what: &str, e: ParamError) -> PyErr {
    PyValueError::new_err(format!("{what}: `{}` {}", e.field, e.reason))
}

fn map1<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    mut f: impl FnMut(f32) -> f32,
) -> Bound<'py, PyArray1<f64>> {
    let out: Vec<f64> = x.as_array().iter().map(|v| f(*v as f32) as f64).collect();
    Array1::from_vec(out).into_pyarray(py)
}

fn sonar_rows(r: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<SonarArray<f32>>> {
    let a = r.as_array();
    if a.ncols() != 4 {
        return Err(PyValueError::new_err(format!(
            "readings must have 4 columns (front, right, back, left), not {}",
            a.ncols()
        )));
    }
    Ok(a.rows()
        .into_iter()
        .map(|row| SonarArray {
            values: [row[0] as f32, row[1] as f32, row[2] as f32, row[3] as f32],
        })
        .collect())
}

fn pairs<'py>(py: Python<'py>, rows: Vec<[f32; 2]>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = rows.len();
    let flat: Vec<f64> = rows
        .iter()
        .flat_map(|p| [p[0] as f64, p[1] as f64])
        .collect();
    Ok(Array2::from_shape_vec((n, 2), flat)
        .map_err(|e| PyValueError::new_err(e.to_string()))?
        .into_pyarray(py))
}

fn same_len(a: usize, b: usize, names: &str) -> PyResult<()> {
    if a != b {
        return Err(PyValueError::new_err(format!(
            "{names} must have the same length ({a} and {b})"
        )));
    }
    Ok(())
}

/// IR ADC counts to metres (the FINken's table), element-wise.
#[pyfunction]
fn ir_adc_to_metres<'py>(
    py: Python<'py>,
    counts: PyReadonlyArray1<'py, f64>,
) -> Bound<'py, PyArray1<f64>> {
    map1(py, counts, finken_core::ir::adc_to_metres)
}

/// Metres to IR ADC counts, element-wise.
#[pyfunction]
fn ir_metres_to_adc<'py>(
    py: Python<'py>,
    z: PyReadonlyArray1<'py, f64>,
) -> Bound<'py, PyArray1<f64>> {
    map1(py, z, finken_core::ir::metres_to_adc)
}

/// One IR conversion (the scalar function).
#[pyfunction]
fn ir_adc_to_metres_scalar(counts: f64) -> f64 {
    finken_core::ir::adc_to_metres(counts as f32) as f64
}

/// Battery compensation of a thrust command at a voltage, element-wise.
#[pyfunction]
fn battery_compensate<'py>(
    py: Python<'py>,
    thrust: PyReadonlyArray1<'py, f64>,
    volts: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (t, v) = (thrust.as_array(), volts.as_array());
    same_len(t.len(), v.len(), "thrust and volts")?;
    let out: Vec<f64> = t
        .iter()
        .zip(v.iter())
        .map(|(t, v)| finken_core::battery::compensate(*t as f32, *v as f32) as f64)
        .collect();
    Ok(Array1::from_vec(out).into_pyarray(py))
}

/// One battery compensation (the scalar function).
#[pyfunction]
fn battery_compensate_scalar(thrust: f64, volts: f64) -> f64 {
    finken_core::battery::compensate(thrust as f32, volts as f32) as f64
}

/// The paper's displacement (eq. 1-2) for each row of readings (N, 4) -> (N, 2).
#[pyfunction]
fn paper_displacement<'py>(
    py: Python<'py>,
    readings: PyReadonlyArray2<'py, f64>,
    params_json: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let p: PaperParams = params(params_json, "paper repulsion parameters")?;
    let rows = sonar_rows(&readings)?;
    pairs(
        py,
        rows.iter()
            .map(|r| finken_core::repulsion::paper_displacement(&p, r))
            .collect(),
    )
}

/// Eq. 1-2 for one axis (the scalar function).
#[pyfunction]
fn paper_axis_scalar(a: f64, b: f64, c: f64, max_range: f64, d_pos: f64, d_neg: f64) -> f64 {
    let f = |v: f64| v as f32;
    finken_core::repulsion::paper_axis(f(a), f(b), f(c), f(max_range), f(d_pos), f(d_neg)) as f64
}

/// Wall-Avoid's capped front-back and left-right differences, per row (N, 4) -> (N, 2).
#[pyfunction]
fn capped_differences<'py>(
    py: Python<'py>,
    readings: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows = sonar_rows(&readings)?;
    pairs(
        py,
        rows.iter()
            .map(finken_core::sonar_filter::capped_differences)
            .collect(),
    )
}

/// The firmware sonar filter along a series of readings (T, 4) -> its values (T, 4).
#[pyfunction]
fn firmware_filter<'py>(
    py: Python<'py>,
    readings: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows = sonar_rows(&readings)?;
    let mut f = FirmwareSonarFilter::default();
    let mut out = Vec::with_capacity(rows.len() * 4);
    for r in &rows {
        for s in Sonar::ALL {
            f.push(s, r[s]);
        }
        out.extend(f.values().values.map(|v| v as f64));
    }
    Ok(Array2::from_shape_vec((rows.len(), 4), out)
        .map_err(|e| PyValueError::new_err(e.to_string()))?
        .into_pyarray(py))
}

/// The 5 cm consistency check along a series (T,) -> its outputs (T,).
#[pyfunction]
fn consistency_check<'py>(
    py: Python<'py>,
    series: PyReadonlyArray1<'py, f64>,
    tolerance: f64,
    initial: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let mut c = ConsistencyCheck::new(tolerance as f32, initial as f32)
        .map_err(|e| param_err("consistency check", e))?;
    Ok(map1(py, series, |v| c.push(v)))
}

/// Estimates and outcome codes.
type KalmanOut<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<i8>>);

/// The sonar Kalman filter along a series with time steps (T,), (T,) -> (estimates,
/// outcomes: 0 accepted, 1 rejected, 2 reset, 3 missing).
#[pyfunction]
fn kalman<'py>(
    py: Python<'py>,
    series: PyReadonlyArray1<'py, f64>,
    dt: PyReadonlyArray1<'py, f64>,
    params_json: &str,
) -> PyResult<KalmanOut<'py>> {
    let p: KalmanParams = params(params_json, "Kalman parameters")?;
    let mut k = SonarKalman::new(p).map_err(|e| param_err("Kalman parameters", e))?;
    let (x, d) = (series.as_array(), dt.as_array());
    same_len(x.len(), d.len(), "series and dt")?;
    let mut est = Vec::with_capacity(x.len());
    let mut outcome = Vec::with_capacity(x.len());
    for (v, dt) in x.iter().zip(d.iter()) {
        let (e, o) = k.push(*v as f32, *dt as f32);
        est.push(e as f64);
        outcome.push(o as u8 as i8);
    }
    Ok((
        Array1::from_vec(est).into_pyarray(py),
        Array1::from_vec(outcome).into_pyarray(py),
    ))
}

/// The height controller at `period` along set-points and measured heights (T,) -> thrust.
/// `gains` is `finken3`, `finken2` or a JSON object of kp, tn, tv, t1, thrust_default.
#[pyfunction]
fn height_controller<'py>(
    py: Python<'py>,
    setpoint: PyReadonlyArray1<'py, f64>,
    measured: PyReadonlyArray1<'py, f64>,
    gains: &str,
    period: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let g = match gains {
        "finken3" => HeightGains::FINKEN3,
        "finken2" => HeightGains::FINKEN2,
        json => params(json, "height gains")?,
    };
    let mut h =
        HeightController::new(g, period as f32).map_err(|e| param_err("height controller", e))?;
    let (s, m) = (setpoint.as_array(), measured.as_array());
    same_len(s.len(), m.len(), "setpoint and measured")?;
    let out: Vec<f64> = s
        .iter()
        .zip(m.iter())
        .map(|(s, m)| h.step(*s as f32, *m as f32) as f64)
        .collect();
    Ok(Array1::from_vec(out).into_pyarray(py))
}

/// Wall-Avoid along a series of filtered readings (T, 4), pilot level -> (roll, pitch) in
/// radians (T, 2).
#[pyfunction]
fn wall_avoid<'py>(
    py: Python<'py>,
    readings: PyReadonlyArray2<'py, f64>,
    params_json: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let p: WallAvoidParams = params(params_json, "Wall-Avoid parameters")?;
    let mut w = WallAvoid::new(p).map_err(|e| param_err("Wall-Avoid parameters", e))?;
    attitude_series(py, &readings, |r| w.step(r, Attitude::LEVEL, false))
}

/// The paper's repulsion with its PD along a series of readings (T, 4) -> (roll, pitch).
#[pyfunction]
fn paper_repulsion<'py>(
    py: Python<'py>,
    readings: PyReadonlyArray2<'py, f64>,
    params_json: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let p: PaperParams = params(params_json, "paper repulsion parameters")?;
    let mut b = PaperRepulsion::new(p).map_err(|e| param_err("paper repulsion parameters", e))?;
    attitude_series(py, &readings, |r| b.step(r))
}

/// Steps a behaviour along readings (T, 4) -> roll, pitch (T, 2).
fn attitude_series<'py>(
    py: Python<'py>,
    readings: &PyReadonlyArray2<'py, f64>,
    mut step: impl FnMut(&SonarArray<f32>) -> Attitude,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let out = sonar_rows(readings)?
        .iter()
        .map(|r| {
            let a = step(r);
            [a.roll, a.pitch]
        })
        .collect();
    pairs(py, out)
}

/// The first `n` pings of a copter's firing schedule: dict of arrays `index`, `sonar`
/// (0 front .. 3 left), `fire_us`, `latch_us`, `available_us` (copter clock).
#[pyfunction]
fn schedule_pings<'py>(
    py: Python<'py>,
    schedule_json: &str,
    n: usize,
    seed: u64,
    copter: u32,
    phase_us: u64,
) -> PyResult<Bound<'py, PyDict>> {
    if n > 100_000_000 {
        return Err(PyValueError::new_err("n must be at most 100 000 000"));
    }
    let s: FiringSchedule = params(schedule_json, "schedule")?;
    let mut sch =
        SonarScheduler::new(s, seed, copter, phase_us).map_err(|e| param_err("schedule", e))?;
    let (mut index, mut sonar, mut fire, mut latch, mut avail) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for _ in 0..n {
        let p = sch.next_ping();
        index.push(p.index as i64);
        sonar.push(p.sonar.index() as i64);
        fire.push(p.fire_us as i64);
        latch.push(p.latch_us as i64);
        avail.push(p.available_us as i64);
    }
    let d = PyDict::new(py);
    d.set_item("index", Array1::from_vec(index).into_pyarray(py))?;
    d.set_item("sonar", Array1::from_vec(sonar).into_pyarray(py))?;
    d.set_item("fire_us", Array1::from_vec(fire).into_pyarray(py))?;
    d.set_item("latch_us", Array1::from_vec(latch).into_pyarray(py))?;
    d.set_item("available_us", Array1::from_vec(avail).into_pyarray(py))?;
    Ok(d)
}

/// Adds the functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(ir_adc_to_metres, m)?)?;
    m.add_function(wrap_pyfunction!(ir_metres_to_adc, m)?)?;
    m.add_function(wrap_pyfunction!(ir_adc_to_metres_scalar, m)?)?;
    m.add_function(wrap_pyfunction!(battery_compensate, m)?)?;
    m.add_function(wrap_pyfunction!(battery_compensate_scalar, m)?)?;
    m.add_function(wrap_pyfunction!(paper_displacement, m)?)?;
    m.add_function(wrap_pyfunction!(paper_axis_scalar, m)?)?;
    m.add_function(wrap_pyfunction!(capped_differences, m)?)?;
    m.add_function(wrap_pyfunction!(firmware_filter, m)?)?;
    m.add_function(wrap_pyfunction!(consistency_check, m)?)?;
    m.add_function(wrap_pyfunction!(kalman, m)?)?;
    m.add_function(wrap_pyfunction!(height_controller, m)?)?;
    m.add_function(wrap_pyfunction!(wall_avoid, m)?)?;
    m.add_function(wrap_pyfunction!(paper_repulsion, m)?)?;
    m.add_function(wrap_pyfunction!(schedule_pings, m)?)?;
    Ok(())
}
