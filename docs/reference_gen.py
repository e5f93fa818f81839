"""The generated reference pages of the documentation site (run by ``docs/hooks.py`` at every
``mkdocs build``; also importable alone, ``tests/unit/test_docs_reference.py``).

- **Scenario and study keys** come from the code that parses them: the schema blocks of the
  parsing modules' docstrings (``ocsim.cosim.system``, ``ocsim.line.scenario``,
  ``ocsim.line.study.spec``) give each key's example and description, and the key sets
  the parsers check (``_SIM_KEYS``, ``_POST_KEYS``, ``_AXIS_KEYS``, …) say which keys exist.
  A key parsed but not documented, or documented but not parsed, is a :class:`DriftError`,
  which fails the build: the page cannot drift from the parser.
- **Algorithm options** come from the keyword parameters of each algorithm class and the
  "Parameters" section of its docstring (an option without a description is a DriftError).
- **FMU variables** come from the built FMUs' ``modelDescription.xml`` (vector variables
  ``name[1]`` … ``name[N]`` collapsed into one row with their index range).
- **The command line** comes from ``ocsim.cli.make_parser()``.
"""
from __future__ import annotations

import argparse
import dataclasses
import inspect
import re
from pathlib import Path
from typing import Iterable, Mapping

__all__ = ["DriftError", "SchemaKey", "schema_from_docstring", "scenario_reference",
           "study_reference", "fmu_variables_reference", "cli_reference"]


class DriftError(Exception):
    """A documented key that is not parsed, or a parsed key that is not documented."""


@dataclasses.dataclass
class SchemaKey:
    table: str          # "" for the top level, "simulation", "fmus.<key>", "axes", …
    key: str
    example: str
    description: str
    required: bool


_TABLE = re.compile(r"^\s*(\[\[?)\s*([^\]\s]+)\s*\]\]?\s*(?:#\s?(.*))?$")
_KEY = re.compile(r'^\s*("[^"]+"|[A-Za-z_]\w*)\s*=\s*(.*)$')
#: concrete table names of the docstring examples → the generic name of the reference
_GENERIC = {"fmus.catenary": "fmus.<key>", "instances.catenary": "instances.<name>",
            "instances.catenary.parameters": "instances.<name>.parameters"}


def _blocks(doc: str) -> list[str]:
    """The ``.. code-block:: toml`` blocks of a docstring (indented text after the marker)."""
    out, lines, i = [], doc.splitlines(), 0
    while i < len(lines):
        if lines[i].strip().startswith(".. code-block:: toml"):
            i += 1
            block = []
            while i < len(lines) and (not lines[i].strip() or lines[i].startswith("    ")):
                block.append(lines[i][4:] if lines[i].startswith("    ") else "")
                i += 1
            out.append("\n".join(block))
        else:
            i += 1
    return out


def _split_value(rest: str) -> tuple[str, str]:
    """(value, comment) of the right-hand side of ``key = value  # comment`` (a ``#`` inside
    a quoted string is part of the value)."""
    quote = None
    for j, ch in enumerate(rest):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return rest[:j].rstrip(), rest[j + 1:].strip()
    return rest.rstrip(), ""


def schema_from_docstring(doc: str) -> list[SchemaKey]:
    """Every key of the TOML schema blocks of ``doc``, with its table, example and comment
    (comment lines right below a key continue its description)."""
    keys: list[SchemaKey] = []
    for block in _blocks(doc):
        table, last = "", None
        for line in block.splitlines():
            stripped = line.strip()
            if not stripped:
                last = None
                continue
            m = _TABLE.match(line)
            if m:
                table, last = _GENERIC.get(m.group(2), m.group(2)), None
                continue
            if stripped.startswith("#"):
                if last is not None:
                    last.description = (last.description + " " + stripped[1:].strip()).strip()
                continue
            km = _KEY.match(line)
            if km:
                value, comment = _split_value(km.group(2))
                required = "*required*" in comment
                comment = re.sub(r"\s+([;,])", r"\1",
                                 comment.replace("*required*", "")).strip().lstrip(",;: ")
                last = SchemaKey(table, km.group(1).strip('"'), value, comment, required)
                keys.append(last)
    return keys


