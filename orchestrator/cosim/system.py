"""A co-simulated system and its experiment, read from a scenario document (TOML).

This is the generic part of a scenario: which FMUs, which instances with which parameters, how
they are connected, how time advances, and what is recorded. It knows nothing of catenaries;
the overhead-line layer (:mod:`ocsim.line.scenario`) adds its own tables (``[line]``,
``[postprocess]``) and FMU resolution (building on demand) through the hooks of
:func:`parse_system`.

Generic schema
--------------
Every key is optional unless marked *required*. Paths are relative to the scenario file.

.. code-block:: toml

    title = "EN 50318:2002 reference case, 300 km/h"   # in the manifest, summary and plots
                                # (default: the file name without suffix)

    [simulation]
    start_time = 0.0            # [s]
    stop_time = 2.4             # [s] *required*; a whole number of communication steps
    step_size = 0.001           # [s] communication step h *required*
    output_interval = 0.001     # [s] recording interval, a whole multiple of step_size (default h)
    seed = 1                    # given to every instance that has an Integer parameter `seed`
                                # not set explicitly below
    algorithm = "gauss-seidel"  # "jacobi" | "gauss-seidel" | "iterative"
    order = ["wind", "catenary", "pantograph*"]   # stepping order (globs)
    init_order = ["wind", "catenary", "pantograph*"]  # exitInitializationMode order (default:
                                # `order`); catenary before pantographs → static contact at t0

    [algorithm_options]         # passed to the algorithm (see ocsim.cosim.algorithm)
    rtol = 1e-8                 # iterative only: rtol, atol, max_iterations, relaxation, monitor

    [fmus.catenary]             # one table per FMU file
    path = "build/Catenary.fmu"

    [instances.catenary]        # one table per instance
    fmu = "catenary"            # key of [fmus] (default: the instance name)
    step_multiple = 1           # decimation: step every n-th communication step
    [instances.catenary.parameters]
    contact_wire_tension = 20000.0
    "dropper_x[*]" = [5.0, 10.5, 17.0]     # ranges: one value per variable, or one for all

    [[connections]]             # output → input, names checked against the model descriptions
    from = "wind.wind_vx[*]"    # `[*]` all indices, `[3]` one, `[2:5]` 2…5 inclusive (1-based)
    to = "catenary.wind_vx[*]"

    [record]
    signals = ["pantograph*.contact_force", "catenary.cw_dz[*]"]   # instance globs, ranges
    format = "hdf5"             # "hdf5" (results.h5) or "csv" (results.csv)
    chunk_rows = 1024           # rows buffered between writes (and the HDF5 chunk size): a
                                # hard crash of the process loses at most these

Checks (each a :class:`~ocsim.cosim.errors.ScenarioError` naming the key in backticks, the
value and the rule, with a difflib "did you mean"): unknown keys and tables; parameter names,
causality (parameter or input), variability (not constant) and value type; connection names,
causality (output → input), types (equal), equal counts of both sides of a range, no input fed
twice; recorded signals; time settings (whole numbers of steps, the algorithm's own rules in
:mod:`ocsim.cosim.algorithm.fixed_step`). Parameters are applied later by
:mod:`ocsim.cosim.execution` in FMI's two phases, which checks that each one was set.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

from .algorithm import (Connection, FixedStepAlgorithm, algorithm_class, check_connection,
                        check_order, check_step_multiple, make_algorithm, whole_steps)
from .checks import check_keys, check_settable, check_value, expect, number, split_reference
from .errors import ScenarioError
from .fmu_file import FmuDescription, FmuSpec, describe_fmu
from .variables import Variable, expand_names, suggest

__all__ = ["Scenario", "InstanceSpec", "FmuSpec", "read_document", "apply_overrides",
           "override_summary",
           "parse_system", "FmuResolver"]

_TOP_KEYS = {"title", "simulation", "algorithm_options", "fmus", "instances", "connections",
             "record"}
_SIM_KEYS = {"start_time", "stop_time", "step_size", "output_interval", "seed", "algorithm", "order",
             "init_order"}
_INSTANCE_KEYS = {"fmu", "step_multiple", "parameters"}
_RECORD_KEYS = {"signals", "format", "chunk_rows"}
_CONNECTION_KEYS = {"from", "to"}
_RECORD_FORMATS = ("hdf5", "csv")
#: the largest `record.chunk_rows`: a million rows of 100 signals buffer 0.8 GB
_MAX_CHUNK_ROWS = 1_000_000

#: callable(key, table of [fmus.<key>], base_dir) → FmuSpec
FmuResolver = Callable[[str, Mapping, Path], FmuSpec]


@dataclasses.dataclass
class InstanceSpec:
    name: str
    fmu: str
    step_multiple: int
    #: scalar variable name → value, in the order given (ranges expanded)
    parameters: dict[str, Any]


@dataclasses.dataclass
class Scenario:
    """A loaded and checked scenario (see the module docstring for the generic schema).

    ``postprocess`` holds the settings of the layer above (opaque to the core: stored in the
    manifest and the results file so that a run can be post-processed later).
    """

    text: str
    path: Path | None
    title: str
    start_time: float
    stop_time: float
    step_size: float
    output_interval: float
    output_stride: int
    n_steps: int
    seed: int | None
    algorithm: str
    algorithm_options: dict[str, Any]
    order: list[str]
    init_order: list[str] | None
    fmus: dict[str, FmuSpec]
    instances: dict[str, InstanceSpec]
    connections: list[Connection]
    record: list[tuple[str, Variable]] = dataclasses.field(default_factory=list)
    record_format: str = "hdf5"
    #: rows buffered between writes of the results file (its HDF5 chunk size); None: the
    #: writer's default (:data:`~ocsim.cosim.results.writers.HDF5_CHUNK_ROWS`)
    record_chunk_rows: int | None = None
    postprocess: dict[str, Any] = dataclasses.field(default_factory=dict)
    #: the dotted-key overrides applied to the document (`ocsim run --set`, `ocsim.run(set=...)`)
    overrides: dict[str, Any] = dataclasses.field(default_factory=dict)

    def variables(self, instance: str) -> dict[str, Variable]:
        return self.fmus[self.instances[instance].fmu].description.variables

    def kind_of(self, instance: str) -> str:
        return self.fmus[self.instances[instance].fmu].kind

    def make_algorithm(self) -> FixedStepAlgorithm:
        return make_algorithm(
            self.algorithm, self.step_size, start_time=self.start_time,
            step_multiples={n: i.step_multiple for n, i in self.instances.items()},
            order=self.order, init_order=self.init_order, **self.algorithm_options,
        )


# ---------------------------------------------------------------------------------------------
# the document
# ---------------------------------------------------------------------------------------------


def read_document(text: str, *, path: Path | None = None,
                  overrides: Mapping[str, Any] | None = None) -> tuple[dict, str]:
    """Parse scenario TOML ``text`` and apply ``overrides``; returns (document, text), the text
    with the overrides recorded at its end (as comments) for the manifest."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario `{path or '<text>'}` is not valid TOML: {exc}") from None
    if overrides:
        apply_overrides(doc, overrides)
        doc["title"] = f"{default_title(doc, path)} [{override_summary(overrides)}]"
        text = text.rstrip("\n") + "\n\n# overrides applied by the caller (not TOML of this file):\n" + \
            "".join(f"#   {k} = {v!r}\n" for k, v in overrides.items())
    return doc, text


