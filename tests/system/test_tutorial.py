"""The tutorial notebook (docs/tutorial.py, jupytext percent format) runs from top to bottom
on the defaults, in a fresh kernel, from a copy of scenarios/ and studies/ (its FMUs and runs
land in the temporary folder), and shows what it says: the EN 50318 statistics, the contact
force plotted from the xarray Dataset, the quick study's aggregates.

About 1–2 minutes on 2 cores (the FMU builds, 4.6 s of the EN 50318 case, 4 wind cases of 8 s
on 2 workers); the executed notebook is kept beside the screenshots (``screenshots`` fixture).
"""
import os
import shutil
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def test_the_tutorial_runs_and_shows_its_results(tmp_path, screenshots):
    for module in ("jupytext", "nbclient", "ipykernel"):
        try:
            __import__(module)
        except ImportError:
            if os.environ.get("CI"):
                pytest.fail(f"`{module}` is missing: the test extra installs it")
            pytest.skip(f"`{module}` is not installed")
    import jupytext
    import nbformat
    from nbclient import NotebookClient

    shutil.copytree(REPO / "scenarios", tmp_path / "scenarios")
    shutil.copytree(REPO / "studies", tmp_path / "studies")
    nb = jupytext.read(REPO / "docs" / "tutorial.py")
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code")  # stored bare
    t0 = time.perf_counter()
    NotebookClient(nb, timeout=900, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    wall = time.perf_counter() - t0
    kept = screenshots / "tutorial.ipynb"
    nbformat.write(nb, kept)
    print(f"tutorial executed in {wall:.0f} s; the executed notebook: {kept}")

    def text(cell):
        return "".join(o.get("text", "") + "".join(str(v) for v in o.get("data", {}).values())
                       for o in cell.get("outputs", []))

    code = [c for c in nb.cells if c.cell_type == "code"]
    outputs = [text(c) for c in code]
    assert any("mean" in o and "range 110 – 120" in o for o in outputs)      # the statistics
    assert sum("in" == line.split()[-1] for o in outputs for line in o.splitlines()
               if "range" in line) == 8                                       # 8 of 8 inside
    assert any("[N] —" in o or "N — " in o for o in outputs)                  # unit, description
    images = [o for c in code for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert len(images) == 1                                                   # the force plot
    assert any("b_g.mean" in o for o in outputs)                              # the aggregates
    assert (tmp_path / "out" / "tutorial" / "wind_speed-quick" / "index.html").is_file()
    assert (tmp_path / "out" / "tutorial" / "en50318_300" / "results.h5").is_file()