def _merge(*lists: Iterable[SchemaKey]) -> list[SchemaKey]:
    """Keys of several docstrings; a key in two (``[fmus.<key>] path``) keeps the longer text."""
    out: dict[tuple[str, str], SchemaKey] = {}
    for keys in lists:
        for k in keys:
            old = out.get((k.table, k.key))
            if old is None or len(k.description) > len(old.description):
                out[(k.table, k.key)] = k
    return list(out.values())


def check_tables(keys: list[SchemaKey], parsed: Mapping[str, set], where: str) -> None:
    """Documented keys of each table == the keys its parser checks, else DriftError."""
    problems = []
    for table, code in parsed.items():
        doc = {k.key for k in keys if k.table == table}
        prefix = f"{table}." if table else ""      # a sub-table is a key of its table
        doc |= {k.table[len(prefix):].split(".")[0] for k in keys
                if k.table.startswith(prefix) and k.table != table}
        for name in sorted(set(code) - doc):
            problems.append(f"`{name}` of [{table or 'top level'}] is parsed but not documented")
        for name in sorted(doc - set(code)):
            problems.append(f"`{name}` of [{table or 'top level'}] is documented but not parsed")
    if problems:
        raise DriftError(f"{where}: " + "; ".join(problems) + " (fix the docstring's schema or "
                         "the parser's key set)")


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _table_md(keys: list[SchemaKey], table: str) -> str:
    rows = [k for k in keys if k.table == table]
    lines = ["| key | example | what |", "|---|---|---|"]
    for k in rows:
        req = " **required**" if k.required else ""
        lines.append(f"| `{_md_cell(k.key)}`{req} | `{_md_cell(k.example)}` | "
                     f"{_md_cell(k.description)} |")
    return "\n".join(lines)


def algorithm_options() -> list[tuple[str, str, str, str]]:
    """(algorithm, option, default, description) of every ``[algorithm_options]`` key: the
    keyword parameters of each algorithm class that the scenario does not set itself."""
    from ocsim.cosim.algorithm import ALGORITHMS

    set_by_scenario = {"step_size", "start_time", "step_multiples", "order", "init_order",
                       "kwargs"}
    out = []
    for name, cls in ALGORITHMS.items():
        described = {}
        for klass in cls.__mro__:
            described = {**_numpydoc_parameters(klass.__doc__ or ""), **described}
        seen = set()
        for klass in cls.__mro__:
            init = klass.__dict__.get("__init__")
            if init is None:
                continue
            for p in inspect.signature(init).parameters.values():
                if p.kind != p.KEYWORD_ONLY or p.name in set_by_scenario or p.name in seen:
                    continue
                seen.add(p.name)
                if p.name not in described:
                    raise DriftError(f"option `{p.name}` of algorithm `{name}` "
                                     f"({klass.__qualname__}) has no description in the "
                                     "class docstring's Parameters")
                out.append((name, p.name, repr(p.default), described[p.name]))
    return out


def _numpydoc_parameters(doc: str) -> dict[str, str]:
    """name → description of a numpydoc "Parameters" section (``a, b : type`` lines too)."""
    lines = inspect.cleandoc(doc).splitlines()
    out, names, i = {}, None, 0
    while i < len(lines) and lines[i].strip() != "Parameters":
        i += 1
    i += 2
    while i < len(lines):
        line = lines[i]
        if line and not line.startswith(" "):
            if re.match(r"^[-=]{3,}$", lines[i + 1] if i + 1 < len(lines) else ""):
                break
            names = [n.strip() for n in line.split(":")[0].split(",")]
            for n in names:
                out[n] = ""
        elif names and line.strip():
            for n in names:
                out[n] = (out[n] + " " + line.strip()).strip()
        i += 1
    return out


