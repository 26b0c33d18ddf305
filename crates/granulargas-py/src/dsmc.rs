//! `granulargas._core.Dsmc`: a thin wrapper of `granulargas_core::dsmc::Dsmc`. The Python
//! layer (`granulargas.engines.dsmc`) validates and documents; this only converts.

use crate::{
    advance_in_slices, mixture_parts, model_dict, observation_dict, rows, to_py, EngineItems, Law,
};
use granulargas_core::dsmc::{self, Config, Mixture};
use granulargas_core::forcing::Drive;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::path::PathBuf;
use std::time::Instant;

/// A DSMC run (see `granulargas.engines.dsmc.Simulation` for the documented interface).
#[pyclass(module = "granulargas._core")]
pub struct Dsmc {
    inner: dsmc::Dsmc,
    pool: Option<rayon::ThreadPool>,
}

fn make_pool(threads: usize) -> PyResult<Option<rayon::ThreadPool>> {
    if threads == 0 {
        return Ok(None);
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map(Some)
        .map_err(|e| PyValueError::new_err(format!("cannot start {threads} threads: {e}")))
}

impl Dsmc {
    fn run<T: Send>(&mut self, f: impl FnOnce(&mut dsmc::Dsmc) -> T + Send) -> T {
        match &self.pool {
            Some(p) => p.install(|| f(&mut self.inner)),
            None => f(&mut self.inner),
        }
    }
}

#[pymethods]
impl Dsmc {
    /// New run of restitution law `law`: a Maxwellian at T0 (or `velocities`, shape (n, 3),
    /// normalised to zero momentum and T0 when `normalise`), driven by the friction γ and
    /// the noise ξ0² (both 0: free cooling).
    #[new]
    #[pyo3(signature = (n, law, seed, collisions_per_step, block_size, threads = 0,
                        velocities = None, normalise = true, friction = 0.0, noise = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        n: usize,
        law: PyRef<'_, Law>,
        seed: u64,
        collisions_per_step: f64,
        block_size: usize,
        threads: usize,
        velocities: Option<PyReadonlyArray2<'_, f64>>,
        normalise: bool,
        friction: f64,
        noise: f64,
    ) -> PyResult<Dsmc> {
        let model = law.model.clone();
        let cfg = Config {
            n,
            model,
            seed,
            collisions_per_step,
            block_size,
            drive: Drive { friction, noise },
            mixture: None,
        };
        let pool = make_pool(threads)?;
        let vel = rows("velocities", velocities)?;
        let build = || match &vel {
            None => dsmc::Dsmc::new(cfg),
            Some(v) => dsmc::Dsmc::from_velocities(cfg, v, normalise),
        };
        let inner = py
            .detach(|| match &pool {
                Some(p) => p.install(build),
                None => build(),
            })
            .map_err(to_py)?;
        Ok(Dsmc { inner, pool })
    }

    /// New run of a mixture: particle p of species `species[p]` (uint8), the species'
    /// `masses` (in the mean mass), `diameters` and `fractions`, and `laws`, one per
    /// unordered pair (0, 0), (0, 1), …, (1, 1), …; a Maxwellian of each species at T0.
    #[staticmethod]
    #[pyo3(signature = (species, masses, diameters, fractions, laws, seed,
                        collisions_per_step, block_size, threads = 0))]
    #[allow(clippy::too_many_arguments)]
    fn mixture(
        py: Python<'_>,
        species: PyReadonlyArray1<'_, u8>,
        masses: Vec<f64>,
        diameters: Vec<f64>,
        fractions: Vec<f64>,
        laws: Vec<PyRef<'_, Law>>,
        seed: u64,
        collisions_per_step: f64,
        block_size: usize,
        threads: usize,
    ) -> PyResult<Dsmc> {
        let (species, mix, first) = mixture_parts(species, masses, diameters, fractions, laws)?;
        let mut cfg = Config::new(species.len(), first, seed);
        cfg.collisions_per_step = collisions_per_step;
        cfg.block_size = block_size;
        cfg.mixture = Some(mix);
        let pool = make_pool(threads)?;
        let build = || dsmc::Dsmc::with_species(cfg, species);
        let inner = py
            .detach(|| match &pool {
                Some(p) => p.install(build),
                None => build(),
            })
            .map_err(to_py)?;
        Ok(Dsmc { inner, pool })
    }

    /// The species of each particle (uint8, shape (n,)), or None for one species.
    fn species<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<u8>>> {
        self.inner.species().map(|s| s.to_vec().into_pyarray(py))
    }

    /// The per-species observables (None for one species): a dict of `counts`, `u`
    /// (T_i/T0), `c_moments` (shape (S, 4)), `histograms` (shape (S, bins)), `overflow` and
    /// `pair_collisions` (one per unordered pair).
    fn observe_species<'py>(
        &mut self,
        py: Python<'py>,
        bins: usize,
        c_max: f64,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let o = py
            .detach(|| self.run(|d| d.observe_species(bins, c_max)))
            .map_err(to_py)?;
        o.map(|o| species_dict(py, o, bins)).transpose()
    }

    /// Heap bytes per particle while a gas is built (the most a run holds at once).
    #[staticmethod]
    fn peak_bytes_per_particle() -> f64 {
        dsmc::Dsmc::peak_bytes_per_particle()
    }

    /// Advance towards time `t`, returning after at most `max_seconds` of wall time (at a
    /// step boundary); returns whether `t` was reached. Interruptible (Ctrl-C) between steps.
    fn advance(&mut self, py: Python<'_>, t: f64, max_seconds: f64) -> PyResult<bool> {
        advance_in_slices(py, max_seconds, |deadline| {
            self.run(|d| -> granulargas_core::Result<bool> {
                loop {
                    if d.advance(t, 1)? && d.time() >= t {
                        return Ok(true);
                    }
                    if Instant::now() > deadline {
                        return Ok(false);
                    }
                }
            })
        })
    }

    /// The observables now, as a dict (see `granulargas.engines.dsmc.Simulation.observe`).
    fn observe<'py>(
        &mut self,
        py: Python<'py>,
        bins: usize,
        c_max: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let o = py
            .detach(|| self.run(|d| d.observe(bins, c_max)))
            .map_err(to_py)?;
        observation_dict(py, o)
    }

    /// Write a checkpoint atomically, with `extra` bytes stored verbatim.
    fn save(&mut self, py: Python<'_>, path: PathBuf, extra: &[u8]) -> PyResult<()> {
        let extra = extra.to_vec();
        py.detach(|| self.inner.save(&path, &extra)).map_err(to_py)
    }

    /// Load a checkpoint: (Dsmc, extra bytes).
    #[staticmethod]
    #[pyo3(signature = (path, threads = 0))]
    fn load<'py>(
        py: Python<'py>,
        path: PathBuf,
        threads: usize,
    ) -> PyResult<(Dsmc, Bound<'py, PyBytes>)> {
        let (inner, extra) = py.detach(|| dsmc::Dsmc::load(&path)).map_err(to_py)?;
        let pool = make_pool(threads)?;
        Ok((Dsmc { inner, pool }, PyBytes::new(py, &extra)))
    }

    /// Velocities in (T0/m)^{1/2}, shape (n, 3).
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let s = self.inner.velocity_scale();
        let p = self.inner.particles();
        Array2::from_shape_fn((p.len(), 3), |(i, k)| s * p[i].v[k]).into_pyarray(py)
    }

    /// Displacements since t = 0 in (T0/m)^{1/2} τ_c(0), shape (n, 3).
    fn displacements<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.inner.particles();
        Array2::from_shape_fn((p.len(), 3), |(i, k)| p[i].r[k]).into_pyarray(py)
    }

    /// The parameters: dict with n, seed, collisions_per_step, block_size, model, friction,
    /// noise.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.config();
        let d = PyDict::new(py);
        d.set_item("n", c.n)?;
        d.set_item("seed", c.seed)?;
        d.set_item("collisions_per_step", c.collisions_per_step)?;
        d.set_item("block_size", c.block_size)?;
        d.set_item("model", model_dict(py, &c.model)?)?;
        d.set_item("friction", c.drive.friction)?;
        d.set_item("noise", c.drive.noise)?;
        d.set_item("mixture", mixture_dict(py, c.mixture.as_ref())?)?;
        Ok(d)
    }

    /// The run's restitution law (for a table: the one stored in its checkpoints).
    fn law(&self) -> Law {
        Law {
            model: self.inner.config().model.clone(),
        }
    }

    /// Time, τ_c(0).
    #[getter]
    fn t(&self) -> f64 {
        self.inner.time()
    }
    /// Steps taken.
    #[getter]
    fn steps(&self) -> u64 {
        self.inner.steps()
    }
    /// Accepted collisions.
    #[getter]
    fn collisions(&self) -> u64 {
        self.inner.collisions()
    }
    /// Candidate pairs.
    #[getter]
    fn candidates(&self) -> u64 {
        self.inner.candidates()
    }
    /// u = T/T0.
    #[getter]
    fn u(&self) -> f64 {
        self.inner.u()
    }
    /// Heap bytes per particle.
    #[getter]
    fn bytes_per_particle(&self) -> f64 {
        self.inner.bytes_per_particle()
    }
    /// The length of the next step at the current temperature, τ_c(0).
    fn step_length(&self) -> f64 {
        self.inner.step_length()
    }
    /// Identity of the state: a CRC-32 of the particle data (for bit-identity tests).
    fn state_digest(&self) -> u32 {
        self.inner.state_digest()
    }
}

