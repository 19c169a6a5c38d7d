//! `indentdem._core`: thin PyO3 bindings of `indentdem-core`. No physics lives here:
//! each method converts its arguments, calls the core (with the GIL released for runs),
//! and converts the result. Docstrings and the user-facing API are in the Python package.

use indentdem_core::error::Error;
use indentdem_core::generate::{self, SizeDistribution};
use indentdem_core::materials::{Interaction, MaterialTable, WallMaterial};
use indentdem_core::neighbor::PairKernel;
use indentdem_core::particles::ParticleInit;
use indentdem_core::stop::StopCondition;
use indentdem_core::walls::{PistonServo, ServoPhase, WallShape};
use indentdem_core::world::{World, WorldConfig};
use indentdem_core::{contact, timestep, Vec3};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

create_exception!(indentdem, IndentdemError, PyException, "Base class of all indentdem errors.");
create_exception!(
    indentdem,
    ConfigError,
    IndentdemError,
    "An invalid parameter: names it, its value and what is allowed."
);
create_exception!(indentdem, OverlapError, ConfigError, "Particles overlap each other or a wall when built.");
create_exception!(
    indentdem,
    InstabilityError,
    IndentdemError,
    "The simulation became unphysical (non-finite, runaway, escaped)."
);
create_exception!(indentdem, CheckpointError, IndentdemError, "A checkpoint could not be written or read.");

/// Map a core error to its Python exception, once.
fn py_err(e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::InvalidParameter { .. } | Error::NoSuchWall(_) => ConfigError::new_err(msg),
        Error::OverlapAtStart { .. } | Error::ParticleInsideWall { .. } => OverlapError::new_err(msg),
        Error::Instability { .. } | Error::ForcesNotRecorded { .. } => InstabilityError::new_err(msg),
        Error::Checkpoint { .. } => CheckpointError::new_err(msg),
    }
}

fn rows3(name: &str, a: Option<PyReadonlyArray2<'_, f64>>) -> PyResult<Vec<Vec3>> {
    let Some(a) = a else { return Ok(Vec::new()) };
    let a = a.as_array();
    if a.ncols() != 3 {
        return Err(ConfigError::new_err(format!("invalid {name}: shape {:?}, must be (N, 3)", a.shape())));
    }
    Ok(a.rows().into_iter().map(|r| Vec3::new(r[0], r[1], r[2])).collect())
}

fn to_array3<'py>(py: Python<'py>, v: &[Vec3]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = v.iter().flat_map(|p| p.to_array()).collect();
    Array2::from_shape_vec((v.len(), 3), flat).expect("shape").into_pyarray(py)
}

fn interaction(d: &Bound<'_, PyDict>) -> PyResult<(u32, u32, Interaction)> {
    let get = |k: &str| -> PyResult<f64> {
        d.get_item(k)?.ok_or_else(|| ConfigError::new_err(format!("interaction is missing '{k}'")))?.extract()
    };
    let id = |k: &str| -> PyResult<u32> {
        d.get_item(k)?.ok_or_else(|| ConfigError::new_err(format!("interaction is missing '{k}'")))?.extract()
    };
    Ok((
        id("a")?,
        id("b")?,
        Interaction {
            k_e: get("k_e")?,
            k_p: get("k_p")?,
            k_cp: get("k_cp")?,
            surface_energy: get("surface_energy")?,
            mu: get("mu")?,
            mu_r: get("mu_r")?,
            restitution: get("restitution")?,
            k_t: get("k_t")?,
        },
    ))
}

/// The core simulation state (see `indentdem.Simulation` for the documented API).
#[pyclass(name = "World", module = "indentdem._core")]
struct PyWorld {
    inner: World,
}

