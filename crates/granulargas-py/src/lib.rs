//! `granulargas._core`: thin PyO3 wrappers around granulargas-core. Numpy in, numpy out;
//! every core error becomes a Python `ValueError` (invalid input) or `RuntimeError`.

use granulargas_core::observables::Observation;
use granulargas_core::restitution::{self, End, LawTable, Method, Model, Outside, Table};
use granulargas_core::rules::Restitution;
use granulargas_core::Error;
use numpy::{IntoPyArray, PyArrayDyn, PyReadonlyArray2, PyReadonlyArrayDyn};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;

mod dsmc;
mod edmd;
mod law;

pub(crate) use law::{model_dict, Law};

pub(crate) fn to_py(e: Error) -> PyErr {
    match e {
        Error::InvalidParameter { .. }
        | Error::OutOfRange { .. }
        | Error::InvalidLaw(_)
        | Error::Checkpoint(_) => PyValueError::new_err(e.to_string()),
        Error::NoConvergence(_) | Error::Collapse(_) => PyRuntimeError::new_err(e.to_string()),
        Error::Io(_) => pyo3::exceptions::PyOSError::new_err(e.to_string()),
        Error::OutOfMemory(_) => pyo3::exceptions::PyMemoryError::new_err(e.to_string()),
    }
}

pub(crate) fn parse_end(end: &str) -> PyResult<End> {
    match end {
        "force" => Ok(End::Force),
        "overlap" => Ok(End::Overlap),
        _ => Err(PyValueError::new_err(format!(
            "end = {end:?} is not allowed; allowed: 'force', 'overlap'"
        ))),
    }
}

pub(crate) fn parse_method(method: &str) -> PyResult<Method> {
    match method {
        "series" => Ok(Method::Series),
        "pade" => Ok(Method::Pade),
        "exact" => Ok(Method::Exact),
        _ => Err(PyValueError::new_err(format!(
            "method = {method:?} is not allowed; allowed: 'series', 'pade', 'exact'"
        ))),
    }
}

/// Apply a fallible scalar function elementwise, keeping the shape.
pub(crate) fn map_array<'py>(
    py: Python<'py>,
    x: PyReadonlyArrayDyn<'py, f64>,
    f: impl Fn(f64) -> granulargas_core::Result<f64>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let x = x.as_array();
    let mut out = x.to_owned();
    for v in out.iter_mut() {
        *v = f(*v).map_err(to_py)?;
    }
    Ok(out.into_pyarray(py))
}

/// C1 of the paper, from its closed form.
#[pyfunction]
fn c1() -> f64 {
    restitution::c1()
}

/// C2 = (3/5) C1².
#[pyfunction]
fn c2() -> f64 {
    restitution::c2()
}

/// ε(β) elementwise. method: 'series' | 'pade' | 'exact' (integrator) | 'table' (fast
/// interpolant of the exact ε, integrator beyond its range).
#[pyfunction]
#[pyo3(signature = (beta, method = "exact", end = "force"))]
fn epsilon<'py>(
    py: Python<'py>,
    beta: PyReadonlyArrayDyn<'py, f64>,
    method: &str,
    end: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let end = parse_end(end)?;
    match method {
        "exact" => map_array(py, beta, |b| {
            restitution::integrate(b, end).map(|c| c.epsilon)
        }),
        "table" => map_array(py, beta, |b| restitution::exact_fast(b, end)),
        other => {
            let m = parse_method(other)?;
            map_array(py, beta, |b| restitution::epsilon(b, m, end))
        }
    }
}

/// One integrated collision: dict with epsilon, duration, max_compression,
/// final_compression, dissipated_energy, steps (dimensionless units of the core).
#[pyfunction]
#[pyo3(signature = (beta, end = "force"))]
fn collision<'py>(py: Python<'py>, beta: f64, end: &str) -> PyResult<Bound<'py, PyDict>> {
    let c = restitution::integrate(beta, parse_end(end)?).map_err(to_py)?;
    let d = PyDict::new(py);
    d.set_item("epsilon", c.epsilon)?;
    d.set_item("duration", c.duration)?;
    d.set_item("max_compression", c.max_compression)?;
    d.set_item("final_compression", c.final_compression)?;
    d.set_item("dissipated_energy", c.dissipated_energy)?;
    d.set_item("steps", c.steps)?;
    Ok(d)
}

/// ε_overlap(β) continued analytically to −1/2 <= β < 0 (for the Taylor coefficients).
#[pyfunction]
fn epsilon_continued<'py>(
    py: Python<'py>,
    beta: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map_array(py, beta, |b| {
        restitution::integrate_continued(b).map(|c| c.epsilon)
    })
}

/// Largest β accepted by every method.
#[pyfunction]
fn beta_limit() -> f64 {
    restitution::BETA_LIMIT
}

