"""The generated reference pages cannot drift from the code: every scenario and study key the
parsers check is documented in their docstrings' schema and every documented key is parsed
(docs/reference_gen.py, run by the site's build; here without MkDocs, in a second).
"""
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "docs"))

import reference_gen as gen  # noqa: E402


def test_every_scenario_key_is_documented_and_parsed():
    page = gen.scenario_reference()
    for key in ("`stop_time` **required**", "`en50318_speed`", "`counts`", "`from`",
                "`step_multiple`", "| `iterative` | `relaxation` | `1.0` |"):
        assert key in page


def test_every_study_key_is_documented_and_parsed():
    page = gen.study_reference()
    for key in ("`scenario` **required**", "`first_seed`", "`modes_case`", "`baseline`",
                "`tolerance`", "`x_range`"):
        assert key in page


def test_a_parsed_key_without_documentation_fails_the_build():
    keys = gen.schema_from_docstring('''
    .. code-block:: toml

        [simulation]
        stop_time = 1.0     # [s] *required*; more
                            # and the rest
    ''')
    assert (keys[0].table, keys[0].key, keys[0].required) == ("simulation", "stop_time", True)
    assert keys[0].description == "[s]; more and the rest"
    with pytest.raises(gen.DriftError, match=r"`step_size` of \[simulation\] is parsed but not "
                                             r"documented"):
        gen.check_tables(keys, {"simulation": {"stop_time", "step_size"}}, "test")
    with pytest.raises(gen.DriftError, match=r"`stop_time` of \[simulation\] is documented but "
                                             r"not parsed"):
        gen.check_tables(keys, {"simulation": set()}, "test")


def test_an_algorithm_option_without_a_description_fails_the_build(monkeypatch):
    from ocsim.cosim import algorithm

    class Bare(algorithm.GaussSeidelAlgorithm):
        """No parameters documented."""

        def __init__(self, step_size, *, speedup: float = 2.0, **kw):
            super().__init__(step_size, **kw)

    monkeypatch.setitem(algorithm.ALGORITHMS, "bare", Bare)
    with pytest.raises(gen.DriftError, match="option `speedup` of algorithm `bare`"):
        gen.algorithm_options()


def test_the_cli_page_lists_every_command():
    from ocsim.cli import make_parser

    page = gen.cli_reference()
    sub = next(a for a in make_parser()._actions if hasattr(a, "choices") and a.choices)
    for name in sub.choices:
        assert f"## `ocsim {name}`" in page


def test_links_are_resolved_from_the_repository_and_rewritten_to_the_site(monkeypatch):
    """docs/hooks.py: a link to a file shown on the site becomes a link to its page, one to a
    repository file that is not a page becomes its path, one to nothing is left for the strict
    build to report; code paths of pages become links."""
    import hooks

    monkeypatch.setattr(hooks, "_SITE", {"fmus/wind/README.md": "models/wind.md",
                                         "docs/journal/README.md": "journal/README.md",
                                         "docs/SPEC.md": "SPEC.md"})
    md = ("[wind](../../fmus/wind/README.md#3-parameters) [entries](../journal/) "
          "[bench](../../bench/cosim.py) [gone](../nothing.md) [web](https://example.org/x.md) "
          "see `docs/SPEC.md §3` and `bench/README.md`")
    out = hooks._link_code_paths(hooks._LINK.sub(
        lambda m: hooks._rewrite(m, "howto/x.md", "docs/howto/x.md"), md),
        "howto/x.md", "docs/howto/x.md")
    assert "[wind](../models/wind.md#3-parameters)" in out
    assert "[entries](../journal/README.md)" in out
    assert "bench (`bench/cosim.py`)" in out
    assert "[gone](../nothing.md)" in out and "[web](https://example.org/x.md)" in out
    assert "[`docs/SPEC.md §3`](../SPEC.md)" in out and "`bench/README.md`" in out


def test_a_section_of_a_readme_is_included_up_to_its_next_heading():
    import hooks

    text = hooks.section("orchestrator/README.md", "8. Validation summary")
    assert text.startswith("What holds at commit") and "\n## " not in text and "\n### " not in text
    with pytest.raises(ValueError, match="no heading containing"):
        hooks.section("orchestrator/README.md", "no such heading")