#[pymethods]
impl PyWorld {
    #[new]
    #[pyo3(signature = (*, domain_lo, domain_hi, gravity, dt, skin, sort_every, n_materials, interactions,
                        positions, radii, masses, materials, inertias=None, velocities=None,
                        angular_velocities=None, seed=0, allow_overlap=false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        domain_lo: [f64; 3],
        domain_hi: [f64; 3],
        gravity: [f64; 3],
        dt: f64,
        skin: f64,
        sort_every: u32,
        n_materials: usize,
        interactions: Vec<Bound<'_, PyDict>>,
        positions: PyReadonlyArray2<'_, f64>,
        radii: PyReadonlyArray1<'_, f64>,
        masses: PyReadonlyArray1<'_, f64>,
        materials: PyReadonlyArray1<'_, u32>,
        inertias: Option<PyReadonlyArray1<'_, f64>>,
        velocities: Option<PyReadonlyArray2<'_, f64>>,
        angular_velocities: Option<PyReadonlyArray2<'_, f64>>,
        seed: u64,
        allow_overlap: bool,
    ) -> PyResult<Self> {
        let cfg = WorldConfig {
            domain_lo: Vec3::from_array(domain_lo),
            domain_hi: Vec3::from_array(domain_hi),
            gravity: Vec3::from_array(gravity),
            dt,
            skin,
            sort_every,
        };
        let entries = interactions.iter().map(interaction).collect::<PyResult<Vec<_>>>()?;
        let table = MaterialTable::new(n_materials, &entries).map_err(py_err)?;
        let init = ParticleInit {
            positions: rows3("positions", Some(positions))?,
            radii: radii.as_array().to_vec(),
            masses: masses.as_array().to_vec(),
            inertias: inertias.map(|a| a.as_array().to_vec()).unwrap_or_default(),
            materials: materials.as_array().to_vec(),
            velocities: rows3("velocities", velocities)?,
            angular_velocities: rows3("angular_velocities", angular_velocities)?,
            allow_overlap,
        };
        Ok(PyWorld { inner: World::new(cfg, table, &init, seed).map_err(py_err)? })
    }

    #[allow(clippy::too_many_arguments)]
    fn add_wall(
        &mut self,
        kind: &str,
        name: &str,
        point: [f64; 3],
        normal_or_radius: Bound<'_, PyAny>,
        stiffness: f64,
        restitution: f64,
        mu: f64,
        mu_r: f64,
        enabled: bool,
    ) -> PyResult<usize> {
        let point = Vec3::from_array(point);
        let shape = match kind {
            "plane" => WallShape::Plane { point, normal: Vec3::from_array(normal_or_radius.extract()?) },
            "cylinder" => WallShape::CylinderInside { center: point, radius: normal_or_radius.extract()? },
            "sphere" => WallShape::Sphere { center: point, radius: normal_or_radius.extract()? },
            other => {
                return Err(ConfigError::new_err(format!("unknown wall kind '{other}' (plane, cylinder, sphere)")))
            }
        };
        let material = WallMaterial { stiffness, restitution, mu, mu_r };
        self.inner.add_wall(name, shape, material, enabled).map_err(py_err)
    }

    fn set_wall_velocity(&mut self, id: usize, v: [f64; 3]) -> PyResult<()> {
        self.inner.set_wall_velocity(id, Vec3::from_array(v)).map_err(py_err)
    }

    fn translate_wall(&mut self, id: usize, dx: [f64; 3]) -> PyResult<()> {
        self.inner.translate_wall(id, Vec3::from_array(dx)).map_err(py_err)
    }

    fn set_wall_enabled(&mut self, id: usize, enabled: bool) -> PyResult<()> {
        self.inner.set_wall_enabled(id, enabled).map_err(py_err)
    }

    /// `(name, kind, reference point, velocity, enabled, force, torque, contacts)` of a wall.
    fn wall_state<'py>(&self, py: Python<'py>, id: usize) -> PyResult<Bound<'py, PyDict>> {
        let w = self.inner.wall(id).map_err(py_err)?;
        let d = PyDict::new(py);
        d.set_item("name", &w.name)?;
        let (kind, size) = match w.shape {
            WallShape::Plane { normal, .. } => ("plane", normal.to_array().to_vec()),
            WallShape::CylinderInside { radius, .. } => ("cylinder", vec![radius]),
            WallShape::Sphere { radius, .. } => ("sphere", vec![radius]),
        };
        d.set_item("kind", kind)?;
        d.set_item("shape", size)?;
        d.set_item("point", w.shape.reference_point().to_array())?;
        d.set_item("velocity", w.velocity.to_array())?;
        d.set_item("enabled", w.enabled)?;
        d.set_item("force", w.load.force.to_array())?;
        d.set_item("torque", w.load.torque.to_array())?;
        d.set_item("contacts", w.load.contacts)?;
        Ok(d)
    }

    fn n_walls(&self) -> usize {
        self.inner.walls().len()
    }

    /// Take `steps` steps with the GIL released, checking for Ctrl-C every `chunk` steps.
    #[pyo3(signature = (steps, chunk=500))]
    fn run(&mut self, py: Python<'_>, steps: u64, chunk: u64) -> PyResult<()> {
        in_chunks(py, &mut self.inner, steps, chunk, |world, n| world.run(n))
    }

    /// Step until a condition holds or `max_steps` are taken, the GIL released, checking for
    /// Ctrl-C every `chunk` steps. Conditions are tuples: `("at_rest", ke_J, v_m_s)`,
    /// `("servo_done", wall)`, `("wall_touched", wall)`, `("wall_at_or_below", wall, z_m)`.
    /// Returns `(steps taken, index of the condition met or None)`.
    #[pyo3(signature = (max_steps, conditions, chunk=500))]
    fn run_until(
        &mut self,
        py: Python<'_>,
        max_steps: u64,
        conditions: Vec<Bound<'_, PyAny>>,
        chunk: u64,
    ) -> PyResult<(u64, Option<usize>)> {
        let stops = conditions.iter().map(stop_condition).collect::<PyResult<Vec<_>>>()?;
        let chunk = chunk.max(1);
        let mut taken = 0;
        loop {
            let n = (max_steps - taken).min(chunk);
            let world = &mut self.inner;
            let out = py.detach(|| world.run_until(n, &stops)).map_err(py_err)?;
            taken += out.steps;
            if out.stopped_by.is_some() || taken == max_steps {
                return Ok((taken, out.stopped_by));
            }
            py.check_signals()?;
        }
    }

    /// Take `steps` steps (the GIL released, Ctrl-C checked every `chunk` steps) and return
    /// the sum of the force on wall `wall` after each [N], added in step order.
    #[pyo3(signature = (steps, wall, chunk=500))]
    fn run_adding_wall_force(&mut self, py: Python<'_>, steps: u64, wall: usize, chunk: u64) -> PyResult<[f64; 3]> {
        let mut sum = Vec3::ZERO;
        in_chunks(py, &mut self.inner, steps, chunk, |world, n| world.run_adding_wall_force(n, wall, &mut sum))?;
        Ok(sum.to_array())
    }

    /// Drive a plane wall by the piston servo (speed [m/s], target force [N], window [steps]).
    fn set_wall_servo(&mut self, id: usize, speed: f64, target_force: f64, window: u32) -> PyResult<()> {
        let servo = PistonServo::new(speed, target_force, window).map_err(py_err)?;
        self.inner.set_wall_servo(id, servo).map_err(py_err)
    }

    /// Remove a wall's servo.
    fn clear_wall_servo(&mut self, id: usize) -> PyResult<()> {
        self.inner.clear_wall_servo(id).map_err(py_err).map(|_| ())
    }

    /// The servo state of a wall as a dict, or None.
    fn servo_state<'py>(&self, py: Python<'py>, id: usize) -> PyResult<Option<Bound<'py, PyDict>>> {
        let w = self.inner.wall(id).map_err(py_err)?;
        let Some(s) = &w.servo else { return Ok(None) };
        let d = PyDict::new(py);
        let phase = match s.phase {
            ServoPhase::Loading => "loading",
            ServoPhase::Unloading => "unloading",
            ServoPhase::Done => "done",
        };
        d.set_item("phase", phase)?;
        d.set_item("mean_force", s.mean_force)?;
        d.set_item("peak_mean_force", s.peak_mean_force)?;
        d.set_item("travel_at_peak", s.travel_at_peak)?;
        d.set_item("travel", s.travel)?;
        d.set_item("target_force", s.target_force)?;
        d.set_item("speed", s.speed)?;
        d.set_item("window", s.window)?;
        Ok(Some(d))
    }

    /// Opaque protocol state saved with every checkpoint.
    #[getter]
    fn get_user_state(&self) -> String {
        self.inner.user_state.clone()
    }
    #[setter]
    fn set_user_state(&mut self, value: String) {
        self.inner.user_state = value;
    }

    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.inner.particles();
        to_array3(py, &p.in_tag_order(&p.x))
    }
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.inner.particles();
        to_array3(py, &p.in_tag_order(&p.v))
    }
    fn angular_velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.inner.particles();
        to_array3(py, &p.in_tag_order(&p.omega))
    }
    fn forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.inner.particles();
        to_array3(py, &p.in_tag_order(&p.f))
    }
    fn torques<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.inner.particles();
        to_array3(py, &p.in_tag_order(&p.torque))
    }
    fn radii<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let p = self.inner.particles();
        PyArray1::from_vec(py, p.in_tag_order(&p.radius))
    }
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let p = self.inner.particles();
        PyArray1::from_vec(py, p.in_tag_order(&p.mass))
    }
    fn materials<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        let p = self.inner.particles();
        PyArray1::from_vec(py, p.in_tag_order(&p.material))
    }

    /// Particle–particle contact records: ids, δ_max, spring (seen from `id_i`), force on `id_i`.
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = self.inner.particles();
        let pl = self.inner.pair_list();
        let contacts: Vec<_> = pl.contacts().collect();
        let force = contacts.iter().map(|&(k, _, _)| pl.force_on_i(k)).collect::<Option<Vec<Vec3>>>();
        let force = force.ok_or_else(|| py_err(Error::ForcesNotRecorded { step: self.inner.step_count() }))?;
        let d = PyDict::new(py);
        d.set_item("id_i", PyArray1::from_vec(py, contacts.iter().map(|c| p.tag[c.1.i as usize]).collect()))?;
        d.set_item("id_j", PyArray1::from_vec(py, contacts.iter().map(|c| p.tag[c.1.j as usize]).collect()))?;
        d.set_item("delta_max", PyArray1::from_vec(py, contacts.iter().map(|c| c.2.delta_max).collect()))?;
        d.set_item("spring", to_array3(py, &contacts.iter().map(|c| c.2.spring).collect::<Vec<_>>()))?;
        d.set_item("force_i", to_array3(py, &force))?;
        Ok(d)
    }

    /// One copy of this world per offset [m], with every contact history.
    fn tiled(&self, py: Python<'_>, offsets: Vec<[f64; 3]>) -> PyResult<Self> {
        let offsets: Vec<Vec3> = offsets.into_iter().map(Vec3::from_array).collect();
        let world = &self.inner;
        let w = py.detach(|| world.tiled(&offsets)).map_err(py_err)?;
        Ok(PyWorld { inner: w })
    }

    fn contacts_per_particle<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        PyArray1::from_vec(py, self.inner.contacts_per_particle())
    }

    fn set_velocities(&mut self, v: PyReadonlyArray2<'_, f64>, w: Option<PyReadonlyArray2<'_, f64>>) -> PyResult<()> {
        let v = rows3("velocities", Some(v))?;
        let w = rows3("angular_velocities", w)?;
        self.inner.set_velocities(&v, &w).map_err(py_err)
    }

    fn save_checkpoint(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let world = &self.inner;
        py.detach(|| world.save_checkpoint(&path)).map_err(py_err)
    }

    #[staticmethod]
    fn load_checkpoint(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let w = py.detach(|| World::load_checkpoint(&path)).map_err(py_err)?;
        Ok(PyWorld { inner: w })
    }

    fn state_digest(&self) -> String {
        self.inner.state_digest()
    }
    fn time(&self) -> f64 {
        self.inner.time()
    }
    fn step_count(&self) -> u64 {
        self.inner.step_count()
    }
    fn dt(&self) -> f64 {
        self.inner.dt()
    }
    fn set_dt(&mut self, dt: f64) -> PyResult<()> {
        self.inner.set_dt(dt).map_err(py_err)
    }
    fn set_gravity(&mut self, g: [f64; 3]) -> PyResult<()> {
        self.inner.set_gravity(Vec3::from_array(g)).map_err(py_err)
    }
    fn set_threads(&mut self, threads: usize) -> PyResult<()> {
        self.inner.set_threads(threads).map_err(py_err)
    }
    fn threads(&self) -> usize {
        self.inner.threads()
    }
    fn pair_kernel(&self) -> &'static str {
        self.inner.pair_kernel().name()
    }
    fn set_pair_kernel(&mut self, name: &str) -> PyResult<()> {
        let kernel = PairKernel::from_name(name).ok_or_else(|| {
            let names: Vec<String> = PairKernel::ALL.iter().map(|k| format!("'{}'", k.name())).collect();
            py_err(Error::invalid("pair_kernel", name, format!("must be one of {}", names.join(", "))))
        })?;
        self.inner.set_pair_kernel(kernel).map_err(py_err)
    }
    fn kinetic_energy(&self) -> f64 {
        self.inner.particles().kinetic_energy()
    }
    fn max_speed(&self) -> f64 {
        self.inner.particles().max_speed()
    }
    fn critical_time_step(&self) -> f64 {
        self.inner.critical_time_step()
    }
    fn contact_count(&self) -> usize {
        self.inner.contact_count()
    }
    fn wall_contact_count(&self) -> usize {
        self.inner.wall_contact_count()
    }
    fn n_particles(&self) -> usize {
        self.inner.particles().len()
    }
    fn counters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.counters;
        let d = PyDict::new(py);
        d.set_item("steps", c.steps)?;
        d.set_item("rebuilds", c.rebuilds)?;
        d.set_item("integrate_s", c.integrate_ns as f64 * 1e-9)?;
        d.set_item("neighbor_s", c.neighbor_ns as f64 * 1e-9)?;
        d.set_item("pairs_s", c.pairs_ns as f64 * 1e-9)?;
        d.set_item("walls_s", c.walls_ns as f64 * 1e-9)?;
        d.set_item("gather_s", c.gather_ns as f64 * 1e-9)?;
        d.set_item("neighbor_pairs", self.inner.pair_list().pairs.len())?;
        Ok(d)
    }
    /// Eq 9 stress [Pa] (row-major 3×3) in the box `center`, `size` [m], and the particle count.
    fn bin_stress(&self, center: [f64; 3], size: [f64; 3]) -> PyResult<(Vec<f64>, u32)> {
        for (k, &v) in size.iter().enumerate() {
            indentdem_core::error::require_positive(&format!("size[{k}]"), v, "m").map_err(py_err)?;
        }
        let s = self.inner.bin_stress(Vec3::from_array(center), Vec3::from_array(size)).map_err(py_err)?;
        Ok((s.sigma.iter().flatten().copied().collect(), s.n_particles))
    }
    fn request_rebuild(&mut self) {
        self.inner.request_rebuild();
    }
    fn reset_counters(&mut self) {
        self.inner.counters = Default::default();
    }
}