/// Largest β of the decreasing branch of the series, 5/(6 C1).
#[pyfunction]
fn series_beta_max() -> f64 {
    restitution::series_beta_max()
}

/// Error bound and β range of the shared fast table of `end`.
#[pyfunction]
#[pyo3(signature = (end = "force"))]
fn table_info<'py>(py: Python<'py>, end: &str) -> PyResult<Bound<'py, PyDict>> {
    let t = Table::shared(parse_end(end)?);
    let d = PyDict::new(py);
    d.set_item("error_bound", t.error_bound())?;
    d.set_item("beta_max", t.beta_max())?;
    d.set_item("panels", restitution::table::PANELS)?;
    d.set_item("degree", restitution::table::DEGREE)?;
    Ok(d)
}

/// ε(v_imp) of a restitution law (a `Law`), elementwise (as `law.epsilon(v_imp)`).
#[pyfunction]
fn model_epsilon<'py>(
    py: Python<'py>,
    law: PyRef<'py, Law>,
    v_imp: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map_array(py, v_imp, |v| law.model.epsilon(v))
}

/// Run `slice(deadline)` without the GIL until it returns true (the target was reached) or
/// `max_seconds` of wall time have passed; between slices of at most 0.2 s, Python gets the
/// chance to raise KeyboardInterrupt. `slice` must return by `deadline` (or shortly after).
/// A mixture as both engines take it, from the bindings' arguments: the particles' species
/// (uint8), the [`Mixture`](granulargas_core::dsmc::Mixture) of the species' masses,
/// diameters, fractions and one law per unordered pair, and the first pair's law (the
/// config's `model`).
pub(crate) fn mixture_parts(
    species: numpy::PyReadonlyArray1<'_, u8>,
    masses: Vec<f64>,
    diameters: Vec<f64>,
    fractions: Vec<f64>,
    laws: Vec<PyRef<'_, Law>>,
) -> PyResult<(Vec<u8>, granulargas_core::dsmc::Mixture, Model)> {
    let species: Vec<u8> = species.as_array().iter().copied().collect();
    let laws: Vec<Model> = laws.iter().map(|l| l.model.clone()).collect();
    let Some(first) = laws.first().cloned() else {
        return Err(PyValueError::new_err("laws: one law per pair, none given"));
    };
    let mix = granulargas_core::dsmc::Mixture {
        masses,
        diameters,
        fractions,
        laws,
    };
    Ok((species, mix, first))
}

pub(crate) fn advance_in_slices(
    py: Python<'_>,
    max_seconds: f64,
    mut slice: impl FnMut(std::time::Instant) -> granulargas_core::Result<bool> + Send,
) -> PyResult<bool> {
    use std::time::{Duration, Instant};
    if max_seconds.is_nan() {
        return Err(PyValueError::new_err(
            "max_seconds must be a number >= 0, got nan",
        ));
    }
    let start = Instant::now();
    let end = start + Duration::from_secs_f64(max_seconds.clamp(0.0, 1e9));
    loop {
        let deadline = end.min(Instant::now() + Duration::from_millis(200));
        let reached = py.detach(|| slice(deadline)).map_err(to_py)?;
        py.check_signals()?;
        if reached {
            return Ok(true);
        }
        if Instant::now() >= end {
            return Ok(false);
        }
    }
}

/// The rows of an (n, 3) array `a` (the parameter `name`), or None.
pub(crate) fn rows(
    name: &str,
    a: Option<PyReadonlyArray2<'_, f64>>,
) -> PyResult<Option<Vec<[f64; 3]>>> {
    let Some(a) = a else { return Ok(None) };
    let a = a.as_array();
    if a.ncols() != 3 {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (n, 3), got {:?}",
            a.shape()
        )));
    }
    Ok(Some(
        a.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect(),
    ))
}

/// What only one engine observes, as items of its observations' dicts.
pub(crate) trait EngineItems {
    /// Set the items of these observables in `d`.
    fn set_items(&self, d: &Bound<'_, PyDict>) -> PyResult<()>;
}

/// An observation as the dict the Python layer reads: one item per field, named as the
/// field, the engine's own ([`EngineItems`]) last; the histogram as a numpy array.
pub(crate) fn observation_dict<'py, E: EngineItems>(
    py: Python<'py>,
    o: Observation<E>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", o.t)?;
    d.set_item("u", o.u)?;
    d.set_item("c_moments", o.c_moments.to_vec())?;
    d.set_item("msd", o.msd)?;
    d.set_item("momentum", o.momentum.to_vec())?;
    d.set_item("histogram", o.histogram.into_pyarray(py))?;
    d.set_item("overflow", o.overflow)?;
    d.set_item("collisions", o.collisions)?;
    d.set_item("epsilon_sum", o.epsilon_sum)?;
    d.set_item("energy_lost", o.energy_lost)?;
    d.set_item("energy", o.energy)?;
    o.engine.set_items(&d)?;
    Ok(d)
}

