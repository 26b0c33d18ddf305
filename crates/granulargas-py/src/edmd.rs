//! `granulargas._core.Edmd`: a thin wrapper of `granulargas_core::edmd::Edmd`. The Python
//! layer (`granulargas.engines.edmd`) validates and documents; this only converts.

use crate::dsmc::{mixture_dict, species_dict};
use crate::{
    advance_in_slices, mixture_parts, model_dict, observation_dict, rows, to_py, EngineItems, Law,
};
use granulargas_core::edmd::{self, Config};
use granulargas_core::forcing::Drive;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::path::PathBuf;
use std::time::Instant;

/// An EDMD run (see `granulargas.engines.edmd.Simulation` for the documented interface).
#[pyclass(module = "granulargas._core")]
pub struct Edmd {
    inner: edmd::Edmd,
}

fn to_array<'py>(py: Python<'py>, v: &[[f64; 3]]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((v.len(), 3), |(i, k)| v[i][k]).into_pyarray(py)
}

#[pymethods]
impl Edmd {
    /// New run of restitution law `law`: an equilibrated hard-sphere fluid (or the given
    /// `positions` and `velocities`, shape (n, 3); velocities normalised to zero momentum and
    /// T0 when `normalise`), driven by the friction γ and the noise ξ0² (both 0: free
    /// cooling) in kicks `kick_interval` apart (0: chosen from the temperature).
    #[new]
    #[pyo3(signature = (n, packing_fraction, law, seed, tc, cell, equilibration,
                        positions = None, velocities = None, normalise = true,
                        friction = 0.0, noise = 0.0, kick_interval = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        n: usize,
        packing_fraction: f64,
        law: PyRef<'_, Law>,
        seed: u64,
        tc: f64,
        cell: f64,
        equilibration: f64,
        positions: Option<PyReadonlyArray2<'_, f64>>,
        velocities: Option<PyReadonlyArray2<'_, f64>>,
        normalise: bool,
        friction: f64,
        noise: f64,
        kick_interval: f64,
    ) -> PyResult<Edmd> {
        let cfg = Config {
            n,
            packing_fraction,
            model: law.model.clone(),
            seed,
            tc,
            cell,
            equilibration,
            drive: Drive { friction, noise },
            kick_interval,
            mixture: None,
        };
        let pos = rows("positions", positions)?;
        let vel = rows("velocities", velocities)?;
        let inner = py
            .detach(|| match (&pos, &vel) {
                (Some(p), Some(v)) => edmd::Edmd::from_state(cfg, p, v, normalise),
                _ => edmd::Edmd::new(cfg),
            })
            .map_err(to_py)?;
        Ok(Edmd { inner })
    }

    /// New run of a mixture: particle p of species `species[p]` (uint8), the species'
    /// `masses` (in the mean mass), `diameters` (any unit; the engine's length unit is the
    /// largest) and `fractions`, and `laws`, one per unordered pair (0, 0), (0, 1), …,
    /// (1, 1), …; the lattice melted, then a Maxwellian of each species at T0.
    #[staticmethod]
    #[pyo3(signature = (species, masses, diameters, fractions, laws, packing_fraction, seed,
                        tc, cell, equilibration))]
    #[allow(clippy::too_many_arguments)]
    fn mixture(
        py: Python<'_>,
        species: PyReadonlyArray1<'_, u8>,
        masses: Vec<f64>,
        diameters: Vec<f64>,
        fractions: Vec<f64>,
        laws: Vec<PyRef<'_, Law>>,
        packing_fraction: f64,
        seed: u64,
        tc: f64,
        cell: f64,
        equilibration: f64,
    ) -> PyResult<Edmd> {
        let (species, mix, first) = mixture_parts(species, masses, diameters, fractions, laws)?;
        let mut cfg = Config::new(species.len(), packing_fraction, first, seed);
        cfg.tc = tc;
        cfg.cell = cell;
        cfg.equilibration = equilibration;
        cfg.mixture = Some(mix);
        let inner = py
            .detach(|| edmd::Edmd::with_species(cfg, species))
            .map_err(to_py)?;
        Ok(Edmd { inner })
    }

    /// The species of each particle (uint8, shape (n,)), or None for one species.
    fn species<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<u8>>> {
        self.inner.species().map(|s| s.into_pyarray(py))
    }

    /// The per-species observables (None for one species): a dict of `counts`, `u`
    /// (T_i/T0), `c_moments` (shape (S, 4)), `histograms` (shape (S, bins)), `overflow` and
    /// `pair_collisions` (one per unordered pair).
    fn observe_species<'py>(
        &self,
        py: Python<'py>,
        bins: usize,
        c_max: f64,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let inner = &self.inner;
        let o = py
            .detach(|| inner.observe_species(bins, c_max))
            .map_err(to_py)?;
        o.map(|o| species_dict(py, o, bins)).transpose()
    }

    /// Heap bytes per particle while a gas of these parameters is built (an estimate).
    #[staticmethod]
    fn peak_bytes_per_particle(
        n: usize,
        packing_fraction: f64,
        tc: f64,
        cell: f64,
    ) -> PyResult<f64> {
        let elastic = granulargas_core::restitution::Model::Constant { epsilon: 1.0 };
        let mut cfg = Config::new(n, packing_fraction, elastic, 0);
        cfg.tc = tc;
        cfg.cell = cell;
        Ok(cfg.peak_bytes_per_particle())
    }

    /// Advance towards time `t`, returning after at most `max_seconds` of wall time; returns
    /// whether `t` was reached. Interruptible (Ctrl-C) every ~0.2 s.
    fn advance(&mut self, py: Python<'_>, t: f64, max_seconds: f64) -> PyResult<bool> {
        let inner = &mut self.inner;
        advance_in_slices(py, max_seconds, |deadline| loop {
            // ~20 000 events between looks at the clock (a few ms)
            if inner.advance(t, 20_000)? {
                return Ok(true);
            }
            if Instant::now() > deadline {
                return Ok(false);
            }
        })
    }

    /// The observables now, as a dict (see `granulargas.engines.edmd.Simulation.observe`).
    fn observe<'py>(
        &mut self,
        py: Python<'py>,
        bins: usize,
        c_max: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let inner = &self.inner;
        let o = py.detach(|| inner.observe(bins, c_max)).map_err(to_py)?;
        observation_dict(py, o)
    }

    /// The collective fields now (see `granulargas_core::edmd::structure`), as a dict of
    /// arrays: per shell `n2`, `vectors`, `s_k`, `e_longitudinal`, `e_transverse`; per grid
    /// `grids`, `density_variance`, `flow_fraction`, `occupied`.
    fn structure<'py>(
        &self,
        py: Python<'py>,
        n2_max: u32,
        grids: Vec<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let inner = &self.inner;
        let s = py
            .detach(|| inner.structure(n2_max, &grids))
            .map_err(to_py)?;
        let d = PyDict::new(py);
        d.set_item("n2", s.n2.into_pyarray(py))?;
        d.set_item("vectors", s.vectors.into_pyarray(py))?;
        d.set_item("s_k", s.s_k.into_pyarray(py))?;
        d.set_item("e_longitudinal", s.e_longitudinal.into_pyarray(py))?;
        d.set_item("e_transverse", s.e_transverse.into_pyarray(py))?;
        d.set_item("grids", s.grids.into_pyarray(py))?;
        d.set_item("density_variance", s.density_variance.into_pyarray(py))?;
        d.set_item("flow_fraction", s.flow_fraction.into_pyarray(py))?;
        d.set_item("occupied", s.occupied.into_pyarray(py))?;
        Ok(d)
    }

    /// Write a checkpoint atomically, with `extra` bytes stored verbatim.
    fn save(&self, py: Python<'_>, path: PathBuf, extra: &[u8]) -> PyResult<()> {
        let extra = extra.to_vec();
        let inner = &self.inner;
        py.detach(|| inner.save(&path, &extra)).map_err(to_py)
    }

    /// Load a checkpoint: (Edmd, extra bytes).
    #[staticmethod]
    fn load<'py>(py: Python<'py>, path: PathBuf) -> PyResult<(Edmd, Bound<'py, PyBytes>)> {
        let (inner, extra) = py.detach(|| edmd::Edmd::load(&path)).map_err(to_py)?;
        Ok((Edmd { inner }, PyBytes::new(py, &extra)))
    }

    /// Positions at the current time, σ, in [0, L), shape (n, 3).
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_array(py, &self.inner.positions())
    }

    /// Periodic images crossed since t = 0, shape (n, 3), int32.
    fn images<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i32>> {
        let im = self.inner.images();
        Array2::from_shape_fn((im.len(), 3), |(i, k)| im[i][k]).into_pyarray(py)
    }

    /// Velocities in (T0/m)^{1/2}, shape (n, 3).
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_array(py, &self.inner.velocities())
    }

    /// The smallest centre distance of any pair now, σ.
    fn min_distance(&self) -> f64 {
        self.inner.min_distance()
    }

    /// The parameters: dict with n, packing_fraction, seed, tc, cell, equilibration, friction,
    /// noise, kick_interval, model, mixture (None or its dict), and the derived box_length,
    /// cells_per_axis, g2, omega0 and density (n σ³; σ the largest diameter of a mixture).
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.config();
        let d = PyDict::new(py);
        d.set_item("n", c.n)?;
        d.set_item("packing_fraction", c.packing_fraction)?;
        d.set_item("seed", c.seed)?;
        d.set_item("tc", c.tc)?;
        d.set_item("cell", c.cell)?;
        d.set_item("equilibration", c.equilibration)?;
        d.set_item("friction", c.drive.friction)?;
        d.set_item("noise", c.drive.noise)?;
        d.set_item("kick_interval", c.kick_interval)?;
        d.set_item("model", model_dict(py, &c.model)?)?;
        d.set_item("box_length", self.inner.box_length())?;
        d.set_item("cells_per_axis", self.inner.cells_per_axis())?;
        d.set_item("g2", c.g2())?;
        d.set_item("omega0", c.omega0())?;
        d.set_item("density", c.density())?;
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
    /// Collisions since t = 0.
    #[getter]
    fn collisions(&self) -> u64 {
        self.inner.collisions()
    }
    /// Events processed since t = 0.
    #[getter]
    fn events(&self) -> u64 {
        self.inner.events()
    }
    /// The drive's kicks since t = 0.
    #[getter]
    fn kicks(&self) -> u64 {
        self.inner.kicks()
    }
    /// The time of the drive's next kick, τ_c(0) (+inf without a drive).
    #[getter]
    fn next_kick(&self) -> f64 {
        self.inner.next_kick()
    }
    /// The interval of a kick chosen at temperature `u`, τ_c(0).
    fn kick_interval_at(&self, u: f64) -> f64 {
        self.inner.kick_interval_at(u)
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
    /// Identity of the state: a CRC-32 of positions, velocities and time (bit-identity tests).
    fn state_digest(&self) -> u32 {
        self.inner.state_digest()
    }
}

impl EngineItems for edmd::Extras {
    fn set_items(&self, d: &Bound<'_, PyDict>) -> PyResult<()> {
        d.set_item("tc_elastic", self.tc_elastic)?;
        d.set_item("events", self.events)?;
        d.set_item("crossings", self.crossings)?;
        d.set_item("stale", self.stale)?;
        d.set_item("virial", self.virial)?;
        d.set_item("energy_time", self.energy_time)?;
        d.set_item("sqrt_u_time", self.sqrt_u_time)?;
        d.set_item("density_variance", self.density_variance)?;
        d.set_item("s_k_min", self.s_k_min)
    }
}
