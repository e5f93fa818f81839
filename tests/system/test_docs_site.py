"""The documentation site builds in strict mode: a broken link or anchor, a page missing from
the nav, a name mkdocstrings cannot find, or a scenario/study key the parsers and the docs
disagree on (docs/reference_gen.py) fails the build, so it fails this test.

The FMU variable page is generated from FMUs built for the test (a temporary folder, never the
repository's build/). About 25 s on 2 cores, most of it the three FMU builds.
"""
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _need(module: str):
    try:
        __import__(module)
    except ImportError:
        if os.environ.get("CI"):
            pytest.fail(f"`{module}` is missing: the test extra installs the docs extra")
        pytest.skip(f"`{module}` is not installed (pip install -e \".[docs]\")")


def test_the_site_builds_strict_with_every_generated_page(tmp_path):
    for module in ("mkdocs", "material", "mkdocstrings_handlers.python"):
        _need(module)
    site = tmp_path / "site"
    env = {**os.environ, "OCSIM_DOCS_FMU_DIR": str(tmp_path / "fmus"),
           "NO_MKDOCS_2_WARNING": "1"}
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict",
                           "--site-dir", str(site)], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-4000:]
    pages = {p.relative_to(site).as_posix() for p in site.rglob("*.html")}
    for page in ("index.html", "getting-started.html", "concepts/index.html",
                 "reference/scenario-keys.html", "reference/study-keys.html",
                 "reference/fmu-variables.html", "reference/cli.html", "reference/api.html",
                 "validation/index.html", "validation/studies.html", "models/catenary.html",
                 "SPEC.html", "FMI-NOTES.html", "journal/index.html", "documents.html"):
        assert page in pages, f"{page} not built"
    variables = (site / "reference" / "fmu-variables.html").read_text()
    assert "wind_vx[1…102]" in variables and "contact_force" in variables
    # the READMEs' figures are on the validation pages, and load (files beside the pages)
    studies = (site / "validation" / "studies.html").read_text()
    assert "../assets/studies/figures/wind_speed_boxplots.png" in studies
    assert (site / "assets" / "studies" / "figures" / "wind_speed_boxplots.png").is_file()
