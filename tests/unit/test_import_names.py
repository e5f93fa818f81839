"""The installed import names are ocsim's own (issue 22): ``import ocsim`` is the master (the
folder ``orchestrator/``), the model packages are ``ocsim_wind``, ``ocsim_catenary``,
``ocsim_pantograph``; nothing installs or imports a generic name (``orchestrator``,
``wind_model``, ...) that could collide with another project's in one environment."""
from __future__ import annotations

import ast
import importlib
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
OWN = ("ocsim", "ocsim_wind", "ocsim_catenary", "ocsim_pantograph")
OLD = ("orchestrator", "wind_model", "catenary_model", "pantograph_model")


def _owned(name: str) -> bool:
    return name == "ocsim" or name.startswith("ocsim_") or name.startswith("ocsim.")


def test_the_installed_distribution_has_only_ocsim_top_level_names():
    dist = metadata.distribution("ocsim")
    top = set((dist.read_text("top_level.txt") or "").split())
    assert top == set(OWN), top
    # the console script is the API's command line
    scripts = {e.name: e.value for e in dist.entry_points if e.group == "console_scripts"}
    assert scripts == {"ocsim": "ocsim.cli:main"}


def test_pyproject_declares_only_ocsim_names_mapped_onto_the_repository_folders():
    tool = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert all(_owned(p) for p in tool["packages"]), tool["packages"]
    dirs = tool["package-dir"]
    assert dirs["ocsim"] == "orchestrator"
    for name in OWN[1:]:
        kind = name.removeprefix("ocsim_")
        assert dirs[name] == f"fmus/{kind}/{kind}_model"
    # every package folder of the tree is installed (no subpackage left out)
    for name, folder in dirs.items():
        for init in (REPO / folder).rglob("__init__.py"):
            sub = ".".join([name, *init.parent.relative_to(REPO / folder).parts])
            assert sub in tool["packages"], f"{sub} ({init.parent}) is not installed"


@pytest.mark.parametrize("name", OWN)
def test_each_name_imports_from_this_checkout(name):
    module = importlib.import_module(name)
    assert Path(module.__file__).resolve().is_relative_to(REPO), module.__file__


def test_the_old_generic_names_are_not_importable_in_a_fresh_interpreter():
    code = ("import importlib.util, json, sys; print(json.dumps({n: importlib.util.find_spec(n) "
            f"is not None for n in {list(OLD)!r}}}))")
    # run outside the repository: its folder on sys.path would expose orchestrator/ as a folder
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=REPO.parent, check=True)
    assert proc.stdout.strip() == '{"orchestrator": false, "wind_model": false, ' \
                                  '"catenary_model": false, "pantograph_model": false}'


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append(node.module)
    return out


def test_no_test_benchmark_or_master_module_imports_an_old_name():
    files = [p for d in ("tests", "bench", "orchestrator", "fmus") for p in (REPO / d).rglob("*.py")
             if p.resolve() != Path(__file__).resolve()]   # this file names them
    bad = [f"{p.relative_to(REPO)}: import {m}" for p in files for m in _imports(p)
           if m.split(".")[0] in OLD]
    assert not bad, "\n".join(bad)
    # nor runs one as a module (`python -m orchestrator.cli`)
    text = {p: p.read_text(encoding="utf-8") for p in files}
    runs = [f"{p.relative_to(REPO)}" for p, t in text.items()
            if any(f'"-m", "{old}.' in t or f"-m {old}." in t for old in OLD)]
    assert not runs, runs


def test_the_public_api_lists_its_names():
    import ocsim

    for name in ocsim.__all__:
        assert getattr(ocsim, name) is not None
    assert {"run", "open_run", "study", "open_study", "build", "Run", "Study",
            "UsageError", "RunFailed", "Interrupted", "BuildError", "NotARunError",
            "DamagedResultsError", "NewerFormatError"} <= set(ocsim.__all__)
    # every error the API raises is one the command line maps to its exit code
    for name in ("UsageError", "NotARunError", "DamagedResultsError", "NewerFormatError"):
        assert getattr(ocsim, name).exit_code == 2
    for name in ("RunFailed", "BuildError"):
        assert issubclass(getattr(ocsim, name), ocsim.OcsimError)
        assert getattr(ocsim, name).exit_code == 1
    assert ocsim.Interrupted("x").exit_code == 130
