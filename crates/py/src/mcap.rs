//! MCAP logs (DESIGN §8): read a run's log into numpy columns, and write a synthetic
//! log so the Python tests can check files made by the real writer. Thin: the work is
//! in `poise_log`; this converts at the edge and releases the GIL.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use numpy::ndarray::{Array1, ArrayD, IxDyn};
use numpy::IntoPyArray;
use poise_log::{self as log, Column, LogCompression, LogError, LogSink, LoggerConfig};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::error::PoiseError;

pub(crate) fn log_err(err: LogError) -> PyErr {
    match err {
        LogError::Config(_) => PyValueError::new_err(err.to_string()),
        LogError::Io(io) => io.into(),
        LogError::Interrupt(_) | LogError::WriterPanicked => PyRuntimeError::new_err(err.to_string()),
        other => PoiseError::new_err(other.to_string()),
    }
}

fn format_err(e: impl std::fmt::Display) -> PyErr {
    PoiseError::new_err(e.to_string())
}

/// One column as numpy: numbers and arrays as float64 of shape (rows, ...), texts as
/// a unicode array of the same shapes, a field of mixed kinds as a list of Python
/// values.
fn column<'py>(py: Python<'py>, rows: usize, column: Column) -> PyResult<Bound<'py, PyAny>> {
    let shaped = |shape: &[usize]| [&[rows][..], shape].concat();
    Ok(match column {
        Column::Numbers(v) => Array1::from_vec(v).into_pyarray(py).into_any(),
        Column::Texts(v) => py.import("numpy")?.call_method1("array", (v, "U"))?.into_any(),
        Column::Arrays { shape, values } => ArrayD::from_shape_vec(IxDyn(&shaped(&shape)), values)
            .map_err(format_err)?
            .into_pyarray(py)
            .into_any(),
        Column::TextArrays { shape, values } => {
            let numpy = py.import("numpy")?;
            let flat = numpy.call_method1("array", (values, "U"))?;
            flat.call_method1("reshape", (shaped(&shape),))?
        }
        Column::Values(values) => {
            let loads = py.import("json")?.getattr("loads")?;
            let items = values
                .iter()
                .map(|v| loads.call1((v.to_string(),)))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
    })
}

/// A log format by name (`foxglove`, `ros2`); `ValueError` for another.
pub(crate) fn log_format(name: &str) -> PyResult<poise_log::RobotLogFormat> {
    name.parse().map_err(log_err)
}