impl EngineItems for dsmc::Extras {
    fn set_items(&self, d: &Bound<'_, PyDict>) -> PyResult<()> {
        d.set_item("candidates", self.candidates)
    }
}

/// The per-species observables as a dict of `counts`, `u` (T_i/T0), `c_moments` (shape
/// (S, 4)), `histograms` (shape (S, bins)), `overflow` and `pair_collisions` (one per
/// unordered pair).
pub(crate) fn species_dict<'py>(
    py: Python<'py>,
    o: dsmc::SpeciesObservation,
    bins: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let ns = o.counts.len();
    d.set_item("counts", o.counts.into_pyarray(py))?;
    d.set_item("u", o.u.into_pyarray(py))?;
    let cm = Array2::from_shape_fn((ns, 4), |(i, k)| o.c_moments[i][k]);
    d.set_item("c_moments", cm.into_pyarray(py))?;
    let h = Array2::from_shape_fn((ns, bins), |(i, k)| o.histograms[i][k]);
    d.set_item("histograms", h.into_pyarray(py))?;
    d.set_item("overflow", o.overflow.into_pyarray(py))?;
    d.set_item("pair_collisions", o.pair_collisions.into_pyarray(py))?;
    Ok(d)
}

/// A mixture as a dict of `masses`, `diameters`, `fractions` and `laws` (None: no mixture).
pub(crate) fn mixture_dict<'py>(
    py: Python<'py>,
    m: Option<&Mixture>,
) -> PyResult<Bound<'py, PyAny>> {
    let Some(m) = m else {
        return Ok(py.None().into_bound(py));
    };
    let md = PyDict::new(py);
    md.set_item("masses", m.masses.clone())?;
    md.set_item("diameters", m.diameters.clone())?;
    md.set_item("fractions", m.fractions.clone())?;
    let laws: PyResult<Vec<_>> = m.laws.iter().map(|l| model_dict(py, l)).collect();
    md.set_item("laws", laws?)?;
    Ok(md.into_any())
}
