"""`PashaNormal.trace` and `.lines` reproduce the numbered cases of CONTACT-MODEL.md
(two 1 mm spheres, R* = 0.25 mm, the paper's parameters, no damping)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from indentdem.contact import PashaNormal

R = 0.5e-3  # m, both spheres
K_E, K_P, K_CP, GAMMA = 1.0e6, 1.0e5, 1.0e4, 2.0
UM, NM, MN = 1.0e-6, 1.0e-9, 1.0e-3  # µm, nm, mN


def trace(law, path):
    return law.trace(np.asarray(path, dtype=float), radius_1=R, radius_2=R)


def test_case_1_first_touch_snaps_in_at_minus_eight_ninths_of_the_jkr_pull_off(paper_normal):
    f = trace(paper_normal, [0.0])
    assert f[0] == pytest.approx(-2.0944 * MN, abs=0.00005 * MN)
    f_ce = 1.5 * math.pi * 0.25e-3 * GAMMA
    assert paper_normal.lines(0.0, radius_1=R, radius_2=R)["f_ce"] == pytest.approx(f_ce, rel=1e-12)
    assert f[0] == pytest.approx(-8.0 / 9.0 * f_ce, rel=1e-12)


def test_case_2_loading_to_one_micron_reaches_f_max(paper_normal):
    path = np.linspace(0.0, 1.0 * UM, 101)
    f = trace(paper_normal, path)
    assert f[-1] == pytest.approx(97.906 * MN, abs=0.0005 * MN)
    # The whole way up is the plastic line k_p·δ − (8/9)·f_ce.
    np.testing.assert_allclose(f, K_P * path - 2.0944e-3, atol=1e-7)
    assert paper_normal.lines(1.0 * UM, radius_1=R, radius_2=R)["f_max"] == pytest.approx(f[-1], rel=1e-12)


def test_case_3_unloading_lines_and_detachment_at_five_ninths_of_f_cp(paper_normal):
    lines = paper_normal.lines(1.0 * UM, radius_1=R, radius_2=R)
    assert lines["delta_p"] == pytest.approx(0.9020944 * UM, abs=0.00000005 * UM)
    assert lines["f_cp"] == pytest.approx(11.37714 * MN, abs=0.000005 * MN)
    assert lines["delta_cp"] == pytest.approx(0.8907173 * UM, abs=0.00000005 * UM)
    assert lines["delta_fp"] == pytest.approx(0.8856608 * UM, abs=0.00000005 * UM)
    # Along a load–unload path: zero force at δ_p, −f_cp at δ_cp, −(5/9)·f_cp at δ_fp, 0 below.
    path = [0.0, 0.5 * UM, 1.0 * UM, lines["delta_p"], lines["delta_cp"], lines["delta_fp"],
            lines["delta_fp"] - 1e-3 * NM]
    f = trace(paper_normal, path)
    assert f[3] == pytest.approx(0.0, abs=1e-12)
    assert f[4] == pytest.approx(-lines["f_cp"], rel=1e-9)
    assert f[5] == pytest.approx(-6.3206 * MN, abs=0.00005 * MN)
    assert f[5] == pytest.approx(-5.0 / 9.0 * lines["f_cp"], rel=1e-9)
    assert f[6] == 0.0


def test_case_4_reloading_retraces_the_elastic_line_then_joins_the_plastic_line(paper_normal):
    up = np.linspace(0.0, 1.0 * UM, 51)
    down = np.linspace(1.0 * UM, 0.9 * UM, 21)
    back = np.linspace(0.9 * UM, 1.0 * UM, 21)
    beyond = np.linspace(1.0 * UM, 1.2 * UM, 21)
    f = trace(paper_normal, np.concatenate([up, down, back, beyond]))
    f_down = f[51:72]
    f_back = f[72:93]
    f_beyond = f[93:]
    np.testing.assert_allclose(f_back, f_down[::-1], rtol=1e-9, atol=1e-12)
    delta_p = paper_normal.lines(1.0 * UM, radius_1=R, radius_2=R)["delta_p"]
    np.testing.assert_allclose(f_down, K_E * (down - delta_p), rtol=1e-9)
    np.testing.assert_allclose(f_beyond, K_P * beyond - 2.0944e-3, atol=1e-7)


def test_case_5_work_of_a_load_unload_cycle_equals_the_area_between_the_branches(paper_normal):
    l = paper_normal.lines(1.0 * UM, radius_1=R, radius_2=R)
    d_max, d_p, f_cp, d_cp, d_fp, f_ce = (1.0 * UM, l["delta_p"], l["f_cp"], l["delta_cp"], l["delta_fp"], l["f_ce"])
    n = 200_001
    load = np.linspace(0.0, d_max, n)
    unload = np.linspace(d_max, d_fp, n)
    f_load = trace(paper_normal, load)
    f_unload = trace(paper_normal, np.concatenate([load, unload]))[n:]
    work = np.trapezoid(f_load, load) + np.trapezoid(f_unload, unload)  # ∮ f dδ along the path
    w_load = 0.5 * K_P * d_max**2 - 8.0 / 9.0 * f_ce * d_max
    w_elastic = 0.5 * K_E * ((d_max - d_p) ** 2 - (d_cp - d_p) ** 2)
    w_adhesive = -f_cp * (d_cp - d_fp) + 0.5 * K_E * (d_cp - d_fp) ** 2
    dissipated = w_load - (w_elastic + w_adhesive)
    assert dissipated > 0
    assert work == pytest.approx(dissipated, rel=1e-6)


def test_case_6_a_contact_that_never_loaded_detaches_at_a_gap(paper_normal):
    l = paper_normal.lines(0.0, radius_1=R, radius_2=R)
    assert l["delta_p"] == pytest.approx(2.094395 * NM, abs=0.0000005 * NM)
    assert l["f_cp"] == pytest.approx(2.377138 * MN, abs=0.0000005 * MN)
    assert l["delta_cp"] == pytest.approx(-0.2827433 * NM, abs=0.00000005 * NM)
    assert l["delta_fp"] == pytest.approx(-1.339249 * NM, abs=0.0000005 * NM)
    path = [0.0, l["delta_cp"], l["delta_fp"], l["delta_fp"] - 1e-6 * NM, -0.5 * NM, -0.1 * NM]
    f = trace(paper_normal, path)
    assert f[0] == pytest.approx(-2.0944 * MN, abs=0.00005 * MN)
    assert f[1] == pytest.approx(-l["f_cp"], rel=1e-9)
    assert f[2] == pytest.approx(-5.0 / 9.0 * l["f_cp"], rel=1e-9)
    # Below δ_fp < 0 the record is deleted: no force, and none on approach until δ ≥ 0.
    np.testing.assert_array_equal(f[3:], 0.0)


def test_case_7_force_is_continuous_except_at_snap_in_and_detachment(paper_normal):
    h = 0.5 * NM
    up = np.arange(0.0, 1.0 * UM, h)
    down = np.arange(1.0 * UM, 0.85 * UM, -h)
    path = np.concatenate([up, down])
    f = trace(paper_normal, path)
    jumps = np.abs(np.diff(f))
    d_fp = paper_normal.lines(1.0 * UM, radius_1=R, radius_2=R)["delta_fp"]
    crossing = len(up) + int(np.flatnonzero(down < d_fp)[0]) - 1  # the step that crosses δ_fp
    smooth = np.delete(jumps, crossing)
    assert smooth.max() <= K_E * h * (1 + 1e-6), "no jump larger than k_e·Δδ away from δ_fp"
    assert jumps[crossing] > 6.0 * MN, "the force drops from −(5/9)·f_cp to 0 at δ_fp"
    assert f[0] < -2.0 * MN, "snap-in at first touch"


def test_trace_returns_a_float64_array_of_the_input_length(paper_normal):
    for path in ([0.0, 1e-7, 2e-7], np.zeros(1), np.linspace(-1e-9, 1e-6, 1000)):
        f = paper_normal.trace(path, radius_1=R, radius_2=R)
        assert isinstance(f, np.ndarray)
        assert f.dtype == np.float64
        assert f.shape == (len(path),)


def test_trace_of_a_path_that_never_touches_is_zero(paper_normal):
    path = np.linspace(-1.0 * UM, -1e-3 * NM, 500)
    f = paper_normal.trace(path, radius_1=R, radius_2=R)
    np.testing.assert_array_equal(f, 0.0)


def test_flat_surface_uses_the_sphere_radius_as_reduced_radius():
    law = PashaNormal(k_e=K_E, k_p=K_P, k_cp=K_CP, surface_energy=GAMMA)
    f = law.trace([0.0], radius_1=R, radius_2=math.inf)
    assert f[0] == pytest.approx(-8.0 / 9.0 * 1.5 * math.pi * R * GAMMA, rel=1e-12)


def test_trace_does_not_depend_on_the_order_of_the_radii():
    law = PashaNormal(k_e=K_E, k_p=K_P, k_cp=K_CP, surface_energy=GAMMA)
    path = np.linspace(0.0, 1e-6, 11)
    np.testing.assert_array_equal(law.trace(path, radius_1=0.4e-3, radius_2=0.6e-3),
                                  law.trace(path, radius_1=0.6e-3, radius_2=0.4e-3))
