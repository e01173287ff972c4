//! `poise.analyze`: the numerical study of DESIGN §4, one dict per cell.

use poise_mpc_core as core;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert;
use crate::error::ResultExt;
use crate::model::{params_or_default, PyParams};

/// The numerical study (paper Table II): CN and EV of every formulation and output.
///
/// Args:
///     horizons: prediction horizons in seconds.
///     params: model parameters (dt, zc, q, r are used; n is ignored).
///
/// Returns:
///     One dict per (row, horizon), rows in the order A-CP, B-CP, C-CP, C-COP, D'-CP,
///     D'-COP, D-CP, D-COP, E-CP, E-COP, with keys formulation, output, horizon_s, n,
///     cn, ev, past_inv_eps and bt_last_row (ndarray). Values past 1/eps are reported
///     as computed and flagged by past_inv_eps.
#[pyfunction]
#[pyo3(signature = (horizons = core::DEFAULT_HORIZONS.to_vec(), params = None))]
pub fn analyze<'py>(
    py: Python<'py>,
    horizons: Vec<f64>,
    params: Option<PyParams>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let p = params_or_default(params);
    let cells = py.detach(|| core::analyze(&p, &horizons)).py()?;
    cells
        .iter()
        .map(|c| {
            let d = convert::record(py, "Analysis")?;
            d.set_item("formulation", c.formulation.label())?;
            d.set_item("output", c.output.label())?;
            d.set_item("horizon_s", c.horizon_s)?;
            d.set_item("n", c.n)?;
            d.set_item("cn", c.cn)?;
            d.set_item("ev", c.ev)?;
            d.set_item("past_inv_eps", c.past_inv_eps)?;
            d.set_item("bt_last_row", convert::vector(py, &c.bt_last_row))?;
            Ok(d)
        })
        .collect()
}
