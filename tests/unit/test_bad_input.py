"""Bad input is refused with a specific error (SPEC §5: what was wrong, where, what is
allowed): every invalid parameter raises :class:`indentdem.ConfigError` whose message names
the parameter and the rejected value; overlaps at build time raise
:class:`indentdem.OverlapError` naming the particles."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import indentdem
from indentdem import Interaction, Simulation, WallMaterial
from indentdem.contact import PashaNormal

NAN, INF = math.nan, math.inf
_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?|[-+]?(?:NaN|nan|inf|Inf)")
_INTEGER = re.compile(r"(?<![\w.+-])\d+(?![\w.])")


def numbers_in(message: str) -> list[float]:
    return [float(t) for t in _NUMBER.findall(message)]


def mentions_value(message: str, value: float) -> bool:
    """Whether ``value`` appears in ``message`` as a number (in any formatting)."""
    for x in numbers_in(message):
        if math.isnan(value):
            if math.isnan(x):
                return True
        elif x == value or (math.isfinite(value) and math.isclose(x, value, rel_tol=1e-9, abs_tol=0.0)):
            return True
    return False


def assert_names(exc: pytest.ExceptionInfo, name: str, *values: float) -> None:
    """The message names the parameter (``name`` as a regular expression) and each value."""
    msg = str(exc.value)
    assert re.search(name, msg), f"{name!r} not named in: {msg}"
    for v in values:
        assert mentions_value(msg, v), f"value {v!r} not in: {msg}"


# ----- PashaNormal ---------------------------------------------------------------------

PAPER_LAW = dict(k_e=1.0e6, k_p=1.0e5, k_cp=1.0e4, surface_energy=2.0)
R = 0.5e-3


@pytest.mark.parametrize(
    "field, value",
    [
        ("k_e", 0.0), ("k_e", -1.0e6), ("k_e", NAN), ("k_e", INF),
        ("k_p", 0.0), ("k_p", -2.5e5), ("k_p", NAN),
        ("k_p", 2.5e6),  # k_p > k_e
        ("k_cp", -2.5), ("k_cp", NAN),
        ("surface_energy", -2.5), ("surface_energy", NAN), ("surface_energy", INF),
    ],
)
@pytest.mark.parametrize("method", ["trace", "lines"])
def test_pasha_normal_rejects_an_invalid_law_parameter(field, value, method):
    law = PashaNormal(**{**PAPER_LAW, field: value})
    with pytest.raises(indentdem.ConfigError) as exc:
        if method == "trace":
            law.trace([0.0, 1e-7], radius_1=R, radius_2=R)
        else:
            law.lines(1e-6, radius_1=R, radius_2=R)
    assert_names(exc, rf"\b{field}\b", value)


def test_pasha_normal_k_p_above_k_e_names_both_stiffnesses():
    with pytest.raises(indentdem.ConfigError) as exc:
        PashaNormal(k_e=1.0e5, k_p=2.5e5).trace([0.0], radius_1=R, radius_2=R)
    assert_names(exc, r"\bk_p\b", 2.5e5, 1.0e5)
    assert "k_e" in str(exc.value)


@pytest.mark.parametrize(
    "radii, name, value",
    [
        ((-0.25e-3, R), "radius_1", -0.25e-3),
        ((0.0, R), "radius_1", 0.0),
        ((NAN, R), "radius_1", NAN),
        ((INF, R), "radius_1", INF),
        ((R, -0.25e-3), "radius_2", -0.25e-3),
        ((R, 0.0), "radius_2", 0.0),
        ((R, NAN), "radius_2", NAN),
    ],
)
@pytest.mark.parametrize("method", ["trace", "lines"])
def test_pasha_normal_rejects_an_invalid_radius(radii, name, value, method):
    law = PashaNormal(**PAPER_LAW)
    with pytest.raises(indentdem.ConfigError) as exc:
        if method == "trace":
            law.trace([0.0, 1e-7], radius_1=radii[0], radius_2=radii[1])
        else:
            law.lines(1e-6, radius_1=radii[0], radius_2=radii[1])
    assert_names(exc, name, value)


@pytest.mark.parametrize("bad", [NAN, INF, -INF])
def test_pasha_normal_trace_rejects_non_finite_overlaps_naming_the_index(bad):
    path = [0.0, 1e-7, bad, 0.0]
    with pytest.raises(indentdem.ConfigError) as exc:
        PashaNormal(**PAPER_LAW).trace(path, radius_1=R, radius_2=R)
    assert_names(exc, r"overlaps\[2\]", bad)


def test_pasha_normal_trace_rejects_two_dimensional_overlaps_naming_the_shape():
    with pytest.raises(indentdem.ConfigError) as exc:
        PashaNormal(**PAPER_LAW).trace(np.zeros((3, 2)), radius_1=R, radius_2=R)
    assert_names(exc, "overlaps", 3, 2)


@pytest.mark.parametrize("delta_max", [NAN, INF, -1.0e-6])
def test_pasha_normal_lines_rejects_an_impossible_delta_max(delta_max):
    """δ_max is the largest overlap a contact has reached since it was created at δ ≥ 0, so
    it is finite and ≥ 0; anything else has no lines."""
    with pytest.raises(indentdem.ConfigError) as exc:
        PashaNormal(**PAPER_LAW).lines(delta_max, radius_1=R, radius_2=R)
    assert_names(exc, "delta_max", delta_max)


# ----- Simulation builder ---------------------------------------------------------------

INTER = Interaction(k_e=1.0e6, k_p=1.0e5)
WALL = WallMaterial(stiffness=8.0e6)
BOX = ((-0.01, -0.01, -0.01), (0.01, 0.01, 0.01))


def build(**overrides) -> Simulation:
    """Five 1 mm spheres on the x axis, 1 mm apart (gaps of 0.5 mm), in a 2 cm box."""
    kw = dict(
        positions=[[k * 1.5e-3, 0.0, 0.0] for k in range(5)],
        radii=0.5e-3,
        density=2500.0,
        interactions=INTER,
        dt=1.0e-7,
        domain=BOX,
    )
    kw.update(overrides)
    return Simulation(**kw)


def test_the_reference_build_is_valid():
    assert build().n_particles == 5


@pytest.mark.parametrize(
    "positions", [np.zeros((5, 2)), np.zeros((5, 4)), np.zeros(15), np.zeros((0, 3))],
    ids=["N_by_2", "N_by_4", "flat", "no_particles"],
)
def test_positions_of_the_wrong_shape_are_rejected(positions):
    with pytest.raises(indentdem.ConfigError) as exc:
        build(positions=positions)
    assert_names(exc, "positions", *([] if positions.size == 0 else [positions.shape[-1]]))


@pytest.mark.parametrize("bad", [NAN, INF])
def test_non_finite_positions_are_rejected_naming_the_particle(bad):
    x = np.array([[k * 1.5e-3, 0.0, 0.0] for k in range(5)])
    x[3, 1] = bad
    with pytest.raises(indentdem.ConfigError) as exc:
        build(positions=x)
    assert_names(exc, r"positions\[3\]", bad)


@pytest.mark.parametrize("bad", [0.0, -0.25e-3, NAN, INF])
def test_invalid_radius_is_rejected_naming_the_particle(bad):
    radii = np.full(5, 0.5e-3)
    radii[2] = bad
    with pytest.raises(indentdem.ConfigError) as exc:
        build(radii=radii)
    assert_names(exc, r"radii\[2\]", bad)


def test_radii_of_the_wrong_length_are_rejected():
    with pytest.raises(indentdem.ConfigError) as exc:
        build(radii=np.full(4, 0.5e-3))
    assert_names(exc, "radii", 4)


@pytest.mark.parametrize("bad", [0.0, -2.5e-6, NAN])
def test_invalid_mass_is_rejected_naming_the_particle(bad):
    masses = np.full(5, 1.3e-6)
    masses[4] = bad
    with pytest.raises(indentdem.ConfigError) as exc:
        build(masses=masses, density=None)
    assert_names(exc, r"masses\[4\]", bad)


def test_masses_of_the_wrong_length_are_rejected():
    with pytest.raises(indentdem.ConfigError) as exc:
        build(masses=np.full(3, 1.3e-6), density=None)
    assert_names(exc, "masses", 3)


def test_neither_masses_nor_density_is_rejected():
    with pytest.raises(indentdem.ConfigError) as exc:
        build(density=None)
    assert_names(exc, "masses")
    assert "density" in str(exc.value)


@pytest.mark.parametrize("bad", [0.0, -2500.0, NAN, INF])
def test_invalid_density_is_rejected(bad):
    with pytest.raises(indentdem.ConfigError) as exc:
        build(density=bad)
    assert_names(exc, "density", bad)


@pytest.mark.parametrize("bad", [0.0, -2.5e-12, NAN])
def test_invalid_inertia_is_rejected_naming_the_particle(bad):
    inertias = np.full(5, 1.3e-13)
    inertias[1] = bad
    with pytest.raises(indentdem.ConfigError) as exc:
        build(inertias=inertias)
    assert_names(exc, r"inertias\[1\]", bad)


@pytest.mark.parametrize("field", ["velocities", "angular_velocities"])
def test_non_finite_or_misshapen_velocities_are_rejected(field):
    v = np.zeros((5, 3))
    v[3, 2] = NAN
    with pytest.raises(indentdem.ConfigError) as exc:
        build(**{field: v})
    assert_names(exc, rf"{field}\[3\]", NAN)
    with pytest.raises(indentdem.ConfigError) as exc:
        build(**{field: np.zeros((5, 2))})
    assert_names(exc, field, 2)


def test_material_id_beyond_the_interaction_table_is_rejected_naming_it():
    """Only material 0 has an interaction; a particle of material 5 is an error about that
    particle's material id, not about some other pair."""
    with pytest.raises(indentdem.ConfigError) as exc:
        build(materials=[0, 0, 0, 5, 0])
    assert_names(exc, "materials", 5)