/// Benchmark: evaluate ε at `n` β values spread over [0, beta_max] with the fast table
/// (`what = 'table'`) or the integrator (`what = 'integrator'`), or a viscoelastic model
/// (δ = 0.1, exact) at `n` impact velocities spread over [0, 10] (`what = 'model'`), or the
/// engines' per-collision evaluator at w = v² for those velocities: of that model (its ε(v²)
/// table, `what = 'collision_viscoelastic'`) or of a table law sampled from it
/// (`what = 'collision_table'`; both tables built before the timing). Returns (evaluations,
/// seconds, checksum); the checksum keeps the work from being optimised away.
#[pyfunction]
#[pyo3(signature = (what, n, end = "force", beta_max = 1.0))]
fn bench_restitution(
    what: &str,
    n: usize,
    end: &str,
    beta_max: f64,
) -> PyResult<(usize, f64, f64)> {
    let end = parse_end(end)?;
    if !(beta_max.is_finite() && beta_max > 0.0 && beta_max <= restitution::table::BETA_MAX) {
        return Err(PyValueError::new_err(format!(
            "beta_max = {beta_max} is out of range; allowed: (0, {}]",
            restitution::table::BETA_MAX
        )));
    }
    let table = Table::shared(end);
    let step = beta_max / n.max(1) as f64;
    let start = std::time::Instant::now();
    let mut sum = 0.0;
    match what {
        "table" => {
            for i in 0..n {
                sum += table.eval(std::hint::black_box(i as f64 * step));
            }
        }
        "model" => {
            // What an engine pays per collision: v_imp^{1/5}, validation and the table.
            let model = Model::viscoelastic(0.1, Method::Exact, end).map_err(to_py)?;
            let v_step = 10.0 / n.max(1) as f64;
            for i in 0..n {
                sum += model
                    .epsilon(std::hint::black_box(i as f64 * v_step))
                    .map_err(to_py)?;
            }
        }
        "integrator" => {
            for i in 0..n {
                sum += restitution::integrate(i as f64 * step, end)
                    .map_err(to_py)?
                    .epsilon;
            }
        }
        "collision_viscoelastic" | "collision_table" => {
            let model = Model::viscoelastic(0.1, Method::Exact, end).map_err(to_py)?;
            let ev = if what == "collision_table" {
                let table = LawTable::build(
                    &mut |v: &[f64]| v.iter().map(|&x| model.epsilon(x)).collect(),
                    &[],
                    restitution::law_table::DEFAULT_V_MIN,
                    restitution::law_table::DEFAULT_V_MAX,
                    Outside::Hold,
                )
                .map_err(to_py)?;
                Restitution::new(&Model::Table(Arc::new(table)), 1.0)
            } else {
                Restitution::new(&model, 1.0)
            };
            let v_step = 10.0 / n.max(1) as f64;
            let start = std::time::Instant::now();
            for i in 0..n {
                let v = std::hint::black_box(i as f64 * v_step);
                sum += ev.epsilon_sq(v * v).map_err(to_py)?;
            }
            return Ok((n, start.elapsed().as_secs_f64(), sum));
        }
        _ => {
            return Err(PyValueError::new_err(format!(
                "what = {what:?} is not allowed; allowed: 'table', 'model', 'integrator', \
                 'collision_viscoelastic', 'collision_table'"
            )))
        }
    }
    Ok((n, start.elapsed().as_secs_f64(), sum))
}

/// The compiled core of granulargas.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(c1, m)?)?;
    m.add_function(wrap_pyfunction!(c2, m)?)?;
    m.add_function(wrap_pyfunction!(epsilon, m)?)?;
    m.add_function(wrap_pyfunction!(collision, m)?)?;
    m.add_function(wrap_pyfunction!(table_info, m)?)?;
    m.add_function(wrap_pyfunction!(epsilon_continued, m)?)?;
    m.add_function(wrap_pyfunction!(beta_limit, m)?)?;
    m.add_function(wrap_pyfunction!(series_beta_max, m)?)?;
    m.add_function(wrap_pyfunction!(model_epsilon, m)?)?;
    m.add_function(wrap_pyfunction!(bench_restitution, m)?)?;
    m.add_class::<Law>()?;
    m.add_class::<dsmc::Dsmc>()?;
    m.add_class::<edmd::Edmd>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // the git revision the extension was compiled from (build.rs): the provenance of results
    // computed with an installed wheel
    m.add("BUILD_GIT_REVISION", env!("GRANULARGAS_BUILD_GIT_REVISION"))?;
    Ok(())
}