def scenario_reference() -> str:
    """The page of every scenario key (see the module docstring)."""
    from ocsim.cosim import system
    from ocsim.line import fmu_files, scenario

    keys = _merge(schema_from_docstring(system.__doc__), schema_from_docstring(scenario.__doc__))
    parsed = {"": system._TOP_KEYS | {"line", "postprocess"},
              "simulation": system._SIM_KEYS, "instances.<name>": system._INSTANCE_KEYS,
              "connections": system._CONNECTION_KEYS, "record": system._RECORD_KEYS,
              "fmus.<key>": fmu_files._FMU_KEYS, "line": set(scenario.LINE_PARAMETERS),
              "postprocess": scenario._POST_KEYS}
    check_tables(keys, parsed, "scenario schema")
    out = ["# Scenario keys", "",
           "Every key a scenario file (TOML) may hold, generated at each build of this site "
           "from the parsers' own key sets and the schema in the docstrings of "
           "`ocsim.cosim.system` (the generic co-simulation) and "
           "`ocsim.line.scenario` (the overhead line): the build fails when the two "
           "disagree. Paths are relative to the scenario file; `ocsim run --set KEY=VALUE` "
           "overrides any key with its dotted name (`simulation.stop_time`, "
           "`instances.wind.parameters.mean_speed`).", ""]
    titles = {"": "Top level", "simulation": "`[simulation]`: time and coupling",
              "algorithm_options": "`[algorithm_options]`",
              "fmus.<key>": "`[fmus.<key>]`: one table per FMU file",
              "instances.<name>": "`[instances.<name>]`: one table per instance",
              "instances.<name>.parameters": "`[instances.<name>.parameters]`",
              "connections": "`[[connections]]`: output → input",
              "record": "`[record]`: what is written to the results file",
              "line": "`[line]`: the geometry every FMU shares",
              "postprocess": "`[postprocess]`: the summary and the plots"}
    order = ["", "simulation", "algorithm_options", "fmus.<key>", "instances.<name>",
             "instances.<name>.parameters", "connections", "record", "line", "postprocess"]
    for table in order:
        out += [f"## {titles[table]}", ""]
        if table == "algorithm_options":
            out += ["Passed to the algorithm of `simulation.algorithm` (from the keyword "
                    "parameters of each algorithm class and their docstrings):", "",
                    "| algorithm | option | default | what |", "|---|---|---|---|"]
            out += [f"| `{a}` | `{o}` | `{_md_cell(d)}` | {_md_cell(t)} |"
                    for a, o, d, t in algorithm_options()]
        elif table == "instances.<name>.parameters":
            out += ["Any parameter (or input, as a start value) of the instance's FMU, by its "
                    "FMI name; `name[*]` sets a whole vector from a list or one value. Every "
                    "parameter with its unit, default and rule: "
                    "[FMU variables](fmu-variables.md). Examples:", "", _table_md(keys, table)]
        else:
            out.append(_table_md(keys, table))
        out.append("")
    return "\n".join(out)


def study_reference() -> str:
    """The page of every study key (see the module docstring)."""
    from ocsim.line.study import claims, spec

    keys = schema_from_docstring(spec.__doc__)
    parsed = {"": spec._TOP_KEYS, "axes": spec._AXIS_KEYS, "ensemble": spec._ENSEMBLE_KEYS,
              "baseline": spec._BASELINE_KEYS, "quick": spec._QUICK_KEYS,
              "plots": spec._PLOT_KEYS, "seed_values": spec._SEED_VALUE_KEYS,
              "claims": claims.CLAIM_KEYS}
    check_tables(keys, parsed, "study schema")
    out = ["# Study keys", "",
           "Every key a study file (TOML, `ocsim study STUDY.toml`) may hold, generated at each "
           "build of this site from the key sets `ocsim.line.study.spec` checks and the "
           "schema in its docstring (the build fails when they disagree). A *point* is one "
           "combination of axis values, a *case* one point with one seed: one ordinary run "
           "folder. Paths are relative to the study file.", ""]
    titles = {"": "Top level", "set": "`[set]`: overrides of every case", "axes": "`[[axes]]`",
              "ensemble": "`[ensemble]`", "baseline": "`[baseline]`", "quick": "`[quick]`",
              "plots": "`[plots]`", "seed_values": "`[[seed_values]]`",
              "claims": "`[[claims]]`: the seed's claims, judged on `index.html`"}
    for table in ["", "set", "axes", "ensemble", "baseline", "quick", "plots", "seed_values",
                  "claims"]:
        out += [f"## {titles[table]}", "", _table_md(keys, table), ""]
        if table == "claims":
            out += ["Trends: " + ", ".join(f"`{t}`" for t in claims.TRENDS) + ". How a "
                    "verdict is reached:", "", inspect.cleandoc(claims.__doc__).split("\n\n", 1)[1],
                    ""]
    return "\n".join(out)


