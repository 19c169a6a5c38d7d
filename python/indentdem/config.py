"""The study's configuration: a TOML schema validated with pydantic, and the presets.

A configuration is the ``paper`` preset (SPEC §1) with any value overridden: by a
preset (``quick``, ``smoke``), a user's TOML file, and ``key=value`` settings, in that
order. Every key carries its unit in its name (``_m``, ``_m_s``, ``_Pa``, ``_N_m``, …);
keys without a unit are dimensionless. Unknown keys and bad values raise
:class:`~indentdem.errors.ConfigError` naming the key path, the value and what is allowed.
"""

from __future__ import annotations

import copy
import difflib
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w
from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, model_validator

from indentdem.errors import ConfigError
from indentdem.materials import Interaction, SizeDistribution, WallMaterial

PRESETS = ("paper", "quick", "smoke")
#: Tolerance on the sum of the size distribution's frequencies [%].
FREQUENCY_SUM_TOLERANCE_PERCENT = 1.0
#: Largest time-step factor ζ accepted (the paper's Eq 12 uses ζ ≤ 1).
ZETA_LIMIT = 1.0



def _stable_zeta(z: float) -> float:
    if not z <= ZETA_LIMIT:
        raise ValueError(
            f"ζ = {z:g} is above the stability limit ζ <= {ZETA_LIMIT:g} (Δt = ζ·sqrt(m*/k*), paper Eqs 12–15; "
            "larger steps make the stiffest contacts unstable)"
        )
    return z


#: A time-step factor: in (0, ZETA_LIMIT].
Zeta = Annotated[float, Field(gt=0), AfterValidator(_stable_zeta)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, strict=True)


class SizeDistributionConfig(_Model):
    """Discrete size distribution by number."""

    diameters_m: list[float] = Field(min_length=1, description="particle diameters [m]")
    frequencies_percent: list[float] = Field(min_length=1, description="number frequencies [%], summing to 100")

    @model_validator(mode="after")
    def _check(self) -> SizeDistributionConfig:
        if len(self.diameters_m) != len(self.frequencies_percent):
            raise ValueError(
                f"{len(self.diameters_m)} diameters_m but {len(self.frequencies_percent)} frequencies_percent: "
                "give one frequency per diameter"
            )
        if any(not d > 0 for d in self.diameters_m):
            raise ValueError(f"diameters_m = {self.diameters_m}: every diameter must be > 0 m")
        if any(not f >= 0 for f in self.frequencies_percent):
            raise ValueError(f"frequencies_percent = {self.frequencies_percent}: frequencies must be >= 0")
        total = sum(self.frequencies_percent)
        if abs(total - 100.0) > FREQUENCY_SUM_TOLERANCE_PERCENT:
            raise ValueError(
                f"frequencies_percent sum to {total:g} %: must sum to 100 % within "
                f"{FREQUENCY_SUM_TOLERANCE_PERCENT:g} % (they are normalised when used)"
            )
        return self

    def to_distribution(self) -> SizeDistribution:
        return SizeDistribution(tuple(self.diameters_m), tuple(self.frequencies_percent))


class ParticlesConfig(_Model):
    """The particles (spheres)."""

    count: int = Field(ge=1, description="number of particles")
    density_kg_m3: float = Field(gt=0, description="particle density [kg/m³]")
    poisson_ratio: float = Field(ge=-1.0, lt=0.5, description="Poisson ratio [-] (unused by the linear model)")
    size_distribution: SizeDistributionConfig


class InteractionConfig(_Model):
    """Particle–particle contact law (SPEC §2)."""

    k_e_N_m: float = Field(gt=0, description="elastic (unloading) stiffness k_e [N/m]")
    k_p_N_m: float = Field(gt=0, description="plastic (loading) stiffness k_p [N/m], <= k_e")
    k_cp_N_m: float = Field(ge=0, description="plastic-adhesive stiffness k_cp [N/m]")
    surface_energy_J_m2: float = Field(ge=0, description="interface energy Γ [J/m²]")
    mu: float = Field(ge=0, description="sliding friction coefficient [-]")
    mu_r: float = Field(ge=0, description="rolling friction coefficient [-]")
    restitution: float = Field(gt=0, le=1, description="coefficient of restitution e, in (0, 1]")
    k_t_N_m: float | None = Field(default=None, gt=0, description="tangential stiffness [N/m]; default k_e")

    @model_validator(mode="after")
    def _check(self) -> InteractionConfig:
        if self.k_p_N_m > self.k_e_N_m:
            raise ValueError(
                f"k_p_N_m = {self.k_p_N_m:g} exceeds k_e_N_m = {self.k_e_N_m:g}: the plastic loading stiffness "
                "must not exceed the elastic one (0 < k_p <= k_e)"
            )
        return self

    def to_interaction(self) -> Interaction:
        return Interaction(
            k_e=self.k_e_N_m, k_p=self.k_p_N_m, k_cp=self.k_cp_N_m, surface_energy=self.surface_energy_J_m2,
            mu=self.mu, mu_r=self.mu_r, restitution=self.restitution, k_t=self.k_t_N_m,
        )


