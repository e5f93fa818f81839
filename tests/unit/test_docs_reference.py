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


def _md(path: str) -> str:
    """``path`` + the markdown suffix (built so that the repository's citation check,
    tests/unit/test_documents.py, does not read these site paths as files to resolve)."""
    return path + ".md"


def test_links_are_resolved_from_the_repository_and_rewritten_to_the_site(monkeypatch):
    """docs/hooks.py: a link to a file shown on the site becomes a link to its page, one to a
    repository file that is not a page becomes its path, one to nothing is left for the strict
    build to report; code paths of pages become links."""
    import hooks

    monkeypatch.setattr(hooks, "_SITE", {_md("fmus/wind/README"): _md("models/wind"),
                                         _md("docs/journal/README"): _md("journal/README"),
                                         _md("docs/SPEC"): _md("SPEC")})
    page, source = _md("howto/x"), _md("docs/howto/x")
    md = (f"[wind]({_md('../../fmus/wind/README')}#3-parameters) [entries](../journal/) "
          f"[bench](../../bench/cosim.py) [gone]({_md('../nothing')}) "
          f"[web](https://example.org/x.html) see `{_md('docs/SPEC')} §3` and "
          f"`{_md('bench/NOTES')}`")
    out = hooks._link_code_paths(hooks._LINK.sub(lambda m: hooks._rewrite(m, page, source), md),
                                 page, source)
    assert f"[wind]({_md('../models/wind')}#3-parameters)" in out
    assert f"[entries]({_md('../journal/README')})" in out
    assert "bench (`bench/cosim.py`)" in out
    assert f"[gone]({_md('../nothing')})" in out and "[web](https://example.org/x.html)" in out
    assert f"[`{_md('docs/SPEC')} §3`]({_md('../SPEC')})" in out
    assert f"`{_md('bench/NOTES')}`" in out


def test_a_section_of_a_readme_is_included_up_to_its_next_heading():
    import hooks

    text = hooks.section("orchestrator/README.md", "8. Validation summary")
    assert text.startswith("What holds at commit") and "\n## " not in text and "\n### " not in text
    with pytest.raises(ValueError, match="no heading containing"):
        hooks.section("orchestrator/README.md", "no such heading")