fn stop_condition(c: &Bound<'_, PyAny>) -> PyResult<StopCondition> {
    let kind: String = c.get_item(0)?.extract()?;
    Ok(match kind.as_str() {
        "at_rest" => {
            StopCondition::AtRest { ke_per_particle: c.get_item(1)?.extract()?, max_speed: c.get_item(2)?.extract()? }
        }
        "servo_done" => StopCondition::ServoDone(c.get_item(1)?.extract()?),
        "wall_touched" => StopCondition::WallTouched(c.get_item(1)?.extract()?),
        "wall_at_or_below" => {
            StopCondition::WallAtOrBelow { wall: c.get_item(1)?.extract()?, z: c.get_item(2)?.extract()? }
        }
        other => {
            return Err(ConfigError::new_err(format!(
                "unknown stop condition '{other}' (at_rest, servo_done, wall_touched, wall_at_or_below)"
            )))
        }
    })
}

/// `steps` steps of `world` by `run(world, n)` in chunks of at most `chunk`, the GIL
/// released during each and Ctrl-C checked between them.
fn in_chunks(
    py: Python<'_>,
    world: &mut World,
    steps: u64,
    chunk: u64,
    mut run: impl FnMut(&mut World, u64) -> Result<(), Error> + Send,
) -> PyResult<()> {
    let mut left = steps;
    let chunk = chunk.max(1);
    while left > 0 {
        let n = left.min(chunk);
        py.detach(|| run(world, n)).map_err(py_err)?;
        left -= n;
        py.check_signals()?;
    }
    Ok(())
}

