"""Sweep configuration files: one TOML file parsed once into frozen dataclasses.

A sweep config names a base scenario and says what to vary::

    name = "accuracy"
    scenario = "realistic"          # a scene of models/scenes/, or a .toml path (relative to here)
    methods = ["model", "oracle"]   # every case is run with every method
    trials = 100                    # cases; the grid points are cycled through them
    seed = 0                        # root of every per-trial seed
    shots = 1                       # views each recovery fits together (2: two-shot methods)

    [overrides]                     # fixed dotted scenario keys
    "errors.calibration" = false

    [grid]                          # dotted key -> list of values (Cartesian product, cycled)
    "carm.angular_deg" = [0.0, 5.0]

    [distributions]                 # dotted key -> {normal = [mean, sd]} | {uniform = [lo, hi]}
    "nail.deformation.lateral_mm" = {normal = [-4.5, 3.5], clip = [-15.0, 5.0]}

    [error_budget]                  # or `error_budget = true`
    enabled = true
    rank_by = "exit_error_mm"

Values keep the scenario's units (the ``_mm`` / ``_deg`` suffix of the key).  Every error names
the file and the key.  A grid value is checked against the base scenario when the file is
loaded; a drawn value is checked when its trial starts (an out-of-range draw fails that trial,
recorded, unless ``clip`` keeps it in range).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from models.config import ConfigError, describe, from_mapping, load_toml, param
from models.procedure import ErrorSources
from models.scenario import SCENES_DIR, Scenario, load_scenario, parts
from navigation.recovery import TWO_SHOT_METHODS
from sim.procedure.methods import METHODS
from sim.sweep.overrides import apply_overrides, leaf_hint

REPO = Path(__file__).resolve().parents[2]
ERROR_SOURCES = tuple(f.name for f in dataclasses.fields(ErrorSources))
METRICS = ("angular_error_deg", "entry_error_mm", "exit_error_mm")
DISTRIBUTION_KINDS = ("normal", "uniform")


@dataclass(frozen=True, kw_only=True)
class ErrorBudget:
    """Run each error source on alone (the others off), plus all off and all on, and rank them."""

    enabled: bool = param(False, doc="run the error-budget variants of every case")
    rank_by: str = param(
        "exit_error_mm", choices=METRICS, doc="metric whose mean ranks the error sources"
    )
    sources: tuple[str, ...] = param(
        ERROR_SOURCES, choices=ERROR_SOURCES, doc="the `errors.*` switches to rank"
    )


@dataclass(frozen=True, kw_only=True)
class SweepFile:
    """The top-level scalar keys of a sweep config (the tables are parsed apart)."""

    name: str = param(doc="sweep name, used in reports and as the default output folder")
    scenario: str = param(
        "realistic",
        doc="base scenario: a scene name or a .toml path (realistic: the realistic twin)",
    )
    methods: tuple[str, ...] = param(
        ("model",),
        choices=METHODS,
        doc="recovery methods, each run on every case (toolcurve: with its pre-operative curve)",
    )
    trials: int = param(20, lo=1, hi=1_000_000, doc="number of cases")
    seed: int = param(0, lo=0, hi=2**63 - 1, doc="root seed of the per-trial seeds")
    shots: int = param(
        1, lo=1, hi=2, doc="views each recovery fits together: 1, or 2 (the two-shot fit)"
    )
    error_budget: ErrorBudget = param(ErrorBudget(), doc="error-budget mode")


@dataclass(frozen=True)
class GridAxis:
    """One swept key and its values (already checked against the base scenario)."""

    key: str
    values: tuple[Any, ...]


@dataclass(frozen=True)
class Distribution:
    """A key drawn per case: ``normal`` (a = mean, b = sd) or ``uniform`` on [a, b]."""

    key: str
    kind: str
    a: float
    b: float
    clip: tuple[float, float] | None = None


@dataclass(frozen=True)
class SweepConfig:
    """A parsed sweep: what to run, how many cases, and where its seeds come from."""

    name: str
    path: Path
    scenario_path: Path
    base: Scenario
    methods: tuple[str, ...]
    trials: int
    seed: int
    overrides: tuple[tuple[str, Any], ...]
    grid: tuple[GridAxis, ...]
    distributions: tuple[Distribution, ...]
    error_budget: ErrorBudget
    shots: int = 1  # views each recovery fits together (2: the methods' two-shot fit)

    @property
    def swept_keys(self) -> tuple[str, ...]:
        """The dotted keys that change between cases (grid first, then distributions)."""
        return tuple(a.key for a in self.grid) + tuple(d.key for d in self.distributions)

    def with_changes(self, **changes: Any) -> SweepConfig:
        """A copy with fields replaced (``trials`` or ``methods`` from the command line)."""
        if "methods" in changes:
            for method in changes["methods"]:
                _check_method(method, f"{self.path}: methods", self.shots)
        return dataclasses.replace(self, **changes)

    def fingerprint(self) -> str:
        """A hash of everything that decides the rows of trial indices: not ``trials`` (a
        resume may extend a sweep) and not where the files lie, but the scenario's text."""
        described = self.describe(with_trials=False)
        del described["scenario"]
        text = json.dumps(described, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def describe(self, *, with_trials: bool = True) -> dict[str, Any]:
        """The config as plain JSON values (for ``sweep.json`` and the summary)."""
        out: dict[str, Any] = {
            "name": self.name,
            "scenario": _shown(self.scenario_path),
            "scenario_text": self.scenario_path.read_text(),
            "methods": list(self.methods),
            "seed": self.seed,
            "overrides": {k: v for k, v in self.overrides},
            "grid": {a.key: list(a.values) for a in self.grid},
            "distributions": {
                d.key: {d.kind: [d.a, d.b], **({"clip": list(d.clip)} if d.clip else {})}
                for d in self.distributions
            },
            "error_budget": dataclasses.asdict(self.error_budget),
        }
        if self.shots != 1:  # only then: the one-shot sweeps' fingerprints stay as they were
            out["shots"] = self.shots
        if with_trials:
            out["trials"] = self.trials
        return out


def load_sweep_config(path: str | Path) -> SweepConfig:
    """Parse and check a sweep config file; :class:`ConfigError` names the file and the key."""
    path = Path(path)
    data = dict(load_toml(path))
    try:
        return _parse(path, data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc


def _parse(path: Path, data: dict[str, Any]) -> SweepConfig:
    overrides = _table(data.pop("overrides", {}), "overrides")
    grid = _table(data.pop("grid", {}), "grid")
    distributions = _table(data.pop("distributions", {}), "distributions")
    if isinstance(data.get("error_budget"), bool):
        data["error_budget"] = {"enabled": data["error_budget"]}
    top = from_mapping(SweepFile, data)
    for method in top.methods:
        _check_method(method, "methods", top.shots)
    if len(set(top.methods)) != len(top.methods):
        raise ConfigError(f"methods: a method is given twice: {list(top.methods)}")
    scenario_path = _scenario_path(top.scenario, path.parent)
    base = load_scenario(scenario_path)
    base = apply_overrides(base, overrides, "overrides")
    parts(base)
    _no_repeats(overrides, grid, distributions)
    axes = tuple(_grid_axis(base, key, values) for key, values in grid.items())
    dists = tuple(_distribution(base, key, spec) for key, spec in distributions.items())
    if top.error_budget.enabled:
        swept = set(grid) | set(distributions)
        clash = sorted(k for k in swept if k.startswith("errors."))
        if clash:
            raise ConfigError(f"{clash[0]}: the error budget sets the errors.* switches itself")
    return SweepConfig(
        name=top.name,
        path=path,
        scenario_path=scenario_path,
        base=base,
        methods=top.methods,
        trials=top.trials,
        seed=top.seed,
        overrides=tuple(overrides.items()),
        grid=axes,
        distributions=dists,
        error_budget=top.error_budget,
        shots=top.shots,
    )


def _shown(path: Path) -> str:
    """``path`` relative to the repository when it lies inside it."""
    try:
        return str(path.resolve().relative_to(REPO))
    except ValueError:
        return str(path)


def sweep_keys_markdown() -> str:
    """The key-by-key table of sweep files' top-level keys (for ``docs/``)."""
    rows = ["| key | default | allowed | description |", "| --- | --- | --- | --- |"]
    for row in describe(SweepFile):
        default = row["default"]
        shown = "required" if default is dataclasses.MISSING else json.dumps(default)
        allowed = ", ".join(row["choices"] or ())
        if row.get("lo") is not None:
            allowed = f"[{row['lo']:g}, {row['hi']:g}]"
        rows.append(f"| `{row['key']}` | {shown} | {allowed} | {row['doc']} |")
    tables = (
        "| `[overrides]` | | dotted scenario keys | fixed values for every trial |",
        "| `[grid]` | | dotted key -> array | Cartesian product, cycled over the cases |",
        "| `[distributions]` | | dotted key -> `{normal = [mean, sd]}` or `{uniform = [lo, hi]}`"
        ", optional `clip = [lo, hi]` | one draw per case (number keys only) |",
    )
    return "\n".join([*rows, *tables]) + "\n"


def _table(value: Any, name: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError(f"{name}: expected a table of dotted keys, got {value!r}")
    return dict(value)


def _check_method(method: str, key: str, shots: int = 1) -> None:
    if method not in METHODS:
        raise ConfigError(f"{key} = {method!r}: not one of {', '.join(METHODS)}")
    if shots == 2 and method not in TWO_SHOT_METHODS:
        raise ConfigError(
            f"{key} = {method!r}: no two-shot mode for shots = 2 (two-shot: "
            f"{', '.join(TWO_SHOT_METHODS)})"
        )


def _scenario_path(name: str, here: Path) -> Path:
    if name.endswith(".toml"):
        for candidate in (here / name, Path(name)):
            if candidate.is_file():
                return candidate.resolve()
        raise ConfigError(f"scenario = {name!r}: no such file (looked in {here} and .)")
    candidate = SCENES_DIR / f"{name}.toml"
    if not candidate.is_file():
        known = ", ".join(sorted(p.stem for p in SCENES_DIR.glob("*.toml")))
        raise ConfigError(f"scenario = {name!r}: no such scene (known: {known}, or a .toml path)")
    return candidate


def _no_repeats(*tables: dict[str, Any]) -> None:
    seen: dict[str, int] = {}
    names = ("overrides", "grid", "distributions")
    for i, table in enumerate(tables):
        for key in table:
            if key in seen:
                raise ConfigError(f"{key}: given in both [{names[seen[key]]}] and [{names[i]}]")
            seen[key] = i


def _grid_axis(base: Scenario, key: str, values: Any) -> GridAxis:
    where = f"grid.{key}"
    if not isinstance(values, list) or not values:
        raise ConfigError(f"{where}: expected a non-empty array of values, got {values!r}")
    checked = []
    for i, value in enumerate(values):
        scenario = apply_overrides(base, {key: value}, f"grid[{i}]")
        parts(scenario)  # a catalogue name that does not exist fails here
        checked.append(_get(scenario, key))
    if len(set(map(repr, checked))) != len(checked):
        raise ConfigError(f"{where}: values repeat: {values!r}")
    return GridAxis(key, tuple(checked))


def _distribution(base: Scenario, key: str, spec: Any) -> Distribution:
    where = f"distributions.{key}"
    try:
        hint = leaf_hint(key)
    except ConfigError as exc:
        raise ConfigError(f"distributions: {exc}") from exc
    if hint is not float:
        raise ConfigError(f"{where}: only number keys can be drawn; use [grid] for this key")
    if not isinstance(spec, dict):
        raise ConfigError(f"{where}: expected {{normal = [mean, sd]}} or {{uniform = [lo, hi]}}")
    kinds = [k for k in spec if k in DISTRIBUTION_KINDS]
    unknown = sorted(set(spec) - {*DISTRIBUTION_KINDS, "clip"})
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}: unknown key (known: normal, uniform, clip)")
    if len(kinds) != 1:
        raise ConfigError(f"{where}: give exactly one of normal = [mean, sd], uniform = [lo, hi]")
    kind = kinds[0]
    a, b = _pair(spec[kind], f"{where}.{kind}")
    if kind == "normal" and b < 0:
        raise ConfigError(f"{where}.normal: the sd {b:g} is negative")
    if kind == "uniform" and b < a:
        raise ConfigError(f"{where}.uniform: lo {a:g} is above hi {b:g}")
    clip = None
    if "clip" in spec:
        clip = _pair(spec["clip"], f"{where}.clip")
        if clip[1] < clip[0]:
            raise ConfigError(f"{where}.clip: lo {clip[0]:g} is above hi {clip[1]:g}")
    centre = a if kind == "normal" else 0.5 * (a + b)
    if clip is not None:
        centre = min(max(centre, clip[0]), clip[1])
    apply_overrides(base, {key: centre}, "distributions")  # the key exists, centre fits
    return Distribution(key, kind, a, b, clip)


def _pair(value: Any, where: str) -> tuple[float, float]:
    ok = isinstance(value, list) and len(value) == 2
    if not ok or any(isinstance(v, bool) or not isinstance(v, int | float) for v in value):
        raise ConfigError(f"{where}: expected two numbers, got {value!r}")
    return float(value[0]), float(value[1])


def _get(scenario: Scenario, key: str) -> Any:
    value: Any = scenario
    for part in key.split("."):
        value = getattr(value, part)
    return value


if __name__ == "__main__":
    print(sweep_keys_markdown(), end="")