/// `poise.read_log(path, strict=False)`: channel -> field -> numpy array.
#[pyfunction]
#[pyo3(signature = (path, strict = false))]
pub fn read_log(py: Python<'_>, path: PathBuf, strict: bool) -> PyResult<Bound<'_, PyDict>> {
    let data = py.detach(|| log::read_log(&path)).map_err(log_err)?;
    if let (true, Some(reason)) = (strict, &data.truncated) {
        return Err(PoiseError::new_err(format!(
            "{} is not finalised (reading stopped: {reason})",
            path.display()
        )));
    }
    if !data.skipped.is_empty() {
        let what: Vec<String> = data
            .skipped
            .iter()
            .map(|(topic, s)| format!("{topic}: {} message(s), {}", s.count, s.reason))
            .collect();
        let text = format!("{}: messages not decoded: {}", path.display(), what.join("; "));
        if strict {
            return Err(PoiseError::new_err(text));
        }
        py.import("warnings")?.call_method1("warn", (text,))?;
    }
    let out = PyDict::new(py);
    for (topic, channel) in data.channels {
        let fields = PyDict::new(py);
        let rows = channel.rows;
        fields.set_item("log_time_ns", Array1::from_vec(channel.log_time_ns).into_pyarray(py))?;
        for (name, values) in channel.columns {
            fields.set_item(name, column(py, rows, values)?)?;
        }
        out.set_item(topic, fields)?;
    }
    Ok(out)
}

/// `poise.log_truncated(path)`: why reading stopped early, or None for a finalised file.
#[pyfunction]
pub fn log_truncated(py: Python<'_>, path: PathBuf) -> PyResult<Option<String>> {
    let data = py.detach(|| log::read_log(&path)).map_err(log_err)?;
    Ok(data.truncated)
}

/// `poise.write_synthetic_log(...)`: a log of closed-form values through the real
/// logger; with `pace_s` > 0 it sleeps between ticks, for tests that kill the writer.
#[pyfunction]
#[pyo3(signature = (path, samples, horizon, axes = 2, pace_s = 0.0, chunk_size = 1 << 20, flush_interval_s = 1.0, compression = "zstd"))]
#[allow(clippy::too_many_arguments)]
pub fn write_synthetic_log<'py>(
    py: Python<'py>,
    path: PathBuf,
    samples: u64,
    horizon: usize,
    axes: usize,
    pace_s: f64,
    chunk_size: u64,
    flush_interval_s: f64,
    compression: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let compression = match compression {
        "zstd" => LogCompression::Zstd,
        "none" => LogCompression::None,
        other => {
            return Err(PyValueError::new_err(format!(
                "compression must be \"zstd\" or \"none\", got {other:?}"
            )))
        }
    };
    if !(pace_s.is_finite() && pace_s >= 0.0) {
        return Err(PyValueError::new_err("pace_s must be finite and >= 0"));
    }
    if !(flush_interval_s.is_finite() && flush_interval_s > 0.0) {
        return Err(PyValueError::new_err("flush_interval_s must be finite and > 0"));
    }
    if axes == 0 || axes > 2 {
        return Err(PyValueError::new_err(format!("axes must be 1 or 2, got {axes}")));
    }
    let names = ["x", "y"];
    let config = LoggerConfig {
        horizon,
        axis_names: names[..axes.min(2)].iter().map(|s| s.to_string()).collect(),
        chunk_size,
        flush_interval: Duration::from_secs_f64(flush_interval_s),
        compression,
        metadata: BTreeMap::from([("source".to_owned(), "write_synthetic_log".to_owned())]),
        ..LoggerConfig::default()
    };
    let summary = py
        .detach(|| {
            let mut logger = log::McapLogger::create(&path, config)?;
            for k in 0..samples {
                // Wait for a free slot rather than drop: this writer is not real-time.
                while !logger.record_with(|s| synthetic(k, s)) {
                    std::thread::sleep(Duration::from_micros(200));
                }
                if pace_s > 0.0 {
                    std::thread::sleep(Duration::from_secs_f64(pace_s));
                }
            }
            logger.finish()
        })
        .map_err(log_err)?;
    let out = PyDict::new(py);
    out.set_item("path", summary.path)?;
    out.set_item("recorded", summary.recorded)?;
    out.set_item("written", summary.written)?;
    out.set_item("messages", summary.messages)?;
    out.set_item("bytes", summary.bytes)?;
    Ok(out)
}

/// Tick k: t = 0.01 k; axis a (sign s = +1 for x, -1 for y): x = s k / 1000,
/// predicted_cop[i] = t + s i / 1000, iterations = k, status "Solved", a_ext = s.
fn synthetic(k: u64, s: &mut log::LogSample) {
    let t = k as f64 * 0.01;
    s.t = t;
    for (a, axis) in s.axes.iter_mut().enumerate() {
        let sign = if a == 0 { 1.0 } else { -1.0 };
        axis.x = sign * k as f64 / 1000.0;
        axis.xd = sign * 0.5;
        axis.xdd = 0.0;
        axis.p = axis.x;
        axis.cp = axis.x + 0.1;
        axis.pref = axis.x;
        axis.cp_ref = axis.x;
        axis.pmin = axis.x - 0.12;
        axis.pmax = axis.x + 0.12;
        axis.u0 = sign;
        axis.cop_rate_cmd = sign;
        axis.cop_rate_applied = sign;
        axis.next_cop = axis.x;
        for (i, v) in axis.predicted_cop.iter_mut().enumerate() {
            *v = t + sign * i as f64 / 1000.0;
        }
        axis.status = "Solved";
        axis.source = "Qp";
        axis.iterations = k as u32;
        axis.solve_time_us = 1.0;
        axis.primal_residual = 0.0;
        axis.a_ext = sign;
    }
}

/// Adds the log functions to the module (one line in `lib.rs`).
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_log, m)?)?;
    m.add_function(wrap_pyfunction!(log_truncated, m)?)?;
    m.add_function(wrap_pyfunction!(write_synthetic_log, m)?)?;
    Ok(())
}