@pytest.mark.parametrize("bad", [-1, 1.5])
def test_material_id_that_is_not_a_non_negative_integer_is_rejected_naming_it(bad):
    with pytest.raises(indentdem.ConfigError) as exc:
        build(materials=[0, 0, bad, 0, 0])
    assert_names(exc, "materials", bad)


def test_missing_interaction_pair_is_rejected_naming_the_pair():
    table = {(0, 0): INTER, (1, 1): INTER}
    with pytest.raises(indentdem.ConfigError) as exc:
        build(materials=[0, 1, 0, 1, 0], interactions=table)
    assert_names(exc, r"interaction\[0, ?1\]|interaction\[1, ?0\]")
    assert "missing" in str(exc.value)


@pytest.mark.parametrize(
    "field, value",
    [
        ("restitution", 0.0), ("restitution", -0.5), ("restitution", 1.5), ("restitution", NAN),
        ("mu", -0.25), ("mu", NAN), ("mu_r", -0.25), ("mu_r", INF),
        ("k_e", -1.0e6), ("k_p", 0.0), ("k_p", 2.5e6), ("k_cp", -2.5), ("surface_energy", -2.5),
        ("k_t", 0.0), ("k_t", -1.0e6),
    ],
)
def test_invalid_interaction_parameter_is_rejected(field, value):
    inter = Interaction(**{"k_e": 1.0e6, "k_p": 1.0e5, field: value})
    with pytest.raises(indentdem.ConfigError) as exc:
        build(interactions=inter)
    assert_names(exc, rf"\b{field}\b", value)


