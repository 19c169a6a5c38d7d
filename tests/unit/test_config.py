"""The study's configuration (``indentdem.config``): the ``paper`` preset holds SPEC §1,
presets and overrides resolve in order (paper, preset, file, ``--set``), every bad input
raises :class:`~indentdem.errors.ConfigError` naming the key path, the value and what is
allowed, and ``indentdem config show`` prints the resolved TOML."""

from __future__ import annotations

import copy
import math
import re
import signal

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from indentdem.cli import main
from indentdem.config import (
    StudyConfig,
    differences,
    load_config,
    load_resolved,
    parse_toml,
    preset_text,
    validate,
)
from indentdem.errors import ConfigError

#: The 14 dimensionless strain rates of SPEC §1.
SPEC_GAMMA_STAR = [0.0115, 0.023, 0.058, 0.115, 0.23, 0.46, 0.69, 0.92, 1.15, 1.73, 2.30, 3.45, 4.6, 6.5]
#: The paper's Table 1 (SPEC §1): diameters [m] and number frequencies [%].
TABLE1_DIAMETERS_M = [0.724e-3, 0.814e-3, 0.896e-3, 1.000e-3, 1.104e-3, 1.188e-3, 1.278e-3]
TABLE1_FREQUENCIES = [3.87, 11.31, 21.14, 27.92, 20.99, 11.02, 3.76]


def paper_dict() -> dict:
    return parse_toml(preset_text("paper"), "preset 'paper'")


def leaves(d, prefix=()):
    """Paths (tuples of keys) of every non-table value of a parsed TOML document."""
    for k, v in d.items():
        if isinstance(v, dict):
            yield from leaves(v, prefix + (k,))
        else:
            yield prefix + (k,)


def names_key(message: str, path: str) -> bool:
    """Whether ``message`` names ``path``: dotted (``indent.zeta``) or, for a check that
    spans a section's keys, as ``section: key`` on one line."""
    if path in message:
        return True
    parent, _, leaf = path.rpartition(".")
    return any(line.strip().startswith(f"{parent}: ") and leaf in line for line in message.splitlines())


@pytest.fixture
def write(tmp_path):
    """Factory: write TOML text to a file in tmp_path, return its path."""

    def _write(text: str, name: str = "user.toml"):
        p = tmp_path / name
        p.write_text(text)
        return p

    return _write


@pytest.fixture
def runner():
    """A click runner; restores the SIGTERM handler the CLI's error wrapper installs."""
    before = signal.getsignal(signal.SIGTERM)
    yield CliRunner()
    signal.signal(signal.SIGTERM, before)


# ----- 1. the paper preset -----------------------------------------------------------


def test_paper_preset_holds_spec_section_1():
    cfg = load_config()
    assert cfg.name == "paper"
    p = cfg.particles
    assert (p.count, p.density_kg_m3, p.poisson_ratio) == (29000, 2500.0, 0.25)
    assert p.size_distribution.diameters_m == TABLE1_DIAMETERS_M
    assert p.size_distribution.frequencies_percent == TABLE1_FREQUENCIES
    i = cfg.interaction
    assert (i.k_e_N_m, i.k_p_N_m, i.k_cp_N_m) == (1.0e6, 1.0e5, 1.0e4)
    assert (i.surface_energy_J_m2, i.mu, i.mu_r, i.restitution) == (2.0, 0.15, 0.01, 0.5)
    assert i.k_t_N_m is None  # k_t = k_e
    w = cfg.walls
    assert (w.stiffness_N_m, w.restitution, w.mu, w.mu_r, w.density_kg_m3) == (8.0e6, 0.3, 0.0, 0.0, 7800.0)
    assert cfg.die.diameter_m == 0.045
    c = cfg.consolidate
    assert c.enabled and (c.speed_m_s, c.target_stress_Pa) == (0.0192, 1.0e4)
    ind = cfg.indent
    assert ind.diameter_m == 0.016 and cfg.indenter_radius == 0.008
    assert ind.gamma_star == SPEC_GAMMA_STAR
    assert (cfg.settle.zeta, c.zeta, ind.zeta) == (1.0, 1.0, 0.5)
    assert (cfg.timestep_study.gamma_star, cfg.timestep_study.zeta) == (2.30, [0.01, 0.1, 1.0])
    assert ind.window_h_over_r == [0.1, 0.25]
    assert ind.sample_every_h_over_r == 0.002
    assert ind.bin_size_m == [5.2e-3, 5.2e-3, 4.2e-3]
    assert ind.max_h_over_r == 0.25
    assert cfg.reference_diameter == 1.0e-3