/// Normal force along a prescribed overlap path (see `indentdem.contact.PashaNormal.trace`).
#[pyfunction]
#[pyo3(signature = (k_e, k_p, k_cp, surface_energy, radius_1, radius_2, overlaps))]
#[allow(clippy::too_many_arguments)]
fn pasha_trace<'py>(
    py: Python<'py>,
    k_e: f64,
    k_p: f64,
    k_cp: f64,
    surface_energy: f64,
    radius_1: f64,
    radius_2: f64,
    overlaps: PyReadonlyArray1<'_, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let law = contact::pasha2014::validated_law(k_e, k_p, k_cp, surface_energy, radius_1, radius_2).map_err(py_err)?;
    let path = overlaps.as_array().to_vec();
    if let Some(k) = path.iter().position(|d| !d.is_finite()) {
        return Err(ConfigError::new_err(format!("invalid overlaps[{k}] = {}: must be finite (m)", path[k])));
    }
    Ok(PyArray1::from_vec(py, law.trace(&path)))
}

/// Lines of the force–overlap diagram for a given δ_max: dict of f_max, delta_p, f_cp, delta_cp, delta_fp.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn pasha_lines<'py>(
    py: Python<'py>,
    k_e: f64,
    k_p: f64,
    k_cp: f64,
    surface_energy: f64,
    radius_1: f64,
    radius_2: f64,
    delta_max: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let law = contact::pasha2014::validated_law(k_e, k_p, k_cp, surface_energy, radius_1, radius_2).map_err(py_err)?;
    indentdem_core::error::require_non_negative("delta_max", delta_max, "m").map_err(py_err)?;
    let l = law.lines(delta_max);
    let d = PyDict::new(py);
    d.set_item("f_ce", law.f_ce)?;
    d.set_item("f_max", l.f_max)?;
    d.set_item("delta_p", l.delta_p)?;
    d.set_item("f_cp", l.f_cp)?;
    d.set_item("delta_cp", l.delta_cp)?;
    d.set_item("delta_fp", l.delta_fp)?;
    Ok(d)
}