def default_title(doc: Mapping, path: Path | None) -> str:
    """The scenario's ``title``, else its file name without suffix, else "scenario"."""
    return str(doc.get("title", path.stem if path else "scenario"))


def override_summary(overrides: Mapping[str, Any]) -> str:
    """``overrides`` as a short text for a title: ``wind.mean_speed = 30, simulation.seed = 2``
    (``instances.`` and ``.parameters`` left out), so that the plots of a ``--set`` run do not
    show the base scenario's values alone."""
    def short(key: str) -> str:
        if key.startswith("instances."):
            key = key[len("instances."):].replace(".parameters.", ".", 1)
        return key
    return ", ".join(f"{short(k)} = {v!r}" if isinstance(v, str) else f"{short(k)} = {v}"
                     for k, v in overrides.items())


def apply_overrides(doc: dict, overrides: Mapping[str, Any]) -> dict:
    """Set dotted keys of a parsed scenario document in place (tables are created as needed).

    The last part may contain dots inside a quoted FMI name only if given as the whole rest
    after ``parameters.``: ``instances.catenary.parameters.dropper_x[2]`` sets one parameter.
    """
    for key, value in overrides.items():
        parts = key.split(".")
        if "parameters" in parts:  # an FMI name after `parameters.` is kept whole
            i = parts.index("parameters")
            parts = parts[:i + 1] + [".".join(parts[i + 1:])]
        if len(parts) < 2 or any(not p for p in parts):
            raise ScenarioError(f"override `{key}` must be a dotted key such as "
                                "`simulation.step_size`", key=key)
        table = doc
        for part in parts[:-1]:
            nxt = table.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise ScenarioError(f"override `{key}`: `{part}` is not a table", key=key)
            table = nxt
        table[parts[-1]] = value
    return doc