class WallsConfig(_Model):
    """All walls (base, die, piston, indenter): elastic, non-adhesive (SPEC §2.5)."""

    stiffness_N_m: float = Field(gt=0, description="wall stiffness k_wall [N/m]")
    restitution: float = Field(gt=0, le=1, description="particle–wall restitution e, in (0, 1]")
    mu: float = Field(ge=0, description="particle–wall sliding friction [-]")
    mu_r: float = Field(ge=0, description="particle–wall rolling friction [-]")
    density_kg_m3: float = Field(gt=0, description="wall density [kg/m³] (walls are kinematic; recorded only)")

    def to_material(self) -> WallMaterial:
        return WallMaterial(stiffness=self.stiffness_N_m, restitution=self.restitution, mu=self.mu, mu_r=self.mu_r)


class DieConfig(_Model):
    """The die: a vertical cylinder with a flat base at z = 0."""

    diameter_m: float = Field(gt=0, description="inner diameter of the die [m]")
    height_m: float = Field(default=0.1, gt=0, description="height of the die [m]; the generated column must fit")


class GenerateConfig(_Model):
    """Stage 1: the loose column the particles start in."""

    packing_fraction: float = Field(
        gt=0, le=0.3,
        description="packing fraction of the generated column, <= 0.3; it sets the column's height, and so how far "
        "the particles fall, which changes the prepared bed's hardness",
    )


class SettleConfig(_Model):
    """Stage 2: settling under gravity until at rest (also used for the relaxation after consolidation)."""

    zeta: Zeta = Field(description="time-step factor ζ (Δt = ζ·sqrt(m*/k*)) while settling, in (0, 1]")
    ke_per_particle_J: float = Field(gt=0, description="at rest: kinetic energy per particle below this [J]")
    max_speed_m_s: float = Field(gt=0, description="at rest: largest particle speed below this [m/s]")
    max_time_s: float = Field(gt=0, description="give up (error) if not at rest after this simulated time [s]")


class ConsolidateConfig(_Model):
    """Stage 3: the piston pre-consolidation."""

    enabled: bool = Field(description="pre-consolidate with the piston")
    speed_m_s: float = Field(gt=0, description="piston speed, down and up [m/s]")
    target_stress_Pa: float = Field(gt=0, description="mean vertical stress on the piston that ends loading [Pa]")
    window_s: float = Field(gt=0, description="averaging window of the piston force [s]")
    start_gap_m: float = Field(gt=0, description="initial gap between the piston and the highest particle [m]")
    zeta: Zeta = Field(description="time-step factor ζ during consolidation and relaxation, in (0, 1]")


class IndentConfig(_Model):
    """Stage 4: the indentation sweep and its measurements."""

    diameter_m: float = Field(gt=0, description="indenter diameter d [m]")
    gamma_star: list[float] = Field(min_length=1, description="dimensionless strain rates γ* of the sweep")
    reference_diameter_m: float | None = Field(
        default=None, gt=0, description="d_p of γ* = (v/r_i)·sqrt(d_p/g) [m]; default the number-mean diameter"
    )
    zeta: Zeta = Field(description="time-step factor ζ of the sweep, in (0, 1]")
    max_h_over_r: float = Field(gt=0, lt=1, description="final dimensionless penetration h/r_i, in (0, 1)")
    start_gap_m: float = Field(gt=0, description="initial gap between the indenter and the bed [m]")
    sample_every_h_over_r: float = Field(gt=0, description="sampling interval in h/r_i")
    window_h_over_r: list[float] = Field(min_length=2, max_length=2, description="statistics window [lo, hi] in h/r_i")
    bin_size_m: list[float] = Field(min_length=3, max_length=3, description="stress bin edges (x, y, z) [m]")

    @model_validator(mode="after")
    def _check(self) -> IndentConfig:
        if any(not g > 0 for g in self.gamma_star):
            raise ValueError(f"gamma_star = {self.gamma_star}: every strain rate (and so speed) must be > 0")
        lo, hi = self.window_h_over_r
        if not (0 <= lo < hi <= self.max_h_over_r):
            raise ValueError(
                f"window_h_over_r = [{lo:g}, {hi:g}]: needs 0 <= lo < hi <= max_h_over_r = {self.max_h_over_r:g}"
            )
        if self.sample_every_h_over_r >= hi - lo:
            raise ValueError(
                f"sample_every_h_over_r = {self.sample_every_h_over_r:g}: must be smaller than the statistics "
                f"window ({hi - lo:g}) so that it holds samples"
            )
        if any(not s > 0 for s in self.bin_size_m):
            raise ValueError(f"bin_size_m = {list(self.bin_size_m)}: every edge must be > 0 m")
        return self


