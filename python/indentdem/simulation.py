"""The low-level simulation object: particles and walls from numpy arrays, stepping,
state as arrays, checkpoints and the state digest.

Rows of every per-particle array are in particle-id order: row k is the particle given
in row k when the simulation was built, whatever order the engine keeps internally.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from indentdem import _core
from indentdem.errors import ConfigError
from indentdem.materials import Interaction, WallMaterial


def time_step(zeta: float, m_smallest: float, k_largest: float) -> float:
    """Δt = ζ·sqrt(m*/k*) [s] with m* = m_smallest/2 [kg] and k* = k_largest/2 [N/m]
    (paper Eqs 12–15)."""
    return _core.time_step(float(zeta), float(m_smallest), float(k_largest))


@dataclass(frozen=True)
class WallState:
    """A wall as of the last step.

    Attributes:
        name: the wall's name.
        kind: ``"plane"``, ``"cylinder"`` or ``"sphere"``.
        point: (3,) [m] reference point (plane point, cylinder axis point, sphere centre).
        velocity: (3,) [m/s].
        enabled: whether it interacts with particles.
        force: (3,) [N] total force the particles exert on it.
        torque: (3,) [N·m] their torque about ``point``.
        contacts: number of particles touching it.
        normal: (3,) unit normal of a plane (into the particles' side), else None.
        radius: [m] of a cylinder or sphere, else None.
    """

    name: str
    kind: str
    point: np.ndarray
    velocity: np.ndarray
    enabled: bool
    force: np.ndarray
    torque: np.ndarray
    contacts: int
    normal: np.ndarray | None = None
    radius: float | None = None


def _rows(name: str, a, n: int | None, width: int | None = None) -> np.ndarray:
    arr = np.asarray(a, dtype=np.float64)
    if width is None:
        if arr.ndim == 0 and n is not None:
            arr = np.full(n, float(arr))
        if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
            raise ConfigError(f"invalid {name}: shape {arr.shape}, must be ({n if n is not None else 'N'},)")
    elif arr.ndim != 2 or arr.shape[1] != width or (n is not None and arr.shape[0] != n):
        raise ConfigError(f"invalid {name}: shape {arr.shape}, must be ({n if n is not None else 'N'}, {width})")
    return np.ascontiguousarray(arr)


class Simulation:
    """A DEM simulation of spheres.

    Args:
        positions: (N, 3) float64 [m] particle centres.
        radii: (N,) float64 [m] (or a scalar for all).
        interactions: an :class:`Interaction` for a single material, or a mapping
            ``{(a, b): Interaction}`` giving every unordered pair of material ids.
        dt: time step [s] (see :func:`time_step`).
        domain: ``(lo, hi)``, the corners of the domain box [m]; a particle that leaves it
            stops the run with :class:`InstabilityError`.
        masses: (N,) float64 [kg]; or give ``density``.
        density: particle density [kg/m³], used when ``masses`` is not given.
        materials: (N,) int material ids (or a scalar), default 0.
        inertias: (N,) float64 [kg·m²]; default solid spheres, (2/5)·m·r².
        velocities, angular_velocities: (N, 3) float64 [m/s], [rad/s]; default zero.
        gravity: (3,) [m/s²], default (0, 0, −9.81).
        skin: neighbour-list skin [m], default 0.1 mm.
        sort_every: spatially re-sort the particles every this many neighbour-list builds
            (0 = never). Sorting changes the order in which contact forces are summed, so
            it is part of the configuration; the thread count is not.
        seed: seed of the simulation's random generator.
        threads: worker threads (default: all cores, or ``$INDENTDEM_THREADS``). Results
            are bitwise identical for any number.
        allow_overlap: accept overlapping particles (e.g. a bed imported from another
            code); their contacts start as new contacts at the first step. By default
            overlaps are rejected with :class:`OverlapError` naming the two ids.
    """

    def __init__(
        self,
        *,
        positions,
        radii,
        interactions: Interaction | Mapping[tuple[int, int], Interaction],
        dt: float,
        domain: tuple[Sequence[float], Sequence[float]],
        masses=None,
        density: float | None = None,
        materials=0,
        inertias=None,
        velocities=None,
        angular_velocities=None,
        gravity: Sequence[float] = (0.0, 0.0, -9.81),
        skin: float = 1.0e-4,
        sort_every: int = 1,
        seed: int = 0,
        threads: int | None = None,
        allow_overlap: bool = False,
    ) -> None:
        x = _rows("positions", positions, None, 3)
        n = x.shape[0]
        r = _rows("radii", radii, n)
        if masses is None:
            if density is None:
                raise ConfigError("invalid masses: give either masses (N,) [kg] or density [kg/m^3]")
            if not (np.isfinite(density) and density > 0):
                raise ConfigError(f"invalid density = {density}: must be a finite number > 0 kg/m^3")
            m = density * 4.0 / 3.0 * np.pi * r**3
        else:
            m = _rows("masses", masses, n)
        if n == 0:
            raise ConfigError("invalid positions: shape (0, 3), at least one particle is needed")
        mats = np.asarray(materials)
        if mats.ndim == 0:
            mats = np.full(n, mats)
        if mats.shape != (n,):
            raise ConfigError(f"invalid materials: shape {mats.shape}, must be ({n},) or a scalar")
        ids = np.asarray(mats, dtype=np.float64)
        bad = np.flatnonzero(~np.isfinite(ids) | (ids < 0) | (ids != np.round(ids)))
        if bad.size:
            k = int(bad[0])
            raise ConfigError(f"invalid materials[{k}] = {mats[k]!r}: material ids must be integers >= 0")
        mats = ids.astype(np.uint32)
        if isinstance(interactions, Interaction):
            table = {(0, 0): interactions}
        else:
            table = dict(interactions)
        if not table:
            raise ConfigError("invalid interactions: empty; give one Interaction per pair of material ids")
        # Material ids are those the interactions name; a particle's id beyond them is
        # reported by the engine as materials[k].
        n_materials = 1 + max(max(int(a), int(b)) for a, b in table)
        if len(domain) != 2:
            raise ConfigError(f"invalid domain {domain!r}: must be (lo, hi), two corners of 3 numbers [m]")
        lo, hi = domain
        self._w = _core.World(
            domain_lo=[float(v) for v in lo],
            domain_hi=[float(v) for v in hi],
            gravity=[float(v) for v in gravity],
            dt=float(dt),
            skin=float(skin),
            sort_every=int(sort_every),
            n_materials=n_materials,
            interactions=[inter.as_core(a, b) for (a, b), inter in table.items()],
            positions=x,
            radii=r,
            masses=m,
            materials=mats,
            inertias=None if inertias is None else _rows("inertias", inertias, n),
            velocities=None if velocities is None else _rows("velocities", velocities, n, 3),
            angular_velocities=None
            if angular_velocities is None
            else _rows("angular_velocities", angular_velocities, n, 3),
            seed=int(seed),
            allow_overlap=bool(allow_overlap),
        )
        self._set_default_threads(threads)

    def _set_default_threads(self, threads: int | None) -> None:
        if threads is None:
            env = os.environ.get("INDENTDEM_THREADS", "0")
            if not env.isdigit():
                raise ConfigError(f"invalid INDENTDEM_THREADS = {env!r}: must be an integer >= 0 (0 = all cores)")
            threads = int(env)
        self.threads = threads

    # ----- construction ---------------------------------------------------------------

    @classmethod
    def load(cls, path: str | os.PathLike, *, threads: int | None = None) -> Simulation:
        """Load a checkpoint written by :meth:`save_checkpoint`."""
        sim = cls.__new__(cls)
        sim._w = _core.World.load_checkpoint(Path(path))
        sim._set_default_threads(threads)
        return sim

    def tiled(self, offsets, *, threads: int | None = None) -> Simulation:
        """A new simulation with one copy of this one per row of ``offsets`` (K, 3) [m]:
        particles (ids of copy k shifted by k·N) and every contact history, on the plane
        walls (shared); other walls are left out (see ``World::tiled`` in the engine)."""
        rows = _rows("offsets", offsets, None, 3)
        sim = Simulation.__new__(Simulation)
        sim._w = self._w.tiled([list(map(float, r)) for r in rows])
        sim._set_default_threads(threads)
        return sim

    def add_plane(self, name: str, *, point, normal, material: WallMaterial, enabled: bool = True) -> int:
        """Add an infinite plane through ``point`` [m]; particles stay on the side ``normal``
        points to. Returns the wall id."""
        return self._add("plane", name, point, [float(v) for v in normal], material, enabled)

    def add_cylinder(self, name: str, *, center, radius: float, material: WallMaterial, enabled: bool = True) -> int:
        """Add the inner surface of a vertical cylinder with its axis through ``center`` [m]
        and inner radius ``radius`` [m]; particles stay inside. Returns the wall id."""
        return self._add("cylinder", name, center, float(radius), material, enabled)

    def add_sphere(self, name: str, *, center, radius: float, material: WallMaterial, enabled: bool = True) -> int:
        """Add a sphere (e.g. the indenter) of radius ``radius`` [m] centred at ``center`` [m];
        particles stay outside. Returns the wall id."""
        return self._add("sphere", name, center, float(radius), material, enabled)

    def _add(self, kind, name, point, shape, material: WallMaterial, enabled: bool) -> int:
        p = [float(v) for v in point]
        if len(p) != 3:
            raise ConfigError(f"invalid wall '{name}' point {point!r}: must have 3 components [m]")
        return self._w.add_wall(kind, name, p, shape, float(material.stiffness), float(material.restitution),
                                float(material.mu), float(material.mu_r), bool(enabled))

    # ----- walls ----------------------------------------------------------------------

    def set_wall_velocity(self, wall: int, velocity) -> None:
        """Set a wall's velocity [m/s], used from the next step on."""
        self._w.set_wall_velocity(int(wall), [float(v) for v in velocity])

    def translate_wall(self, wall: int, displacement) -> None:
        """Move a wall at once by ``displacement`` [m]."""
        self._w.translate_wall(int(wall), [float(v) for v in displacement])

    def set_wall_enabled(self, wall: int, enabled: bool) -> None:
        """Switch a wall on or off (off deletes its contact records)."""
        self._w.set_wall_enabled(int(wall), bool(enabled))

    def wall(self, wall: int) -> WallState:
        """State and load of a wall as of the last step."""
        d = self._w.wall_state(int(wall))
        return WallState(
            name=d["name"], kind=d["kind"], point=np.array(d["point"]), velocity=np.array(d["velocity"]),
            enabled=d["enabled"], force=np.array(d["force"]), torque=np.array(d["torque"]), contacts=d["contacts"],
            normal=np.array(d["shape"]) if d["kind"] == "plane" else None,
            radius=None if d["kind"] == "plane" else float(d["shape"][0]),
        )

    @property
    def n_walls(self) -> int:
        return self._w.n_walls()

    def set_piston_servo(self, wall: int, *, speed: float, target_force: float, window_steps: int) -> None:
        """Drive a plane wall as the consolidation piston (SPEC §3 stage 3): along its normal
        at ``speed`` [m/s] until the mean compressive force over the last ``window_steps``
        steps reaches ``target_force`` [N], then back at the same speed until that mean is
        zero, then stop. The engine updates it every step."""
        if not (isinstance(window_steps, int) and window_steps >= 1):
            raise ConfigError(f"invalid window_steps = {window_steps!r}: must be an integer >= 1")
        self._w.set_wall_servo(int(wall), float(speed), float(target_force), int(window_steps))

    def clear_servo(self, wall: int) -> None:
        """Remove a wall's servo drive (it keeps its last velocity)."""
        self._w.clear_wall_servo(int(wall))

    def servo(self, wall: int) -> dict | None:
        """The servo state of a wall: ``phase`` (loading, unloading, done), ``mean_force``,
        ``peak_mean_force``, ``target_force`` [N], ``travel``, ``travel_at_peak`` [m] (into the
        bed positive), ``speed`` [m/s], ``window`` [steps]; None without a servo."""
        d = self._w.servo_state(int(wall))
        return None if d is None else dict(d)

    # ----- stepping -------------------------------------------------------------------

    def step(self, n: int = 1, *, chunk: int = 500) -> None:
        """Take ``n`` steps. The GIL is released; Ctrl-C is honoured every ``chunk`` steps
        and leaves the state consistent at a step boundary."""
        if n < 0:
            raise ConfigError(f"invalid n = {n}: the number of steps must be >= 0")
        self._w.run(int(n), int(chunk))

    def mean_wall_force(self, wall: int, steps: int, *, chunk: int = 500) -> np.ndarray:
        """Take ``steps`` steps and return the mean, over them, of the force the particles
        exert on ``wall`` after each step [N] (as :meth:`wall` gives it), summed in the
        engine in step order. The GIL is released; Ctrl-C is honoured every ``chunk`` steps."""
        if not (isinstance(steps, int) and steps >= 1):
            raise ConfigError(f"invalid steps = {steps!r}: the number of steps to average over must be an integer >= 1")
        return np.array(self._w.run_adding_wall_force(int(steps), int(wall), int(chunk))) / steps

    def run_until(self, conditions, *, max_steps: int, chunk: int = 500) -> tuple[int, int | None]:
        """Step until one of ``conditions`` holds (tested in the engine before every step)
        or ``max_steps`` steps are taken. The GIL is released; Ctrl-C is honoured every
        ``chunk`` steps.

        Conditions are tuples: ``("at_rest", ke_per_particle_J, max_speed_m_s)``,
        ``("servo_done", wall)``, ``("wall_touched", wall)`` (its first contact),
        ``("wall_at_or_below", wall, z_m)`` (its reference point's height).

        Returns ``(steps taken, index of the condition met, or None)``.
        """
        if max_steps < 0:
            raise ConfigError(f"invalid max_steps = {max_steps}: must be >= 0")
        steps, hit = self._w.run_until(int(max_steps), [tuple(c) for c in conditions], int(chunk))
        return int(steps), hit

    @property
    def user_state(self) -> str:
        """Opaque text (e.g. JSON) of the protocol driving this simulation, saved in every
        checkpoint together with the state, so both are always consistent."""
        return self._w.user_state

    @user_state.setter
    def user_state(self, value: str) -> None:
        self._w.user_state = str(value)

    @property
    def threads(self) -> int:
        """Worker threads used for stepping."""
        return self._w.threads()

    @threads.setter
    def threads(self, n: int) -> None:
        if n < 0:
            raise ConfigError(f"invalid threads = {n}: must be >= 0 (0 = all cores)")
        self._w.set_threads(int(n))

    @property
    def pair_kernel(self) -> str:
        """Compilation of the particle–particle pass in use: ``"avx512"``, ``"avx2"`` or
        ``"portable"``. The widest this CPU runs is chosen at start; all give the same bits,
        so this only changes the speed."""
        return self._w.pair_kernel()

    @pair_kernel.setter
    def pair_kernel(self, name: str) -> None:
        self._w.set_pair_kernel(str(name))

    @property
    def dt(self) -> float:
        """Time step [s]."""
        return self._w.dt()

    @dt.setter
    def dt(self, value: float) -> None:
        self._w.set_dt(float(value))

    def set_gravity(self, g) -> None:
        """Set gravity [m/s²]."""
        self._w.set_gravity([float(v) for v in g])

    def critical_time_step(self) -> float:
        """sqrt(m*/k*) [s] of the paper's Eq 12 for this simulation (smallest mass, largest
        stiffness of the interactions and walls)."""
        return self._w.critical_time_step()

    # ----- state ----------------------------------------------------------------------

    @property
    def n_particles(self) -> int:
        return self._w.n_particles()

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self._w.time()

    @property
    def step_count(self) -> int:
        return self._w.step_count()

    @property
    def positions(self) -> np.ndarray:
        """(N, 3) float64 [m], a copy."""
        return self._w.positions()

    @property
    def velocities(self) -> np.ndarray:
        """(N, 3) float64 [m/s], a copy."""
        return self._w.velocities()

    @property
    def angular_velocities(self) -> np.ndarray:
        """(N, 3) float64 [rad/s], a copy."""
        return self._w.angular_velocities()

    @property
    def forces(self) -> np.ndarray:
        """(N, 3) float64 [N], contact forces of the last step (gravity excluded)."""
        return self._w.forces()

    @property
    def torques(self) -> np.ndarray:
        """(N, 3) float64 [N·m], contact torques of the last step."""
        return self._w.torques()

    @property
    def radii(self) -> np.ndarray:
        """(N,) float64 [m]."""
        return self._w.radii()

    @property
    def masses(self) -> np.ndarray:
        """(N,) float64 [kg]."""
        return self._w.masses()

    @property
    def materials(self) -> np.ndarray:
        """(N,) uint32 material ids."""
        return self._w.materials()

    def set_velocities(self, velocities, angular_velocities=None) -> None:
        """Overwrite velocities (N, 3) [m/s] and optionally angular velocities [rad/s]."""
        n = self.n_particles
        w = None if angular_velocities is None else _rows("angular_velocities", angular_velocities, n, 3)
        self._w.set_velocities(_rows("velocities", velocities, n, 3), w)

    def contacts(self) -> dict[str, np.ndarray]:
        """Particle–particle contact records: ``id_i``, ``id_j`` (M,) ids; ``delta_max`` (M,)
        [m]; ``spring`` (M, 3) [m] tangential spring seen from ``id_i``; ``force_i`` (M, 3)
        [N] force on ``id_i`` in the last step.

        Raises:
            InstabilityError: the last step's contact forces are unknown: it ended its run with
                an error before it kept them (steps that are sure to be followed by another
                skip them), or the simulation was loaded from a checkpoint of an older version
                that lacks them; the next successful step records them again.
        """
        return dict(self._w.contacts())

    def contacts_per_particle(self) -> np.ndarray:
        """(N,) uint32: contact records of each particle, with particles and enabled walls."""
        return self._w.contacts_per_particle()

    @property
    def contact_count(self) -> int:
        """Particle–particle contact records."""
        return self._w.contact_count()

    @property
    def wall_contact_count(self) -> int:
        """Particle–wall contact records of enabled walls."""
        return self._w.wall_contact_count()

    def bin_stress(self, center, size) -> tuple[np.ndarray, int]:
        """Stress in an axis-aligned bin by the paper's Eq 9 (SPEC §4).

        σ_ij = −(1/V)·Σ_p Σ_c (x^c − x^p)_i·F^c_j over the particles whose centres are in
        the box and all their contacts (particles and walls) of the last step; compression
        is positive.

        Args:
            center: (3,) [m] centre of the box.
            size: (3,) [m] edge lengths (the paper's bin: 5.2 × 5.2 × 4.2 mm).

        Returns:
            ``(sigma, n)``: (3, 3) float64 [Pa] (row = position component, column = force
            component) and the number of particles in the bin.

        Raises:
            InstabilityError: the last step's contact forces are unknown (as for
                :meth:`contacts`).
        """
        sig, n = self._w.bin_stress([float(v) for v in center], [float(v) for v in size])
        return np.array(sig).reshape(3, 3), int(n)

    def kinetic_energy(self) -> float:
        """Total kinetic energy, translation + rotation [J]."""
        return self._w.kinetic_energy()

    def max_speed(self) -> float:
        """Largest particle speed [m/s]."""
        return self._w.max_speed()

    def counters(self) -> dict[str, float]:
        """Steps, rebuilds and seconds per stage of the step since the last reset."""
        return dict(self._w.counters())

    def reset_counters(self) -> None:
        self._w.reset_counters()

    def request_rebuild(self) -> None:
        """Rebuild the neighbour list (and re-sort the particles in memory, if due) at the
        next step. Never needed for correctness; the benchmark uses it so that a cached bed
        is timed in the current memory order."""
        self._w.request_rebuild()

    # ----- reproducibility ------------------------------------------------------------

    def save_checkpoint(self, path: str | os.PathLike) -> None:
        """Write the complete state atomically (temporary file, then rename)."""
        self._w.save_checkpoint(Path(path))

    def state_digest(self) -> str:
        """Hex SHA-256 of all particle state and contact histories (id order)."""
        return self._w.state_digest()