/// Seeded column of non-overlapping particles placed at random in a die (see
/// `generate::column_in_cylinder`): (positions [m], radii [m], top [m], packing fraction).
#[pyfunction]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn generate_column<'py>(
    py: Python<'py>,
    seed: u64,
    n: usize,
    diameters: Vec<f64>,
    frequencies: Vec<f64>,
    center: [f64; 3],
    die_radius: f64,
    base_z: f64,
    packing: f64,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>, f64, f64)> {
    let sizes = SizeDistribution::new(diameters, frequencies).map_err(py_err)?;
    let mut rng = generate::seeded_rng(seed);
    let c = generate::column_in_cylinder(&mut rng, n, &sizes, Vec3::from_array(center), die_radius, base_z, packing)
        .map_err(py_err)?;
    Ok((to_array3(py, &c.positions), PyArray1::from_vec(py, c.radii), c.top, c.packing_fraction))
}

/// Δt = ζ·sqrt(m*/k*) with m* = m_smallest/2, k* = k_largest/2 (paper Eqs 12–15) [s].
#[pyfunction]
fn time_step(zeta: f64, m_smallest: f64, k_largest: f64) -> f64 {
    timestep::time_step(zeta, m_smallest, k_largest)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<PyWorld>()?;
    m.add_function(wrap_pyfunction!(pasha_trace, m)?)?;
    m.add_function(wrap_pyfunction!(pasha_lines, m)?)?;
    m.add_function(wrap_pyfunction!(generate_column, m)?)?;
    m.add_function(wrap_pyfunction!(time_step, m)?)?;
    m.add("IndentdemError", py.get_type::<IndentdemError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("OverlapError", py.get_type::<OverlapError>())?;
    m.add("InstabilityError", py.get_type::<InstabilityError>())?;
    m.add("CheckpointError", py.get_type::<CheckpointError>())?;
    m.add("CHECKPOINT_VERSION", indentdem_core::checkpoint::VERSION)?;
    Ok(())
}