class TimestepStudyConfig(_Model):
    """The time-step study (paper Fig 7): extra runs at one rate with other ζ."""

    gamma_star: float = Field(gt=0, description="strain rate of the time-step study")
    zeta: list[Zeta] = Field(description="time-step factors ζ run at that rate (besides the sweep's), each in (0, 1]")


class EngineConfig(_Model):
    """Engine settings that do not change the physics."""

    skin_m: float = Field(gt=0, description="neighbour-list skin [m]")
    sort_every: int = Field(ge=0, description="spatially re-sort particles every this many list builds (0 never)")


class OutputConfig(_Model):
    """Outputs and checkpoints."""

    checkpoint_interval_s: float = Field(gt=0, description="wall-clock seconds between checkpoints of a stage or run")
    vtk_stages: bool = Field(default=True, description="ParaView snapshot of the bed at the end of every stage (bed/vtk/)")
    vtk_every_h_over_r: float = Field(default=0.05, gt=0, description="ParaView snapshot interval in h/r_i during chosen runs")
    vtk_runs_gamma_star: list[float] = Field(
        default_factory=list,
        description="runs (by γ*, at the sweep's ζ) that get snapshots during indentation (runs/<id>/vtk/)"
    )


class StudyConfig(_Model):
    """A whole study (SPEC §1, §3, §4)."""

    name: str = Field(min_length=1, description="name of the configuration (the preset it started from)")
    seed: int = Field(ge=0, description="seed of the particle generator")
    particles: ParticlesConfig
    interaction: InteractionConfig
    walls: WallsConfig
    die: DieConfig
    generate: GenerateConfig
    settle: SettleConfig
    consolidate: ConsolidateConfig
    indent: IndentConfig
    timestep_study: TimestepStudyConfig
    engine: EngineConfig
    output: OutputConfig

    @model_validator(mode="after")
    def _check(self) -> StudyConfig:
        die = self.die.diameter_m
        if self.indent.diameter_m >= die:
            raise ValueError(
                f"indent.diameter_m = {self.indent.diameter_m:g} m is not smaller than die.diameter_m = {die:g} m"
            )
        bx, by, _ = self.indent.bin_size_m
        if math.hypot(bx, by) >= die:
            raise ValueError(
                f"indent.bin_size_m = {list(self.indent.bin_size_m)}: the bin's diagonal {math.hypot(bx, by):g} m "
                f"must fit inside the die (diameter {die:g} m)"
            )
        dmax = max(self.particles.size_distribution.diameters_m)
        if dmax >= die / 2:
            raise ValueError(f"particles up to {dmax:g} m do not fit a die of {die:g} m (needs d < die/2)")
        self._check_wall_speeds()
        sd = self.particles.size_distribution.to_distribution()
        volume = self.particles.count * float(np.dot(sd.fractions, np.asarray(sd.diameters) ** 3)) * math.pi / 6
        phi = self.generate.packing_fraction
        column = volume / (math.pi * (die / 2) ** 2 * phi)  # the generated column's height (generate.rs)
        if column > self.die.height_m:
            raise ValueError(
                f"particles.count = {self.particles.count}: at packing fraction {phi:g} the column would be "
                f"{column:.4g} m high, more than die.height_m = {self.die.height_m:g} m; use fewer particles, "
                "a wider or taller die, or a denser column (generate.packing_fraction <= 0.3)"
            )
        return self

    def _check_wall_speeds(self) -> None:
        """A wall moving more than half the smallest particle radius per step would pass
        through particles between two force evaluations."""
        d_min = min(self.particles.size_distribution.diameters_m)
        dt0 = self.dt_over_zeta
        limit = 0.25 * d_min
        for g in self.indent.gamma_star:
            for z in {self.indent.zeta} | ({*self.timestep_study.zeta} if g == self.timestep_study.gamma_star else set()):
                step = self.speed_of(g) * z * dt0
                if step > limit:
                    raise ValueError(
                        f"indent.gamma_star = {g:g} (v = {self.speed_of(g):.4g} m/s) at ζ = {z:g} moves the indenter "
                        f"{step:.3g} m per step, more than half the smallest particle radius ({limit:.3g} m): "
                        "lower the rate or ζ"
                    )
        step = self.consolidate.speed_m_s * self.consolidate.zeta * dt0
        if step > limit:
            raise ValueError(f"consolidate.speed_m_s = {self.consolidate.speed_m_s:g} moves the piston {step:.3g} m "
                             f"per step, more than half the smallest particle radius ({limit:.3g} m)")

    # ----- derived quantities ---------------------------------------------------------

    @property
    def dt_over_zeta(self) -> float:
        """Δt/ζ = sqrt(m*/k*) [s] with m* = m_smallest/2, k* = k_largest/2 (paper Eqs 12–15)."""
        d_min = min(self.particles.size_distribution.diameters_m)
        m_min = self.particles.density_kg_m3 * math.pi / 6.0 * d_min**3
        i = self.interaction
        k_max = max(i.k_e_N_m, i.k_p_N_m, i.k_t_N_m or 0.0, self.walls.stiffness_N_m)
        return math.sqrt(m_min / k_max)

    @property
    def indenter_radius(self) -> float:
        """r_i [m]."""
        return 0.5 * self.indent.diameter_m

    @property
    def reference_diameter(self) -> float:
        """d_p of γ* [m]."""
        d = self.indent.reference_diameter_m
        return d if d is not None else self.particles.size_distribution.to_distribution().mean_diameter

    def speed_of(self, gamma_star: float, g: float = 9.81) -> float:
        """Indenter speed v_i = γ*·r_i/sqrt(d_p/g) [m/s] (Eqs 1 and 8)."""
        return gamma_star * self.indenter_radius / math.sqrt(self.reference_diameter / g)

    def to_toml(self) -> str:
        return tomli_w.dumps(_drop_none(self.model_dump(mode="json")))