def test_paper_speeds_span_0_009_to_5_15_m_s():
    cfg = load_config("paper")
    assert round(cfg.speed_of(0.0115), 3) == 0.009
    assert round(cfg.speed_of(6.5), 2) == 5.15
    assert round(cfg.speed_of(cfg.timestep_study.gamma_star), 2) == 1.82  # SPEC: v_i ≈ 1.82 m/s


# ----- 2. presets load and round-trip ------------------------------------------------


@pytest.mark.parametrize("preset", ["paper", "smoke", "quick"])
def test_preset_loads_and_round_trips_through_toml(preset, write):
    cfg = load_config(preset)
    assert isinstance(cfg, StudyConfig) and cfg.name == preset
    assert validate(parse_toml(cfg.to_toml(), "x")) == cfg
    assert load_resolved(write(cfg.to_toml(), "config.toml")) == cfg


# ----- 3. overrides ------------------------------------------------------------------


def test_user_file_overrides_one_value_and_keeps_the_rest(write):
    paper = load_config("paper")
    cfg = load_config("paper", write("[indent]\nzeta = 0.25\n"))
    assert cfg.indent.zeta == 0.25
    assert [line.split(":")[0] for line in differences(paper, cfg)] == ["indent.zeta"]


def test_user_file_overrides_the_preset(write):
    cfg = load_config("smoke", write("seed = 5\n"))
    assert cfg.seed == 5 and cfg.name == "smoke" and cfg.particles.count == 300


def test_set_overrides_after_the_file(write):
    cfg = load_config("paper", write("seed = 5\n[indent]\nzeta = 0.25\n"), ["indent.zeta=0.3"])
    assert cfg.indent.zeta == 0.3
    assert cfg.seed == 5


def test_set_accepts_a_toml_list():
    cfg = load_config("paper", None, ["indent.gamma_star=[0.5, 1.0]", "indent.window_h_over_r = [0.1, 0.2]"])
    assert cfg.indent.gamma_star == [0.5, 1.0]
    assert cfg.indent.window_h_over_r == [0.1, 0.2]


# ----- 4. bad input ------------------------------------------------------------------