def _resolve_by_path(key: str, table: Mapping, base_dir: Path) -> FmuSpec:
    """Default FMU resolver: ``[fmus.<key>] path`` (required), read as it is."""
    check_keys(table, {"path"}, f"[fmus.{key}]")
    if "path" not in table:
        raise ScenarioError(f"`fmus.{key}.path` is required", key=f"fmus.{key}.path")
    path = Path(table["path"])
    path = path if path.is_absolute() else base_dir / path
    if not path.exists():
        raise ScenarioError(f"FMU `{key}` not found at `{path}`", key=f"fmus.{key}.path")
    return FmuSpec(key, key, path, {}, describe_fmu(path))


def parse_system(doc: Mapping, *, text: str, path: Path | None = None, base_dir=".",
                 resolve_fmu: FmuResolver | None = None, layer_tables: Iterable[str] = (),
                 complete: Callable[[Mapping, Scenario], list[str]] | None = None) -> Scenario:
    """Check a scenario document and build the :class:`Scenario`.

    Parameters
    ----------
    resolve_fmu : callable(key, table, base_dir) → FmuSpec, optional
        Turns one ``[fmus.<key>]`` table into an FMU file and its description (default: the
        ``path`` key as it is). A layer that builds FMUs on demand passes its own.
    layer_tables : iterable of str
        Top-level tables owned by the layer above (checked there, not here).
    complete : callable(document, scenario) → list of str, optional
        Called once instances and connections are checked and before the record is expanded;
        may add parameters and ``scenario.postprocess`` and returns signal patterns recorded in
        addition to ``[record] signals``.
    """
    base_dir = Path(base_dir)
    check_keys(doc, _TOP_KEYS | set(layer_tables), "the scenario")
    for table in ("simulation", "algorithm_options", "fmus", "instances", "record", *layer_tables):
        expect(doc.get(table, {}), dict, table)
    expect(doc.get("connections", []), list, "connections", items=dict)
    expect(doc.get("title", ""), str, "title")
    sim = _parse_simulation(doc.get("simulation", {}))
    resolve_fmu = resolve_fmu or _resolve_by_path
    fmus = {key: resolve_fmu(key, expect(table, dict, f"fmus.{key}"), base_dir)
            for key, table in doc.get("fmus", {}).items()}
    instances = _parse_instances(doc.get("instances", {}), fmus, sim["seed"])
    order = _instance_order(doc.get("simulation", {}), "order", instances) or list(instances)
    init_order = _instance_order(doc.get("simulation", {}), "init_order", instances)
    scenario = Scenario(
        text=text, path=path, title=default_title(doc, path),
        order=order, init_order=init_order, fmus=fmus, instances=instances,
        connections=_parse_connections(doc.get("connections", []), fmus, instances),
        algorithm_options=dict(doc.get("algorithm_options", {})), **sim)
    extra_signals = complete(doc, scenario) if complete else []
    rec = doc.get("record", {})
    check_keys(rec, _RECORD_KEYS, "[record]")
    fmt = rec.get("format", "hdf5")
    if not isinstance(fmt, str) or fmt not in _RECORD_FORMATS:
        raise ScenarioError(f"`record.format` must be one of {_RECORD_FORMATS}, got {fmt!r}"
                            f"{suggest(str(fmt), _RECORD_FORMATS)}", key="record.format")
    scenario.record_format = fmt
    chunk = rec.get("chunk_rows")
    if chunk is not None and (type(chunk) is not int or not 1 <= chunk <= _MAX_CHUNK_ROWS):
        raise ScenarioError(f"`record.chunk_rows` (rows buffered between writes of the results "
                            f"file) must be an integer from 1 to {_MAX_CHUNK_ROWS}, got "
                            f"{chunk!r}", key="record.chunk_rows")
    scenario.record_chunk_rows = chunk
    signals = expect(rec.get("signals", []), list, "record.signals", items=str)
    scenario.record = expand_record(list(signals) + list(extra_signals), scenario)
    return scenario