def reference_markdown() -> str:
    """The configuration reference (docs/configuration.md), generated from the schema and
    the paper preset, so that it cannot drift from the code."""
    paper = parse_toml(preset_text("paper"), "preset 'paper'")
    lines = [
        "# Configuration reference",
        "",
        "<!-- Generated by `python -m indentdem.config` from the schema in python/indentdem/config.py;",
        "     a test fails when this file and the schema differ. -->",
        "",
        "A configuration is the `paper` preset with any value overridden by `--preset`, `--config FILE`",
        "and `--set key=value`, in that order (`indentdem config show` prints the result). Units are",
        "in the key names (`_m`, `_m_s`, `_s`, `_Pa`, `_N_m`, `_J`, `_J_m2`, `_kg_m3`); keys without",
        "one are dimensionless. Unknown keys and values outside the allowed range are refused.",
        "",
    ]

    def section(model: type[BaseModel], path: str, values: dict) -> None:
        rows, subs = [], []
        for name, field in model.model_fields.items():
            ann = field.annotation
            if isinstance(ann, type) and issubclass(ann, BaseModel):
                subs.append((ann, f"{path}.{name}" if path else name, values.get(name, {})))
                continue
            allowed = []
            for m in field.metadata:
                for attr, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="), ("min_length", "len >="),
                                  ("max_length", "len <=")):
                    if getattr(m, attr, None) is not None:
                        allowed.append(f"{sym} {getattr(m, attr)}")
            default = values.get(name, "(none)" if not field.is_required() else "")
            shown = _inline(default) if default not in ("", "(none)") else default
            rows.append(f"| `{name}` | {field.description or ''} | {', '.join(allowed)} | `{shown}` |")
        if rows:
            lines.extend([f"## `[{path}]`" if path else "## top level", "",
                          (model.__doc__ or "").strip().split(chr(10))[0], "",
                          "| key | meaning | allowed | paper |", "| --- | --- | --- | --- |", *rows, ""])
        for sub in subs:
            section(*sub)

    section(StudyConfig, "", paper)
    lines += ["Cross-checks: k_p <= k_e; the size distribution's frequencies sum to 100 % within "
              f"{FREQUENCY_SUM_TOLERANCE_PERCENT:g} %; the indenter is narrower than the die; the stress bin's "
              "diagonal fits the die; the largest particle is smaller than the die's radius; the statistics "
              "window lies in [0, max_h_over_r] and holds more than one sampling interval.", ""]
    return chr(10).join(lines)


def _inline(v: Any) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_inline(x) for x in v) + "]"
    return tomli_w.dumps({"v": v}).strip()[4:]