#: (TOML given in a user file, key path, value as the message shows it, what is allowed)
BAD_FILES = [
    pytest.param('[interaction]\nk_e_N_m = "abc"\n', "interaction.k_e_N_m", "'abc'", "valid number",
                 id="string-for-number"),
    *(
        pytest.param(f"[{path.split('.')[0]}]\n{path.split('.')[1]} = {v}\n", path, f"= {v}", allowed,
                     id=f"{path}={v}")
        for path in ("interaction.k_e_N_m", "die.diameter_m", "consolidate.speed_m_s", "particles.density_kg_m3")
        for v, allowed in (("0", "greater than 0"), ("-1.0", "greater than 0"), ("nan", "finite"), ("inf", "finite"))
    ),
    pytest.param("[indent]\ngamma_star = [0.1, nan]\n", "indent.gamma_star", "nan", "finite", id="gamma-nan"),
    pytest.param("[interaction]\nk_p_N_m = 2.0e6\n", "interaction.k_p_N_m", "2e+06", "must not exceed", id="kp>ke"),
    pytest.param("[interaction]\nrestitution = 0\n", "interaction.restitution", "= 0", "greater than 0",
                 id="restitution-0"),
    pytest.param("[walls]\nrestitution = 1.5\n", "walls.restitution", "= 1.5", "less than or equal to 1",
                 id="restitution-1.5"),
    pytest.param("[particles.size_distribution]\ndiameters_m = [1.0e-3]\n", "particles.size_distribution",
                 "1 diameters_m but 7 frequencies_percent", "one frequency per diameter", id="mismatched-lengths"),
    pytest.param("[particles.size_distribution]\ndiameters_m = []\nfrequencies_percent = []\n",
                 "particles.size_distribution.diameters_m", "= []", "at least 1 item", id="empty-distribution"),
    pytest.param("[particles.size_distribution]\n"
                 "frequencies_percent = [3.87, 11.31, 21.14, 27.92, 20.99, 1.02, 3.76]\n",
                 "particles.size_distribution.frequencies_percent", "90.01", "must sum to 100", id="sum-90-percent"),
    pytest.param("[indent]\ndiameter_m = 0.05\n", "indent.diameter_m", "0.05", "smaller than",
                 id="indenter-wider-than-die"),
    pytest.param("[indent]\nbin_size_m = [0.05, 0.005, 0.004]\n", "indent.bin_size_m", "[0.05, 0.005, 0.004]",
                 "must fit inside the die", id="bin-wider-than-die"),
    pytest.param("[indent]\ngamma_star = [0.1, 0.0]\n", "indent.gamma_star", "[0.1, 0.0]", "must be > 0",
                 id="gamma-zero"),
    pytest.param("[indent]\ngamma_star = [-0.5]\n", "indent.gamma_star", "[-0.5]", "must be > 0",
                 id="gamma-negative"),
    pytest.param("[indent]\nzeta = 1.5\n", "indent.zeta", "= 1.5", "stability limit", id="indent-zeta>1"),
    pytest.param("[settle]\nzeta = 1.01\n", "settle.zeta", "= 1.01", "stability limit", id="settle-zeta>1"),
    pytest.param("[timestep_study]\nzeta = [0.1, 2.0]\n", "timestep_study.zeta.1", "= 2.0", "stability limit",
                 id="timestep-zeta>1"),
    pytest.param("[indent]\nmax_h_over_r = 0.0\n", "indent.max_h_over_r", "= 0.0", "greater than 0", id="max-h-0"),
    pytest.param("[indent]\nmax_h_over_r = 1.2\n", "indent.max_h_over_r", "= 1.2", "less than 1", id="max-h-1.2"),
    pytest.param("[indent]\nwindow_h_over_r = [0.1, 0.3]\n", "indent.window_h_over_r", "[0.1, 0.3]",
                 "hi <= max_h_over_r", id="window-above-max"),
    pytest.param("[indent]\nwindow_h_over_r = [-0.1, 0.2]\n", "indent.window_h_over_r", "[-0.1, 0.2]",
                 "0 <= lo", id="window-below-0"),
    pytest.param("[indent]\nwindow_h_over_r = [0.2, 0.1]\n", "indent.window_h_over_r", "[0.2, 0.1]",
                 "lo < hi", id="window-inverted"),
    pytest.param("[indent]\ndiamter_m = 0.016\n", "indent.diamter_m", "diamter_m", "did you mean 'diameter_m'",
                 id="unknown-key"),
    pytest.param("[indnet]\nzeta = 0.5\n", "indnet", "indnet", "did you mean 'indent'", id="unknown-section"),
]


@pytest.mark.parametrize(("text", "key", "shown", "allowed"), BAD_FILES)
def test_bad_value_raises_config_error_naming_key_value_and_allowed(text, key, shown, allowed, write):
    path = write(text)
    with pytest.raises(ConfigError) as info:
        load_config("paper", path)
    msg = str(info.value)
    assert str(path) in msg, msg
    assert names_key(msg, key), msg
    assert shown in msg, msg
    assert re.search(allowed, msg), msg


def test_malformed_toml_names_source_line_and_column(write):
    path = write("[indent]\nzeta = = 0.5\n")
    with pytest.raises(ConfigError, match=r"malformed TOML.*line 2, column \d+") as info:
        load_config("paper", path)
    assert str(path) in str(info.value)


def test_malformed_set_names_the_assignment():
    with pytest.raises(ConfigError, match=r"--set 'seed'.*key\.path=value"):
        load_config("paper", None, ["seed"])


def test_bad_set_value_names_key_and_value():
    with pytest.raises(ConfigError, match=r"with --set.*\n\s*indent\.zeta = 2: .*stability limit ζ <= 1"):
        load_config("paper", None, ["indent.zeta=2"])


def test_unknown_preset_suggests_the_nearest():
    with pytest.raises(ConfigError, match=r"unknown preset 'smok' \(did you mean 'smoke'\?\): allowed are paper"):
        load_config("smok")


@pytest.mark.parametrize("what", ["missing", "directory"])
def test_unreadable_config_path_names_the_path(what, tmp_path):
    path = tmp_path / "missing.toml" if what == "missing" else tmp_path
    with pytest.raises(ConfigError, match=r"cannot read configuration file") as info:
        load_config("paper", path)
    assert str(path) in str(info.value)
    with pytest.raises(ConfigError, match=r"cannot read configuration file"):
        load_resolved(path)


