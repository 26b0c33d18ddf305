//! `granulargas._core.Law`: a restitution law as the engines take it (a core `Model`),
//! immutable. Built by `Law.constant`, `Law.viscoelastic` or `Law.table` (any law from a
//! vectorised Python function, called once at build time: the engines never call Python per
//! collision).

use crate::{map_array, parse_end, parse_method, to_py};
use granulargas_core::checkpoint::{Reader, Writer};
use granulargas_core::restitution::law_table::{DEFAULT_V_MAX, DEFAULT_V_MIN};
use granulargas_core::restitution::{self, series_beta_max, End, LawTable, Method, Model, Outside};
use granulargas_core::Error;
use numpy::{PyArray1, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};
use std::sync::Arc;

/// A restitution law ε(v_imp) in reduced units (velocities in (T0/m)^{1/2}), as the engines
/// take it. Immutable; equal laws compare equal (a table by its coefficients, bit for bit).
#[pyclass(module = "granulargas._core", name = "Law", frozen, eq)]
#[derive(Clone, Debug, PartialEq)]
pub struct Law {
    pub(crate) model: Model,
}

fn parse_outside(outside: &str) -> PyResult<Outside> {
    match outside {
        "hold" => Ok(Outside::Hold),
        "refuse" => Ok(Outside::Refuse),
        _ => Err(PyValueError::new_err(format!(
            "outside = {outside:?} is not allowed; allowed: 'hold', 'refuse'"
        ))),
    }
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::Series => "series",
        Method::Pade => "pade",
        Method::Exact => "exact",
    }
}

fn end_name(e: End) -> &'static str {
    match e {
        End::Force => "force",
        End::Overlap => "overlap",
    }
}

/// The values of `epsilon_fn` at `speeds`, as a core result: a Python error is kept in
/// `failure` (the cause of the ValueError raised later) and reported by name.
fn call_law(
    py: Python<'_>,
    epsilon_fn: &Bound<'_, PyAny>,
    speeds: &[f64],
    failure: &mut Option<PyErr>,
) -> granulargas_core::Result<Vec<f64>> {
    let mut keep = |e: PyErr, what: String| {
        let msg = format!("epsilon_fn {what}: {e}");
        *failure = Some(e);
        Error::InvalidLaw(msg)
    };
    let v = PyArray1::from_slice(py, speeds);
    let out = epsilon_fn
        .call1((v,))
        .map_err(|e| keep(e, "raised".into()))?;
    let np = py
        .import("numpy")
        .map_err(|e| keep(e, "could not be read (numpy)".into()))?;
    let kwargs = PyDict::new(py);
    kwargs
        .set_item("dtype", "float64")
        .map_err(|e| keep(e, "could not be read".into()))?;
    let arr = np
        .call_method("asarray", (out,), Some(&kwargs))
        .map_err(|e| keep(e, "returned something that is no array of floats".into()))?;
    let arr: PyReadonlyArrayDyn<'_, f64> = arr
        .extract()
        .map_err(|e: PyErr| keep(e, "returned something that is no array of floats".into()))?;
    if arr.shape() != [speeds.len()] {
        let dims: Vec<String> = arr.shape().iter().map(|d| d.to_string()).collect();
        let shape = match dims.len() {
            1 => format!("({},)", dims[0]),
            _ => format!("({})", dims.join(", ")),
        };
        return Err(Error::InvalidLaw(format!(
            "epsilon_fn returned an array of shape {shape} for an array of {} speeds; it must \
             return one epsilon per speed (shape ({},))",
            speeds.len(),
            speeds.len()
        )));
    }
    Ok(arr.as_array().iter().copied().collect())
}

#[pymethods]
impl Law {
    /// A constant restitution coefficient `epsilon` in (0, 1].
    #[staticmethod]
    fn constant(epsilon: f64) -> PyResult<Law> {
        Ok(Law {
            model: Model::constant(epsilon).map_err(to_py)?,
        })
    }