@pytest.mark.parametrize("bad", [0.0, -1.0e-7, NAN, INF])
def test_invalid_time_step_is_rejected(bad):
    with pytest.raises(indentdem.ConfigError) as exc:
        build(dt=bad)
    assert_names(exc, r"\bdt\b", bad)
    sim = build()
    with pytest.raises(indentdem.ConfigError) as exc:
        sim.dt = bad
    assert_names(exc, r"\bdt\b", bad)
    assert sim.dt == 1.0e-7, "a refused time step leaves the old one"


@pytest.mark.parametrize("bad", [0.0, -1.0e-4, NAN])
def test_invalid_skin_is_rejected(bad):
    with pytest.raises(indentdem.ConfigError) as exc:
        build(skin=bad)
    assert_names(exc, "skin", bad)


@pytest.mark.parametrize(
    "hi",
    [(0.01, 0.01, -0.01), (-0.02, 0.01, 0.01), (0.01, -0.015, 0.01)],
    ids=["hi_z_equals_lo_z", "hi_x_below_lo_x", "hi_y_below_lo_y"],
)
def test_domain_whose_upper_corner_is_not_above_the_lower_is_rejected(hi):
    with pytest.raises(indentdem.ConfigError) as exc:
        build(domain=((-0.01, -0.01, -0.01), hi), positions=[[0.0, 0.0, 0.0]])
    assert_names(exc, "domain", *hi)


def test_particle_outside_the_domain_is_rejected_naming_it():
    x = np.array([[k * 1.5e-3, 0.0, 0.0] for k in range(5)])
    x[4] = (0.0, 0.0, 0.0125)
    with pytest.raises(indentdem.ConfigError) as exc:
        build(positions=x)
    assert_names(exc, r"positions\[4\]", 0.0125)
    assert "domain" in str(exc.value)


def test_non_finite_gravity_is_rejected():
    with pytest.raises(indentdem.ConfigError) as exc:
        build(gravity=(0.0, 0.0, NAN))
    assert_names(exc, "gravity", NAN)


def test_overlapping_particles_at_build_time_name_both_ids():
    x = np.array([[k * 1.5e-3, 0.0, 0.0] for k in range(5)])
    x[4] = x[2] + (0.0, 0.8e-3, 0.0)  # 0.2 mm into particle 2, clear of 1 and 3
    with pytest.raises(indentdem.OverlapError) as exc:
        build(positions=x)
    assert isinstance(exc.value, indentdem.ConfigError)
    ids = {int(t) for t in _INTEGER.findall(str(exc.value))}
    assert {2, 4} <= ids, str(exc.value)
    assert not ids & {0, 1, 3}, str(exc.value)