def test_config_file_not_utf8_raises_config_error(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(b"name = \"caf\xe9\"\n")
    with pytest.raises(ConfigError, match="latin1.toml"):
        load_config("paper", path)


@pytest.mark.parametrize("value", ['"0.045"', "true"])
def test_number_given_as_string_or_boolean_is_refused(value, write):
    with pytest.raises(ConfigError, match=r"die\.diameter_m"):
        load_config("paper", write(f"[die]\ndiameter_m = {value}\n"))


# ----- 5. differences ----------------------------------------------------------------


def test_differences_lists_exactly_the_changed_key_paths():
    data = paper_dict()
    data["seed"] = 2
    data["walls"]["mu"] = 0.1
    data["indent"]["gamma_star"] = [0.5]
    data["particles"]["size_distribution"]["frequencies_percent"] = [4.87, 10.31, 21.14, 27.92, 20.99, 11.02, 3.76]
    a, b = validate(paper_dict()), validate(data)
    assert differences(a, a) == []
    lines = differences(a, b)
    assert sorted(line.split(":")[0] for line in lines) == sorted(
        ["seed", "walls.mu", "indent.gamma_star", "particles.size_distribution.frequencies_percent"]
    )
    assert "seed: 1 -> 2" in lines


def test_differences_of_smoke_from_paper_are_the_keys_smoke_changes():
    paper, smoke = paper_dict(), parse_toml(preset_text("smoke"), "smoke")

    def get(d, path):
        for k in path:
            d = d[k]
        return d

    expected = sorted(".".join(p) for p in leaves(smoke) if get(smoke, p) != get(paper, p))
    got = sorted(line.split(":")[0] for line in differences(load_config("paper"), load_config("smoke")))
    assert got == expected


# ----- 6. the CLI --------------------------------------------------------------------


def test_cli_config_show_prints_the_resolved_toml(runner):
    result = runner.invoke(main, ["config", "show", "--preset", "smoke", "--set", "seed=7"])
    assert result.exit_code == 0, result.output
    data = parse_toml(result.stdout, "stdout")
    assert data["seed"] == 7 and data["name"] == "smoke"
    assert validate(data) == load_config("smoke", None, ["seed=7"])


@pytest.mark.parametrize("args", [["--set", "indent.zeta=2"], ["--set", "seed"], ["--preset", "smok"]])
def test_cli_bad_input_exits_nonzero_with_the_message_and_no_traceback(args, runner):
    result = runner.invoke(main, ["config", "show", *args])
    assert result.exit_code != 0
    assert isinstance(result.exception, SystemExit), result.exception
    assert "error:" in result.output
    assert ("indent.zeta = 2" if "indent.zeta=2" in args else args[-1]) in result.output
    assert "Traceback" not in result.output


def test_cli_config_file_not_utf8_gives_a_clean_error(tmp_path, runner):
    path = tmp_path / "latin1.toml"
    path.write_bytes(b"name = \"caf\xe9\"\n")
    result = runner.invoke(main, ["config", "show", "--config", str(path)])
    assert result.exit_code == 2 and isinstance(result.exception, SystemExit), result.exception
    assert "latin1.toml" in result.output


# ----- 7. any mutation is valid or a ConfigError -------------------------------------

_PAPER = paper_dict()
_LEAF_PATHS = sorted(leaves(_PAPER))
_SCALARS = st.one_of(
    st.integers(), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12), st.booleans()
)
_VALUES = st.one_of(
    st.integers(),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(),
    st.booleans(),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=8),
    st.dictionaries(
        st.text(max_size=12),
        st.recursive(_SCALARS, lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=8), c, max_size=3),
                     max_leaves=6),
        max_size=4,
    ),
)


@settings(max_examples=150, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(_LEAF_PATHS), value=_VALUES)
def test_any_leaf_replaced_by_any_value_validates_or_raises_config_error(path, value):
    data = copy.deepcopy(_PAPER)
    node = data
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    try:
        cfg = validate(data, "mutated")
    except ConfigError as e:
        assert str(e).startswith("mutated: invalid configuration:")
    else:
        assert isinstance(cfg, StudyConfig)
        assert all(math.isfinite(x) for x in cfg.indent.gamma_star)


def test_configuration_reference_in_docs_is_generated_from_the_schema():
    from pathlib import Path

    from indentdem.config import reference_markdown

    doc = Path(__file__).resolve().parents[2] / "docs" / "configuration.md"
    assert doc.read_text() == reference_markdown(), "regenerate: python -m indentdem.config > docs/configuration.md"
