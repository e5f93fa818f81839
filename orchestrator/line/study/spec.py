"""Study files: a base scenario, axes of parameter values, an ensemble of seeds.

Study schema (TOML; paths are relative to the study file)
----------------------------------------------------------

.. code-block:: toml

    title = "Seed §4.2: wind deflection angle γ"
    scenario = "../scenarios/wind_only.toml"   # *required*: the base scenario
    combine = "product"         # "product" (every combination of the axes, default) or
                                # "zip" (the i-th value of every axis together; equal lengths)

    [set]                       # overrides of every case, dotted keys as `ocsim run --set`
    "instances.wind.parameters.attack_angle" = 20.0

    [[axes]]                    # one table per swept parameter, at least one
    parameter = "instances.wind.parameters.deflection_angle"   # *required*, a dotted key
    values = [0.0, 30.0, 60.0, 90.0]                             # *required*, at least one
    name = "gamma"              # column of the study table (default: the last part of the key)
    label = "wind deflection angle γ"                            # for plots (default: name)
    unit = "deg"                # for plots and the table
    scale = 1.0                 # the parameter is set to scale × value (e.g. r_t × 27 kN)
    zip_with = "span_length"    # this axis takes its i-th value with the i-th value of the
                                # named (earlier) axis, not every combination (equal lengths);
                                # the other axes still combine with the pair (product)

    [ensemble]
    seeds = 8                   # K ≥ 1 wind seeds per point: first_seed … first_seed + K − 1
    first_seed = 1              # (`simulation.seed`, given to every FMU with a `seed`)

    [baseline]                  # optional: a reference scenario run once (e.g. without wind);
    scenario = "../scenarios/pantograph_300_no_wind.toml"   # its level is drawn in the plots;
    label = "no wind"           # it takes the `simulation.*` and `postprocess.*` overrides

    [quick]                     # `ocsim study --quick`: an affordable variant (CI)
    set = { "simulation.stop_time" = 8.0 }   # overrides added to [set] (and to the baseline's)
    values = { gamma = [0.0, 90.0] }         # fewer values per axis name
    seeds = 1

    [plots]
    x = "gamma"                 # axis on the x axis of the plots (default: the first);
                                # the other axes make one curve each
    modes_case = "seed"         # row of `ocsim modes` whose first frequencies mark the spectra:
                                # "seed" (Table 3), or a pattern with {value} of the x axis,
                                # "r_t={value:g}" (Table 4), "span={value:g} m" (Table 5)

    [[seed_values]]             # numbers the seed paper prints, drawn beside ours
    quantity = "pantograph1.std"
    value = 29.4
    at = { gamma = 0.0, U = 10.0 }   # axis values of the point, or:
    baseline = false            # true: the value is the baseline's (drawn as a level)
    label = "seed: σ = 29.4 N at γ = 0°, U = 10 m/s"

    [[claims]]                  # what the seed says a figure shows, judged on index.html
    figure = "contact_force_std_pantograph1"   # *required*: a plot's file name (no .png), or
                                # its start ("midspan_boxplots" for every midspan_boxplots*)
    seed = "Fig 18: σ grows with γ at U = 10 and 20 m/s"   # *required*: the seed's claim
    quantity = "pantograph1.std"   # a column of the study table, tested on its means ...
    trend = "increasing"        # ... "increasing" | "decreasing" | "flat" | "minimum" | "maximum"
    at = 10.0                   # minimum/maximum: the x value where the seed puts it
    x_range = [0.0, 0.4]        # only these x values (inclusive)
    tolerance = 0.02            # flat: largest relative change allowed
    note = "why a known disagreement is expected (studies/README.md)"

A *point* is one combination of axis values, a *case* one point with one seed: one ordinary
run folder. Checks (each a :class:`StudyError`, exit 2, before any case runs): unknown keys
(with "did you mean"), a parameter path that the base scenario does not have (did you mean),
an axis with no values, zipped axes of unequal length (``combine = "zip"`` or ``zip_with``),
a ``zip_with`` naming no earlier axis, quick values of a zipped axis that do not pair with its
partner's, a seed count below 1, quick values
that are not values of the axis, and everything a scenario check finds in any case's
scenario (named with the axis that set the value).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import tomllib
from pathlib import Path
from typing import Mapping

from ...cosim.errors import ScenarioError
from ...cosim.variables import suggest

__all__ = ["StudyError", "Axis", "Case", "Study", "load_study", "parse_study", "format_value"]

_TOP_KEYS = {"title", "scenario", "combine", "set", "axes", "ensemble", "baseline", "quick",
             "plots", "seed_values", "claims"}
_AXIS_KEYS = {"parameter", "values", "name", "label", "unit", "scale", "zip_with"}
_ENSEMBLE_KEYS = {"seeds", "first_seed"}
_BASELINE_KEYS = {"scenario", "label"}
_QUICK_KEYS = {"set", "values", "seeds"}
_PLOT_KEYS = {"x", "modes_case"}
_SEED_VALUE_KEYS = {"quantity", "value", "at", "baseline", "label"}
_COMBINE = ("product", "zip")
#: the tables of `[set]` (and `[quick] set`) the baseline takes too: time and evaluation
BASELINE_TABLES = ("simulation", "postprocess")
#: top-level tables of a scenario an override may reach
_SCENARIO_TABLES = ("simulation", "line", "instances", "postprocess", "algorithm_options",
                    "record", "fmus")


class StudyError(ScenarioError):
    """The study file is invalid (exit 2); the message names the key, the value and the rule."""


@dataclasses.dataclass(frozen=True)
class Axis:
    name: str
    parameter: str
    values: tuple
    label: str
    unit: str = ""
    scale: float = 1.0
    #: name of the earlier axis whose i-th value this axis's i-th value goes with (None: free)
    zip_with: str | None = None

    def parameter_value(self, value):
        """What the axis value sets the parameter to (scale × value; lists elementwise)."""
        if self.scale == 1.0:
            return value
        if isinstance(value, list):
            return [self.scale * v for v in value]
        return self.scale * value


@dataclasses.dataclass(frozen=True)
class Case:
    """One run of a study: a point (axis values) and a seed, or the baseline (point None)."""

    id: str
    point: int | None           # number of the point (from 1), None for the baseline
    values: tuple               # (axis name, value) in axis order
    seed: int | None
    overrides: dict             # dotted key → value, as `ocsim run --set`
    title: str
    scenario: Path              # the base scenario file


@dataclasses.dataclass
class Study:
    path: Path
    title: str
    scenario: Path
    combine: str
    set: dict
    axes: list[Axis]
    seeds: list[int]
    baseline: Path | None = None
    baseline_label: str = "baseline"
    plot_x: str | None = None          # None: no axis of numbers, no plots
    modes_case: str | None = None
    seed_values: list[dict] = dataclasses.field(default_factory=list)
    quick: bool = False
    #: the seed's claims about the figures, each judged on the study page (:mod:`.claims`)
    claims: list = dataclasses.field(default_factory=list)

    def axis(self, name: str) -> Axis:
        for a in self.axes:
            if a.name == name:
                return a
        raise KeyError(name)

    def groups(self) -> list[list[int]]:
        """Indices of the axes that vary together: one group per free axis with the axes that
        are zipped with it (``zip_with``), in axis order; with ``combine = "zip"`` one group."""
        if self.combine == "zip":
            return [list(range(len(self.axes)))]
        groups, where = [], {}
        for i, a in enumerate(self.axes):
            if a.zip_with is None:
                where[a.name] = len(groups)
                groups.append([i])
            else:
                where[a.name] = where[a.zip_with]
                groups[where[a.name]].append(i)
        return groups

    def partners(self, name: str) -> list[str]:
        """The axes that vary together with axis ``name`` (itself excluded)."""
        for g in self.groups():
            names = [self.axes[i].name for i in g]
            if name in names:
                return [n for n in names if n != name]
        raise KeyError(name)

    def series_axes(self) -> list[str]:
        """The axes that make one curve each in a plot against ``plot_x``: every axis but the
        x axis and those zipped with it."""
        if self.plot_x is None:
            return [a.name for a in self.axes]
        tied = {self.plot_x, *self.partners(self.plot_x)}
        return [a.name for a in self.axes if a.name not in tied]

    def points(self) -> list[tuple]:
        """Axis-value tuples of every point, in axis order: the product of the groups
        (:meth:`groups`; last group fastest), the axes of a group zipped."""
        groups = self.groups()
        per_group = [list(zip(*(self.axes[i].values for i in g))) for g in groups]
        out = []
        for combo in itertools.product(*per_group):
            point = [None] * len(self.axes)
            for g, vals in zip(groups, combo):
                for i, v in zip(g, vals):
                    point[i] = v
            out.append(tuple(point))
        return out


def format_value(v) -> str:
    """A value as short text for titles, folder names and legends (20.0 → "20")."""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
        return str(int(v))
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(format_value(x) for x in v) + "]"
    return str(v)


def _err(msg: str, key: str) -> StudyError:
    return StudyError(msg, key=key)


def _check_keys(table, allowed, where: str) -> None:
    if not isinstance(table, Mapping):
        raise _err(f"`{where}` must be a table, got {table!r}", where)
    for k in table:
        if k not in allowed:
            raise _err(f"unknown key `{k}` in `{where}`{suggest(k, allowed)}; allowed: "
                       f"{sorted(allowed)}", f"{where}.{k}")


def _int_at_least(value, minimum: int, key: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise _err(f"`{key}` = {value!r} must be an integer ≥ {minimum}", key)
    return value


def load_study(path, *, quick: bool = False, seeds: int | None = None,
               overrides: Mapping | None = None) -> Study:
    """Read and check the study file ``path`` (see the module docstring).

    ``quick`` applies its ``[quick]`` table; ``seeds`` (``--seeds K``) replaces the count of
    seeds per point; ``overrides`` ({dotted key: value}, ``ocsim study --set``) are added to
    its ``[set]`` (after ``[quick] set``: they win), never to an axis's parameter. The base scenario is checked with every case's overrides by
    :func:`check_cases`, which needs the FMUs.
    """
    path = Path(path).resolve()
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise _err(f"cannot read study `{path}`: {exc.strerror}", str(path)) from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _err(f"study `{path}` is not valid TOML: {exc}", str(path)) from None
    return parse_study(doc, path=path, quick=quick, seeds=seeds, overrides=overrides)


def _scenario_path(value, key: str, base: Path) -> Path:
    if not isinstance(value, str) or not value:
        raise _err(f"`{key}` must be the path of a scenario file, got {value!r}", key)
    p = Path(value)
    p = (p if p.is_absolute() else base / p).resolve()
    if not p.is_file():
        raise _err(f"`{key}` = {value!r}: no scenario file at `{p}`", key)
    return p


def parse_study(doc: Mapping, *, path: Path, quick: bool = False,
                seeds: int | None = None, overrides: Mapping | None = None) -> Study:
    """Check a parsed study document (see :func:`load_study`)."""
    _check_keys(doc, _TOP_KEYS, "the study")
    base = path.parent
    if "scenario" not in doc:
        raise _err("`scenario` is required: the base scenario file of the study", "scenario")
    scenario = _scenario_path(doc["scenario"], "scenario", base)
    combine = doc.get("combine", "product")
    if combine not in _COMBINE:
        raise _err(f"`combine` must be one of {_COMBINE}, got {combine!r}"
                   f"{suggest(str(combine), _COMBINE)}", "combine")
    fixed = _overrides(doc.get("set", {}), "set")
    axes = _parse_axes(doc.get("axes"))
    ens = doc.get("ensemble", {})
    _check_keys(ens, _ENSEMBLE_KEYS, "ensemble")
    n_seeds = _int_at_least(ens.get("seeds", 1), 1, "ensemble.seeds")
    first = _int_at_least(ens.get("first_seed", 1), 0, "ensemble.first_seed")
    if quick:
        q = doc.get("quick")
        if q is None:
            raise _err("`--quick`: the study has no `[quick]` table", "quick")
        _check_keys(q, _QUICK_KEYS, "quick")
        fixed = {**fixed, **_overrides(q.get("set", {}), "quick.set")}
        axes = _quick_axes(axes, q.get("values", {}), combine)
        if "seeds" in q:
            n_seeds = _int_at_least(q["seeds"], 1, "quick.seeds")
    if seeds is not None:
        n_seeds = _int_at_least(seeds, 1, "--seeds")
    for k, v in _overrides(overrides or {}, "--set").items():
        ax = next((a for a in axes if a.parameter == k), None)
        if ax is not None:
            raise _err(f"`--set {k}=…`: {k} is the parameter of axis `{ax.name}` (rule: an "
                       "axis's parameter takes the axis's values; change them in the study "
                       "file)", "--set")
        fixed[k] = v
    if combine == "zip":
        lengths = {a.name: len(a.values) for a in axes}
        if len(set(lengths.values())) > 1:
            raise _err(f"zipped axes must have equal numbers of values, got {lengths} (rule: "
                       "`combine = \"zip\"` takes the i-th value of every axis together)", "axes")
        if any(a.zip_with for a in axes):
            raise _err("`zip_with` has no meaning with `combine = \"zip\"` (every axis is "
                       "zipped already)", "axes")
    for i, a in enumerate(axes):
        if a.zip_with is None:
            continue
        partner = next(x for x in axes if x.name == a.zip_with)
        if len(a.values) != len(partner.values):
            raise _err(f"`axes[{i}]` ({a.name}, {len(a.values)} values) is zipped with "
                       f"`{partner.name}` ({len(partner.values)} values): zipped axes need equal "
                       "numbers of values (rule: the i-th value goes with the i-th)",
                       f"axes[{i}].values")
    bl = doc.get("baseline")
    baseline, bl_label = None, "baseline"
    if bl is not None:
        _check_keys(bl, _BASELINE_KEYS, "baseline")
        if "scenario" not in bl:
            raise _err("`baseline.scenario` is required", "baseline.scenario")
        baseline = _scenario_path(bl["scenario"], "baseline.scenario", base)
        bl_label = str(bl.get("label", "baseline"))
    plots = doc.get("plots", {})
    _check_keys(plots, _PLOT_KEYS, "plots")
    names = [a.name for a in axes]
    numeric = [a.name for a in axes if all(_is_number(v) for v in a.values)]
    x = plots.get("x", numeric[0] if numeric else None)
    if "x" in plots and x not in names:
        raise _err(f"`plots.x` = {x!r} is not an axis name{suggest(str(x), names)}; axes: {names}",
                   "plots.x")
    if "x" in plots and x not in numeric:
        raise _err(f"`plots.x` = {x!r}: the x axis of the plots needs numbers, axis `{x}` has "
                   f"{list({a.name: a.values for a in axes}[x])!r}",
                   "plots.x")
    seed_values = _parse_seed_values(doc.get("seed_values", []), names)
    from .claims import parse_claims

    claims = parse_claims(doc.get("claims", []), x)
    return Study(path=path, title=str(doc.get("title", path.stem)), scenario=scenario,
                 combine=combine, set=fixed, axes=axes,
                 seeds=list(range(first, first + n_seeds)), baseline=baseline,
                 baseline_label=bl_label, plot_x=x, modes_case=plots.get("modes_case"),
                 seed_values=seed_values, quick=quick, claims=claims)


def _overrides(table, where: str) -> dict:
    if not isinstance(table, Mapping):
        raise _err(f"`{where}` must be a table of dotted keys, got {table!r}", where)
    out = {}
    for k, v in table.items():
        if isinstance(v, Mapping):  # TOML read `a.b = 1` unquoted as nested tables
            for k2, v2 in _overrides(v, f"{where}.{k}").items():
                out[f"{k}.{k2}"] = v2
        else:
            out[k] = v
    return out


def _parse_axes(table) -> list[Axis]:
    if not table:
        raise _err("the study needs at least one `[[axes]]` table (a parameter and its values)",
                   "axes")
    if not isinstance(table, list):
        raise _err("`axes` must be an array of tables: `[[axes]]`", "axes")
    axes: list[Axis] = []
    for i, a in enumerate(table):
        where = f"axes[{i}]"
        _check_keys(a, _AXIS_KEYS, where)
        param = a.get("parameter")
        if not isinstance(param, str) or "." not in param:
            raise _err(f"`{where}.parameter` must be a dotted scenario key such as "
                       f"`instances.wind.parameters.mean_speed`, got {param!r}", f"{where}.parameter")
        values = a.get("values")
        if not isinstance(values, list) or not values:
            raise _err(f"`{where}.values` (axis `{param}`) must be a non-empty array, got "
                       f"{values!r} (rule: an axis has at least one value)", f"{where}.values")
        for j, v in enumerate(values):
            _check_axis_value(v, f"{where}.values[{j}]")
        name = a.get("name", param.rsplit(".", 1)[-1])
        if not isinstance(name, str) or not name or any(c in name for c in "/\\=, "):
            raise _err(f"`{where}.name` = {name!r} must be a non-empty word (no `/ \\ = ,` or "
                       "spaces: it names table columns and folders)", f"{where}.name")
        if name in ("seed", "case", "point", "status") or any(x.name == name for x in axes):
            raise _err(f"`{where}.name` = {name!r} is used already (another axis, or a column "
                       "of the study table: seed, case, point, status)", f"{where}.name")
        if any(x.parameter == param for x in axes):
            raise _err(f"`{where}.parameter` = {param!r} is swept by another axis already",
                       f"{where}.parameter")
        scale = a.get("scale", 1.0)
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not math.isfinite(scale) \
                or scale == 0:
            raise _err(f"`{where}.scale` = {scale!r} must be a finite non-zero number", f"{where}.scale")
        zw = a.get("zip_with")
        if zw is not None:
            earlier = [x.name for x in axes]
            if not isinstance(zw, str) or zw not in earlier:
                raise _err(f"`{where}.zip_with` = {zw!r} must name an earlier axis"
                           f"{suggest(str(zw), earlier)}; earlier axes: {earlier}",
                           f"{where}.zip_with")
            zw = next(x for x in axes if x.name == zw).zip_with or zw   # the group's leader
        axes.append(Axis(name, param, tuple(values), str(a.get("label", name)),
                         str(a.get("unit", "")), float(scale), zw))
    for i, a in enumerate(axes):   # a point is a value, or a tuple of zipped values, once
        if a.zip_with is not None:
            continue
        group = [a] + [x for x in axes if x.zip_with == a.name]
        keys = [_canonical(t) for t in zip(*(x.values for x in group))]
        if len(set(keys)) != len(keys):
            what = (f"axis `{a.parameter}`" if len(group) == 1 else
                    "zipped axes " + ", ".join(f"`{x.name}`" for x in group))
            raise _err(f"`axes[{i}].values` ({what}) repeats a value: "
                       + (repr(list(a.values)) if len(group) == 1
                          else repr([list(t) for t in zip(*(x.values for x in group))])),
                       f"axes[{i}].values")
    return axes


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_axis_value(v, key: str) -> None:
    items = v if isinstance(v, list) else [v]
    if isinstance(v, list) and not v:
        raise _err(f"`{key}` is an empty array", key)
    for x in items:
        if isinstance(x, (Mapping, list)):
            raise _err(f"`{key}` = {v!r} must be a number, a string, a boolean or an array of "
                       "them", key)
        if isinstance(x, float) and not math.isfinite(x):
            raise _err(f"`{key}` = {v!r} must be finite", key)


def _canonical(v) -> str:
    return json.dumps(v, sort_keys=True)


def _quick_axes(axes: list[Axis], table, combine: str = "product") -> list[Axis]:
    if not isinstance(table, Mapping):
        raise _err(f"`quick.values` must be a table of axis name → values, got {table!r}",
                   "quick.values")
    names = [a.name for a in axes]
    out = []
    for k in table:
        if k not in names:
            raise _err(f"`quick.values.{k}` is not an axis name{suggest(k, names)}; axes: {names}",
                       f"quick.values.{k}")
    for a in axes:
        if a.name not in table:
            out.append(a)
            continue
        vals = table[a.name]
        key = f"quick.values.{a.name}"
        if not isinstance(vals, list) or not vals:
            raise _err(f"`{key}` must be a non-empty array, got {vals!r} (rule: an axis has at "
                       "least one value)", key)
        known = {_canonical(v) for v in a.values}
        for v in vals:
            if _canonical(v) not in known:
                raise _err(f"`{key}`: {v!r} is not a value of axis `{a.name}` {list(a.values)} "
                           "(rule: the quick variant is a subset of the study)", key)
        out.append(dataclasses.replace(a, values=tuple(vals)))
    return _pair_quick(axes, out, table, combine)


def _pair_quick(full: list[Axis], quick: list[Axis], table, combine: str) -> list[Axis]:
    """Zipped axes keep their pairs in the quick variant: an axis zipped with another and given
    no quick values takes the partner's values at the positions of the partner's quick values
    (which must then name one pair each); given values must form pairs of the study."""
    orig = {a.name: a for a in full}
    by_name = {a.name: a for a in quick}
    leaders = ({a.name: full[0].name for a in full} if combine == "zip"
               else {a.name: a.zip_with or a.name for a in full})
    out = []
    for a in quick:
        lead = leaders[a.name]
        if lead == a.name or (a.name not in table and lead not in table):
            out.append(a)
            continue
        pairs = [(_canonical(x), _canonical(y))
                 for x, y in zip(orig[lead].values, orig[a.name].values)]
        chosen = [_canonical(v) for v in by_name[lead].values]
        key = f"quick.values.{a.name}"
        if a.name not in table:
            mine = []
            for c, v in zip(chosen, by_name[lead].values):
                partners = [j for j, (x, _) in enumerate(pairs) if x == c]
                if len(partners) != 1:
                    raise _err(f"`{key}` is needed: `quick.values.{lead}` value {v!r} goes with "
                               f"{len(partners)} values of `{a.name}` (rule: zipped axes keep "
                               "the i-th value with the i-th)", key)
                mine.append(orig[a.name].values[partners[0]])
            out.append(dataclasses.replace(a, values=tuple(mine)))
            continue
        if len(a.values) != len(chosen) or any(
                (c, _canonical(v)) not in pairs for c, v in zip(chosen, a.values)):
            raise _err(f"`{key}` = {list(a.values)!r} does not pair with `quick.values.{lead}` "
                       f"= {list(by_name[lead].values)!r} (rule: zipped axes keep the i-th value "
                       "with the i-th; give the partner's positions or leave the axis out)", key)
        out.append(a)
    return out


def _parse_seed_values(rows, names) -> list[dict]:
    if not isinstance(rows, list):
        raise _err("`seed_values` must be an array of tables: `[[seed_values]]`", "seed_values")
    out = []
    for i, r in enumerate(rows):
        where = f"seed_values[{i}]"
        _check_keys(r, _SEED_VALUE_KEYS, where)
        for k in ("quantity", "value"):
            if k not in r:
                raise _err(f"`{where}.{k}` is required", f"{where}.{k}")
        v = r["value"]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise _err(f"`{where}.value` = {v!r} must be a number", f"{where}.value")
        at = r.get("at", {})
        _check_keys(at, names, f"{where}.at")
        if not at and not r.get("baseline"):
            raise _err(f"`{where}` needs `at` (axis values) or `baseline = true`", where)
        out.append({"quantity": str(r["quantity"]), "value": float(v), "at": dict(at),
                    "baseline": bool(r.get("baseline", False)),
                    "label": str(r.get("label", f"seed: {v:g}"))})
    return out


# ---------------------------------------------------------------------------------------------
# cases
# ---------------------------------------------------------------------------------------------