# ----- walls ----------------------------------------------------------------------------


@pytest.mark.parametrize("normal", [(0.0, 0.0, 0.0), (0.0, NAN, 1.0)])
def test_plane_with_a_zero_or_non_finite_normal_is_rejected(normal):
    sim = build()
    with pytest.raises(indentdem.ConfigError) as exc:
        sim.add_plane("base", point=(0.0, 0.0, -0.005), normal=normal, material=WALL)
    assert_names(exc, "normal", *normal)
    assert "base" in str(exc.value)
    assert sim.n_walls == 0, "a refused wall is not added"


@pytest.mark.parametrize("radius", [0.0, -0.0125, NAN])
@pytest.mark.parametrize("kind", ["cylinder", "sphere"])
def test_curved_wall_with_a_non_positive_radius_is_rejected(kind, radius):
    sim = build()
    add = sim.add_cylinder if kind == "cylinder" else sim.add_sphere
    with pytest.raises(indentdem.ConfigError) as exc:
        add("shell", center=(0.0, 0.0, 0.0), radius=radius, material=WALL)
    assert_names(exc, "radius", radius)
    assert "shell" in str(exc.value)
    assert sim.n_walls == 0


def test_wall_point_with_the_wrong_number_of_components_is_rejected():
    sim = build()
    with pytest.raises(indentdem.ConfigError) as exc:
        sim.add_plane("base", point=(0.0, -0.005), normal=(0.0, 0.0, 1.0), material=WALL)
    assert_names(exc, "point")
    assert sim.n_walls == 0


@pytest.mark.parametrize(
    "field, value",
    [
        ("stiffness", 0.0), ("stiffness", -8.0e6), ("stiffness", NAN),
        ("restitution", 0.0), ("restitution", 1.5),
        ("mu", -0.25), ("mu_r", -0.25), ("mu_r", NAN),
    ],
)
def test_invalid_wall_material_is_rejected(field, value):
    sim = build()
    material = WallMaterial(**{"stiffness": 8.0e6, field: value})
    with pytest.raises(indentdem.ConfigError) as exc:
        sim.add_plane("base", point=(0.0, 0.0, -0.005), normal=(0.0, 0.0, 1.0), material=material)
    assert_names(exc, rf"\b{field}\b", value)
    assert "base" in str(exc.value)
    assert sim.n_walls == 0


@pytest.mark.parametrize(
    "kind, kwargs, culprit",
    [
        # The plane x = 5.8 mm, particles on its −x side: only particle 4 (x = 6 mm) is cut.
        ("plane", dict(point=(5.8e-3, 0.0, 0.0), normal=(-1.0, 0.0, 0.0)), 4),
        # A die around x = 3.1 mm of radius 3.45 mm: only particle 0 (x = 0) sticks out.
        ("cylinder", dict(center=(3.1e-3, 0.0, 0.0), radius=3.45e-3), 0),
        # A sphere 0.9 mm above particle 3 (x = 4.5 mm) with radius 0.5 mm cuts only it.
        ("sphere", dict(center=(4.5e-3, 0.0, 0.9e-3), radius=0.5e-3), 3),
    ],
)
def test_wall_added_through_a_particle_names_that_particle(kind, kwargs, culprit):
    sim = build()
    add = {"plane": sim.add_plane, "cylinder": sim.add_cylinder, "sphere": sim.add_sphere}[kind]
    with pytest.raises(indentdem.OverlapError) as exc:
        add("intruder", material=WALL, **kwargs)
    assert isinstance(exc.value, indentdem.ConfigError)
    ids = {int(t) for t in _INTEGER.findall(str(exc.value))}
    assert culprit in ids, str(exc.value)
    assert not ids & ({0, 1, 2, 3, 4} - {culprit}), str(exc.value)
    assert "intruder" in str(exc.value)
    assert sim.n_walls == 0, "a refused wall is not added"


def test_enabling_a_wall_that_cuts_a_particle_names_the_particle():
    sim = build()
    wid = sim.add_plane("lid", point=(0.0, 0.0, 0.2e-3), normal=(0.0, 0.0, -1.0), material=WALL, enabled=False)
    with pytest.raises(indentdem.OverlapError) as exc:
        sim.set_wall_enabled(wid, True)
    assert "lid" in str(exc.value)
    assert not sim.wall(wid).enabled


def test_negative_step_count_is_rejected():
    sim = build()
    with pytest.raises(indentdem.ConfigError) as exc:
        sim.step(-3)
    assert_names(exc, r"\bn\b|steps", -3)
    assert sim.step_count == 0


def test_unknown_wall_id_is_rejected_naming_it():
    sim = build()
    with pytest.raises(indentdem.ConfigError) as exc:
        sim.wall(7)
    assert_names(exc, "wall", 7)