def _parse_simulation(sim: Mapping) -> dict:
    check_keys(sim, _SIM_KEYS, "[simulation]")
    start = number(sim, "start_time", "simulation", 0.0)
    stop = number(sim, "stop_time", "simulation")
    h = number(sim, "step_size", "simulation", positive=True)
    if stop <= start:
        raise ScenarioError(f"`simulation.stop_time` = {stop!r} must be > `start_time` = {start!r}",
                            key="simulation.stop_time")
    n_steps = whole_steps((stop - start) / h, f"(`stop_time` − `start_time`) / `step_size` = "
                          f"({stop!r} − {start!r}) / {h!r}", "simulation.stop_time")
    out_dt = number(sim, "output_interval", "simulation", h, positive=True)
    stride = whole_steps(out_dt / h, f"`output_interval` / `step_size` = {out_dt!r} / {h!r}",
                         "simulation.output_interval")
    seed = sim.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ScenarioError(f"`simulation.seed` = {seed!r} must be an integer ≥ 0", key="simulation.seed")
    algorithm = sim.get("algorithm", "gauss-seidel")
    algorithm_class(algorithm, "simulation.algorithm")
    return dict(start_time=start, stop_time=stop, step_size=h, output_interval=stride * h,
                output_stride=stride, n_steps=n_steps, seed=seed, algorithm=algorithm)


def _parse_instances(instances_doc: Mapping, fmus: Mapping[str, FmuSpec], seed) -> dict:
    if not instances_doc:
        raise ScenarioError("the scenario has no `[instances.<name>]` table", key="instances")
    instances: dict[str, InstanceSpec] = {}
    for name, table in instances_doc.items():
        where = f"instances.{name}"
        expect(table, dict, where)
        if "." in name:
            raise ScenarioError(f"instance name `{name}` must not contain `.`", key=where)
        check_keys(table, _INSTANCE_KEYS, f"[{where}]")
        fmu_key = table.get("fmu", name)
        if not isinstance(fmu_key, str) or fmu_key not in fmus:
            raise ScenarioError(f"`{where}.fmu` = {fmu_key!r} is not a table of [fmus]"
                                f"{suggest(str(fmu_key), fmus)}", key=f"{where}.fmu")
        m = check_step_multiple(table.get("step_multiple", 1), f"{where}.step_multiple")
        variables = fmus[fmu_key].description.variables
        params = expand_parameters(expect(table.get("parameters", {}), dict, f"{where}.parameters"),
                                   variables, where)
        if seed is not None and "seed" in variables and "seed" not in params:
            params["seed"] = check_value(variables["seed"], seed, "simulation.seed")
        instances[name] = InstanceSpec(name, fmu_key, m, params)
    return instances


def _instance_order(sim: Mapping, name: str, instances) -> list | None:
    """Instance names from the globs of `simulation.<name>`, each once, all of them listed."""
    if name not in sim:
        return None
    key = f"simulation.{name}"
    out = []
    for pat in expect(sim[name], list, key, items=str):
        for n in expand_names(pat, instances, what=f"instance in `{key}`", key=key):
            if n not in out:
                out.append(n)
    return check_order(out, instances, key)