def _drop_none(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    return d


# ----- loading -----------------------------------------------------------------------


def preset_text(name: str) -> str:
    if name not in PRESETS:
        close = difflib.get_close_matches(name, PRESETS, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ConfigError(f"unknown preset '{name}'{hint}: allowed are {', '.join(PRESETS)}")
    return resources.files("indentdem.presets").joinpath(f"{name}.toml").read_text()


def parse_toml(text: str, source: str) -> dict:
    """Parse TOML, naming the source, line and column of a syntax error."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{source}: malformed TOML: {e}") from None


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _set_value(d: dict, assignment: str) -> dict:
    if "=" not in assignment:
        raise ConfigError(f"--set {assignment!r}: must be key.path=value (value in TOML syntax, e.g. seed=3)")
    key, raw = (s.strip() for s in assignment.split("=", 1))
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word is a string
    node: dict = {}
    root = node
    parts = key.split(".")
    for p in parts[:-1]:
        node[p] = {}
        node = node[p]
    node[parts[-1]] = value
    return _merge(d, root)


def _known_keys(model: type[BaseModel], loc: tuple) -> list[str]:
    for part in loc[:-1]:
        field = model.model_fields.get(str(part))
        ann = getattr(field, "annotation", None) if field else None
        if not (isinstance(ann, type) and issubclass(ann, BaseModel)):
            return []
        model = ann
    return list(model.model_fields)


def _format_errors(err: ValidationError, source: str) -> str:
    lines = []
    for e in err.errors():
        loc = tuple(e["loc"])
        path = ".".join(str(p) for p in loc) or "(top level)"
        if e["type"] == "extra_forbidden":
            known = _known_keys(StudyConfig, loc)
            close = difflib.get_close_matches(str(loc[-1]), known, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            lines.append(f"  {path}: unknown key{hint} (allowed here: {', '.join(known)})")
        elif e["type"] == "missing":
            lines.append(f"  {path}: missing")
        else:
            msg = e["msg"].removeprefix("Value error, ")
            value = e.get("input")
            if isinstance(value, dict):
                # A check across a section's keys: its message starts with the key it names.
                first = msg.split(" ", 1)[0]
                known = _known_keys(StudyConfig, (*loc, "x"))
                if loc and first in known:
                    lines.append(f"  {path}.{msg}")
                else:
                    lines.append(f"  {msg}" if not loc else f"  {path}: {msg}")
            else:
                lines.append(f"  {path} = {value!r}: {msg}")
    return f"{source}: invalid configuration:\n" + "\n".join(lines)


def validate(data: dict, source: str = "configuration") -> StudyConfig:
    try:
        return StudyConfig.model_validate(data)
    except ValidationError as e:
        raise ConfigError(_format_errors(e, source)) from None


def load_config(
    preset: str | None = "paper", path: str | Path | None = None, sets: tuple[str, ...] | list[str] = ()
) -> StudyConfig:
    """The resolved configuration: the ``paper`` preset, then ``preset``, then the TOML file
    ``path``, then each ``key.path=value`` of ``sets``."""
    data = parse_toml(preset_text("paper"), "preset 'paper'")
    source = f"preset '{preset or 'paper'}'"
    if preset and preset != "paper":
        data = _merge(data, parse_toml(preset_text(preset), source))
    if path is not None:
        p = Path(path)
        text = _read(p)
        source = str(p)
        user = parse_toml(text, source)
        data = _merge(data, user)
    for s in sets:
        data = _set_value(data, s)
    if sets:
        source = f"{source} with --set"
    return validate(data, source)


def load_resolved(path: str | Path) -> StudyConfig:
    """A resolved configuration as written to a results folder (no preset merged)."""
    p = Path(path)
    return validate(parse_toml(_read(p), str(p)), str(p))


def _read(p: Path) -> str:
    try:
        return p.read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError(f"cannot read configuration file {p}: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise ConfigError(f"{p}: not a UTF-8 text file (byte {e.start}); TOML files must be UTF-8") from None


def differences(a: StudyConfig, b: StudyConfig) -> list[str]:
    """Key paths whose values differ, as ``key: a -> b`` lines."""
    out: list[str] = []

    def walk(x: Any, y: Any, path: str) -> None:
        if isinstance(x, dict) and isinstance(y, dict):
            for k in sorted(set(x) | set(y)):
                walk(x.get(k), y.get(k), f"{path}.{k}" if path else k)
        elif x != y:
            out.append(f"{path}: {x!r} -> {y!r}")

    walk(a.model_dump(mode="json"), b.model_dump(mode="json"), "")
    return out


if __name__ == "__main__":
    print(reference_markdown(), end="")