def fmu_variables_reference(fmus: Mapping[str, Path], counts_note: str) -> str:
    """The page of every variable of the built FMUs ``fmus`` (kind → path)."""
    from fmpy import read_model_description

    out = ["# FMU variables", "",
           "Every variable of the three FMUs, read from the `modelDescription.xml` of FMUs "
           f"built for this page ({counts_note}). A vector `name[i]` is one row with its index "
           "range; the counts that fix the ranges are build options (`ocsim build --spans S "
           "--wind-points-per-span P --droppers-per-span D --pantographs K`). Descriptions "
           "start with the unit. Parameters are set in a scenario under "
           "`[instances.<name>.parameters]` ([scenario keys](scenario-keys.md)).", ""]
    for kind, path in fmus.items():
        md = read_model_description(str(path))
        about, _, built = (md.description or "").partition(" Built with ")
        counts = re.search(r"counts=(\{[^}]*\})", built)
        out += [f"## {md.modelName} (`{kind}`)", "", _md_cell(about), "",
                f"Built here with the counts `{counts.group(1)}`." if counts else "", "",
                f"FMI {md.fmiVersion} co-simulation, model identifier "
                f"`{md.coSimulation.modelIdentifier}`, generated by {md.generationTool}.", ""]
        groups: dict[str, list] = {}
        for v in md.modelVariables:
            base = re.sub(r"\[\d+\]$", "", v.name)
            groups.setdefault(base, []).append(v)
        for causality in ("parameter", "input", "output", "local"):
            rows = [(b, vs) for b, vs in groups.items() if vs[0].causality == causality]
            if not rows:
                continue
            out += [f"### {causality.capitalize()}s", "",
                    "| name | type | variability | start | description |", "|---|---|---|---|---|"]
            for base, vs in rows:
                idx = [int(m.group(1)) for v in vs if (m := re.search(r"\[(\d+)\]$", v.name))]
                name = f"{base}[{min(idx)}…{max(idx)}]" if idx and len(vs) > 1 else vs[0].name
                starts = {str(v.start) for v in vs if v.start is not None}
                start = next(iter(starts)) if len(starts) == 1 else ("per index" if starts else "")
                desc = _vector_description(vs)
                out.append(f"| `{name}` | {vs[0].type} | {vs[0].variability} | "
                           f"{_md_cell(start)} | {_md_cell(desc)} |")
            out.append("")
    return "\n".join(out)


def _vector_description(vs) -> str:
    """The description of a vector's first element with the numbers that change from one
    element to the next written as ``i`` ("point 1 (1..51 contact wire)" → "point i (1..51
    contact wire)")."""
    first = vs[0].description or ""
    if len(vs) < 2:
        return first
    a, b = re.split(r"(\d+)", first), re.split(r"(\d+)", vs[1].description or "")
    if len(a) != len(b):
        return first
    return "".join("i" if k % 2 and x != y else x for k, (x, y) in enumerate(zip(a, b)))


def cli_reference() -> str:
    """The page of the command line, from the parser itself."""
    from ocsim.cli import make_parser

    import os

    width = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"        # the same page on every terminal
    try:
        parser = make_parser()
        return _cli_page(parser)
    finally:
        if width is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = width


def _cli_page(parser) -> str:
    out = ["# Command line", "",
           "Generated from `ocsim.cli.make_parser()` at each build of this site: what "
           "`ocsim COMMAND --help` prints.", "", "```text", parser.format_help().rstrip(), "```", ""]
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in sub.choices.items():
        out += [f"## `ocsim {name}`", "", "```text", p.format_help().rstrip(), "```", ""]
    return "\n".join(out)


def tutorial_page() -> str:
    """The tutorial notebook (``docs/tutorial.py``, jupytext percent format) as a page: its
    text and code as written (the test suite executes it: ``tests/system/test_tutorial.py``)."""
    import jupytext

    nb = jupytext.read(Path(__file__).resolve().parent / "tutorial.py")
    for cell in nb.cells:   # the notebook's own note on how to open it stays; no outputs
        cell.outputs = [] if cell.cell_type == "code" else getattr(cell, "outputs", None)
    text = jupytext.writes(nb, fmt="md")
    body = text.split("---\n", 2)[-1] if text.startswith("---") else text
    return (body.strip() + "\n\n---\n\nThe notebook itself: `docs/tutorial.py` "
            "(`jupytext --to notebook docs/tutorial.py`).\n")