def _parse_connections(table: list, fmus: Mapping[str, FmuSpec],
                       instances: Mapping[str, InstanceSpec]) -> list[Connection]:
    def vars_of(inst):
        return fmus[instances[inst].fmu].description.variables

    connections: list[Connection] = []
    fed: dict[tuple[str, str], str] = {}
    for i, c in enumerate(table):
        where = f"connections[{i}]"
        check_keys(c, _CONNECTION_KEYS, where)
        if "from" not in c or "to" not in c:
            raise ScenarioError(f"`{where}` needs `from` and `to`", key=where)
        (si, sv) = split_reference(c["from"], f"{where}.from")
        (ti, tv) = split_reference(c["to"], f"{where}.to")
        for inst, k in ((si, "from"), (ti, "to")):
            if inst not in instances:
                raise ScenarioError(f"`{where}.{k}`: unknown instance `{inst}`"
                                    f"{suggest(inst, instances)}", key=f"{where}.{k}")
        srcs = expand_names(sv, vars_of(si), what=f"variable of `{si}` in `{where}.from`",
                            key=f"{where}.from")
        tgts = expand_names(tv, vars_of(ti), what=f"variable of `{ti}` in `{where}.to`",
                            key=f"{where}.to")
        if len(srcs) != len(tgts):
            raise ScenarioError(f"`{where}`: `{c['from']}` has {len(srcs)} variables but `{c['to']}` "
                                f"has {len(tgts)} (rule: equal counts)", key=where)
        for s_name, t_name in zip(srcs, tgts):
            conn = Connection(si, vars_of(si)[s_name], ti, vars_of(ti)[t_name])
            check_connection(conn)
            if (ti, t_name) in fed:
                raise ScenarioError(f"input `{ti}.{t_name}` is fed twice: by `{fed[(ti, t_name)]}` "
                                    f"and by `{si}.{s_name}` (rule: one source per input)", key=where)
            fed[(ti, t_name)] = f"{si}.{s_name}"
            connections.append(conn)
        for t_name in tgts:
            if t_name in instances[ti].parameters:
                raise ScenarioError(f"input `{ti}.{t_name}` is connected and also given as a "
                                    "parameter (rule: one or the other)", key=where)
    return connections


def expand_record(wanted: list[str], scenario: Scenario) -> list[tuple[str, Variable]]:
    """Recorded signals from ``instance.variable`` patterns (instance globs, ranges), each
    once, in the order given."""
    record: list[tuple[str, Variable]] = []
    seen = set()
    for i, ref in enumerate(wanted):
        key = f"record.signals[{i}]"
        inst_pat, var_pat = split_reference(ref, key)
        for inst in expand_names(inst_pat, scenario.instances, what="instance in `record.signals`",
                                 key=key):
            variables = scenario.variables(inst)
            try:
                names = expand_names(var_pat, variables, what=f"variable of `{inst}`", key=key)
            except ScenarioError:
                if any(ch in inst_pat for ch in "*?"):
                    continue  # a glob over instances may include instances without the variable
                raise
            for n in names:
                if (inst, n) not in seen:
                    seen.add((inst, n))
                    record.append((inst, variables[n]))
    return record


def expand_parameters(table: Mapping, variables: Mapping[str, Variable], where: str) -> dict:
    """``[instances.<name>.parameters]`` with ranges expanded and every value checked."""
    out: dict[str, Any] = {}
    for pattern, value in table.items():
        key = f"{where}.parameters.{pattern}"
        names = expand_names(pattern, variables, what=f"parameter of `{where.split('.', 1)[1]}`",
                             key=key)
        if isinstance(value, list):
            if len(value) != len(names):
                raise ScenarioError(f"`{key}` has {len(value)} values for {len(names)} variables "
                                    "(rule: one value per variable, or a single value)", key=key)
            values = value
        else:
            values = [value] * len(names)
        for n, v in zip(names, values):
            out[n] = check_settable(variables[n], v, key)
    return out


__all__ += ["expand_record", "expand_parameters", "FmuDescription"]