    /// Viscoelastic spheres: ε = ε(β), β = `delta` v^{1/5} (`delta` >= 0); `method` 'series',
    /// 'pade' or 'exact' (the fast table of the exact ε), `end` 'force' or 'overlap'.
    #[staticmethod]
    #[pyo3(signature = (delta, method = "exact", end = "force"))]
    fn viscoelastic(delta: f64, method: &str, end: &str) -> PyResult<Law> {
        let model = Model::viscoelastic(delta, parse_method(method)?, parse_end(end)?);
        Ok(Law {
            model: model.map_err(to_py)?,
        })
    }

    /// Any law ε(v) with 0 < ε <= 1, tabulated in w = v² (see the core's `LawTable`).
    ///
    /// `epsilon_fn` takes a 1-D float64 array of speeds (reduced units) and returns ε at
    /// each, an array of the same shape; it is called once, here, with all the speeds the
    /// table needs (about 16 000 for the default range). `breakpoints`: the speeds where the
    /// law is not smooth (strictly increasing, > 0), where pieces end. `v_min`, `v_max`: the
    /// range tabulated (default 2^-30 … 2^10); below v_min the table holds ε(v_min).
    /// `outside`: above v_max, 'hold' (ε(v_max)) or 'refuse' (an error naming v_imp).
    /// Raises ValueError if `epsilon_fn` raises, returns another shape, NaN or values outside
    /// (0, 1] (naming the speed and the value), or for bad breakpoints or ranges.
    #[staticmethod]
    #[pyo3(signature = (epsilon_fn, breakpoints = Vec::new(), v_min = DEFAULT_V_MIN,
                        v_max = DEFAULT_V_MAX, outside = "hold"))]
    fn table(
        py: Python<'_>,
        epsilon_fn: &Bound<'_, PyAny>,
        breakpoints: Vec<f64>,
        v_min: f64,
        v_max: f64,
        outside: &str,
    ) -> PyResult<Law> {
        let outside = parse_outside(outside)?;
        if !epsilon_fn.is_callable() {
            return Err(PyValueError::new_err(format!(
                "epsilon_fn must be callable (a vectorised epsilon(v)), got {}",
                epsilon_fn.get_type().name()?
            )));
        }
        let mut failure = None;
        let built = LawTable::build(
            &mut |v: &[f64]| call_law(py, epsilon_fn, v, &mut failure),
            &breakpoints,
            v_min,
            v_max,
            outside,
        );
        match built {
            Ok(t) => Ok(Law {
                model: Model::Table(Arc::new(t)),
            }),
            Err(e) => {
                let err = PyValueError::new_err(e.to_string());
                err.set_cause(py, failure);
                Err(err)
            }
        }
    }

    /// 'constant', 'viscoelastic' or 'table'.
    #[getter]
    fn kind(&self) -> &'static str {
        match self.model {
            Model::Constant { .. } => "constant",
            Model::Viscoelastic { .. } => "viscoelastic",
            Model::Table(_) => "table",
        }
    }

    /// The table's error bound (measured at build time, not proven: the core's
    /// `LawTable::max_error`); 0.0 for the built-in laws, evaluated as themselves.
    #[getter]
    fn max_error(&self) -> f64 {
        match self.model {
            Model::Table(ref t) => t.max_error(),
            _ => 0.0,
        }
    }

    /// The impact speeds (reduced units) on which the law is itself: a table's
    /// (v_min, v_max), below which it holds ε(v_min) and above which it holds ε(v_max) or
    /// refuses (`outside`); for a
    /// constant law (0, inf); for a viscoelastic one (0, v) with v where β = δ v^{1/5}
    /// reaches its method's limit (inf for δ = 0).
    #[getter]
    fn v_range(&self) -> (f64, f64) {
        match self.model {
            Model::Table(ref t) => t.v_range(),
            Model::Constant { .. } => (0.0, f64::INFINITY),
            Model::Viscoelastic { delta, method, .. } => {
                let beta = if method == Method::Series {
                    series_beta_max()
                } else {
                    restitution::BETA_LIMIT
                };
                let v = if delta > 0.0 {
                    (beta / delta).powi(5)
                } else {
                    f64::INFINITY
                };
                (0.0, v)
            }
        }
    }

    /// A table's behaviour outside its range, 'hold' or 'refuse'; None for the built-in laws.
    #[getter]
    fn outside(&self) -> Option<&'static str> {
        match self.model {
            Model::Table(ref t) => Some(t.outside().name()),
            _ => None,
        }
    }

    /// Number of polynomial pieces of a table (0 for the built-in laws).
    #[getter]
    fn pieces(&self) -> usize {
        match self.model {
            Model::Table(ref t) => t.pieces(),
            _ => 0,
        }
    }

    /// A table's breakpoints inside its range (speeds); empty for the built-in laws.
    #[getter]
    fn breakpoints(&self) -> Vec<f64> {
        match self.model {
            Model::Table(ref t) => t.breakpoints().to_vec(),
            _ => Vec::new(),
        }
    }

    /// ε at impact speeds `v` (reduced units, >= 0; float64 array of any shape), as the
    /// engines evaluate it; ValueError where the law refuses a speed.
    fn epsilon<'py>(
        &self,
        py: Python<'py>,
        v: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        map_array(py, v, |x| self.model.epsilon(x))
    }

    /// The law's parameters as a dict: kind, and for a constant law param (ε), for a
    /// viscoelastic one param (δ), method, end, for a table max_error, pieces, v_min, v_max,
    /// outside.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        model_dict(py, &self.model)
    }

    fn __repr__(&self) -> String {
        match self.model {
            Model::Constant { epsilon } => format!("Law.constant({epsilon:?})"),
            Model::Viscoelastic { delta, method, end } => format!(
                "Law.viscoelastic({delta:?}, {:?}, {:?})",
                method_name(method),
                end_name(end)
            ),
            Model::Table(ref t) => format!(
                "<Law.table: {} pieces on v in [{:e}, {:e}], outside {:?}, max_error {:e}>",
                t.pieces(),
                t.v_range().0,
                t.v_range().1,
                t.outside().name(),
                t.max_error()
            ),
        }
    }

    /// Pickling: the law's bytes as a checkpoint stores them (a table whole, so that the
    /// unpickled law evaluates bit for bit as this one).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let mut w = Writer::new();
        w.model(&self.model);
        let bytes = PyBytes::new(py, &w.into_payload());
        let f = py.get_type::<Law>().getattr("_from_bytes")?;
        PyTuple::new(py, [f, PyTuple::new(py, [bytes])?.into_any()])
    }

    /// The law of [`Law::__reduce__`]'s bytes (checked as a checkpoint's law is).
    #[staticmethod]
    fn _from_bytes(data: &[u8]) -> PyResult<Law> {
        let mut r = Reader::from_payload(data.to_vec());
        let model = r.model().map_err(to_py)?;
        r.finish().map_err(to_py)?;
        model.validate().map_err(to_py)?;
        Ok(Law { model })
    }
}

/// A restitution [`Model`] as a dict (see [`Law::config`]).
pub(crate) fn model_dict<'py>(py: Python<'py>, m: &Model) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match *m {
        Model::Constant { epsilon } => {
            d.set_item("kind", "constant")?;
            d.set_item("param", epsilon)?;
        }
        Model::Viscoelastic { delta, method, end } => {
            d.set_item("kind", "viscoelastic")?;
            d.set_item("param", delta)?;
            d.set_item("method", method_name(method))?;
            d.set_item("end", end_name(end))?;
        }
        Model::Table(ref t) => {
            d.set_item("kind", "table")?;
            d.set_item("max_error", t.max_error())?;
            d.set_item("pieces", t.pieces())?;
            d.set_item("v_min", t.v_range().0)?;
            d.set_item("v_max", t.v_range().1)?;
            d.set_item("outside", t.outside().name())?;
        }
    }
    Ok(d)
}
