"""MkDocs hooks of the documentation site (``mkdocs.yml``: ``hooks: [docs/hooks.py]``).

At each build:

1. **Generated reference pages** (``docs/reference_gen.py``): the scenario and study keys from
   their parsers, the FMU variables from FMUs built for the build (``build/fmus/docs/``,
   rebuilt when their sources changed; ``OCSIM_DOCS_FMU_DIR`` points at another folder), the
   command line from its parser. They are pages of the build only, never files of the tree.
2. **The repository's READMEs as pages** (:data:`COPIES`): the model READMEs, the master's,
   the studies', ``ARCHITECTURE.md`` and the top-level ``README.md`` (the home page) are read
   where they live, so the site and the repository say the same thing; the images they show
   are copied beside them.
3. **Sections of the READMEs included** in a page by a line ``<!-- include PATH "heading" -->``
   (the validation page shows the READMEs' own validation summaries, not copies of them).
4. **Links rewritten to the site**: a relative link is resolved from the file's place in the
   *repository*; a file that is a page of the site becomes a link to that page, a repository
   file or folder that is not (a script, a scenario) becomes its path in code, and a link to
   nothing is left as it is, so ``mkdocs build --strict`` fails on it.
"""
from __future__ import annotations

import logging
import os
import posixpath
import re
import sys
from pathlib import Path, PurePosixPath

REPO = Path(__file__).resolve().parent.parent
#: the installed names of this checkout's packages (pyproject.toml's package-dir), as links in
#: build/docs-src/: the site documents this checkout, imported (the generated pages) and read
#: by mkdocstrings (mkdocs.yml: `paths: [build/docs-src]`) alike, whatever is installed
PACKAGES = {"ocsim": "orchestrator", "ocsim_wind": "fmus/wind/wind_model",
            "ocsim_catenary": "fmus/catenary/catenary_model",
            "ocsim_pantograph": "fmus/pantograph/pantograph_model"}
SOURCES = REPO / "build" / "docs-src"


def _link_packages() -> None:
    SOURCES.mkdir(parents=True, exist_ok=True)
    for name, folder in PACKAGES.items():
        link, target = SOURCES / name, REPO / folder
        if link.is_symlink() and link.resolve() == target.resolve():
            continue
        if link.is_symlink():
            link.unlink()
        link.symlink_to(target, target_is_directory=True)


if str(Path(__file__).resolve().parent) not in sys.path:
    sys.path.insert(0, str(Path(__file__).resolve().parent))

import reference_gen  # noqa: E402  (the folder above is on the path now)

log = logging.getLogger("mkdocs.hooks.ocsim")

from site_pages import COPIES, GENERATED  # noqa: E402

_LINK = re.compile(r"(!?)\[((?:[^\[\]]|\[[^\]]*\])*)\]\(([^)\s]+)(\s+\"[^\"]*\")?\)")
#: site path of a page → its file in the repository (for resolving its relative links)
_SOURCE: dict[str, str] = {}
#: repository path → site path of every page and copied image
_SITE: dict[str, str] = {}


def _docs_fmus() -> dict[str, Path]:
    """The three FMUs at their default counts, built (or rebuilt when stale) for the build."""
    from ocsim.line.build import build_fmu, FMU_SOURCES
    from ocsim.line.fmu_files import fmu_resolver

    out = Path(os.environ.get("OCSIM_DOCS_FMU_DIR") or REPO / "build" / "fmus" / "docs")
    resolve = fmu_resolver(builder=build_fmu)
    fmus = {}
    for kind in ("wind", "catenary", "pantograph"):
        path = out / f"{FMU_SOURCES[kind].model_identifier}.fmu"
        fmus[kind] = resolve(kind, {"kind": kind, "path": str(path)}, Path(".")).path
    return fmus


def _generate(name: str) -> str:
    if name == "fmu_variables":
        return reference_gen.fmu_variables_reference(
            _docs_fmus(), "default counts: 10 spans, 5 wind points and 5 droppers per span, "
                          "1 pantograph")
    return getattr(reference_gen, name)()


def _repo_links(text: str, source: str):
    """(repository path, is image) of every relative link of ``text`` read at ``source``."""
    for m in _LINK.finditer(text):
        target = m.group(3)
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith(("#", "/")):
            continue
        path = target.split("#", 1)[0]
        if path:
            yield posixpath.normpath(posixpath.join(posixpath.dirname(source), path)), m.group(1)


def on_config(config):
    """Before anything is read: this checkout's packages under their installed names."""
    _link_packages()
    if str(SOURCES) not in sys.path:
        sys.path.insert(0, str(SOURCES))
    return config


def on_files(files, config):
    from mkdocs.structure.files import File

    _SOURCE.clear()
    _SITE.clear()
    for f in list(files):
        if f.src_uri == "README.md":        # docs/README.md: re-added below as documents.md
            files.remove(f)
            continue
        if f.is_documentation_page():
            _SOURCE[f.src_uri] = f"docs/{f.src_uri}"
            _SITE[f"docs/{f.src_uri}"] = f.src_uri
    for repo_path, site_path in COPIES.items():
        text = (REPO / repo_path).read_text(encoding="utf-8")
        files.append(File.generated(config, site_path, content=text))
        _SOURCE[site_path] = repo_path
        _SITE[repo_path] = site_path
    for site_path, name in GENERATED.items():
        files.append(File.generated(config, site_path, content=_generate(name)))
        _SOURCE[site_path] = f"docs/{site_path}"
        _SITE[f"docs/{site_path}"] = site_path
    # the images the copied pages show, beside them (their own folders, under assets/)
    for repo_path in COPIES:
        text = (REPO / repo_path).read_text(encoding="utf-8")
        for target, image in _repo_links(text, repo_path):
            if image and (REPO / target).is_file() and target not in _SITE:
                site = f"assets/{target}"
                files.append(File.generated(config, site, abs_src_path=str(REPO / target)))
                _SITE[target] = site
    return files


def _rewrite(match, page_site: str, source: str) -> str:
    bang, text, target, title = match.group(1), match.group(2), match.group(3), match.group(4)
    if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith(("#", "/")):
        return match.group(0)
    path, _, anchor = target.partition("#")
    if not path:
        return match.group(0)
    repo = posixpath.normpath(posixpath.join(posixpath.dirname(source), path))
    if (REPO / repo).is_dir():
        for index in ("README.md", "index.md"):
            if f"{repo}/{index}" in _SITE:
                repo = f"{repo}/{index}"
                break
    site = _SITE.get(repo)
    if site is not None:
        rel = posixpath.relpath(site, posixpath.dirname(page_site) or ".")
        return f"{bang}[{text}]({rel}{'#' + anchor if anchor else ''}{title or ''})"
    if (REPO / repo).exists():       # a file of the repository that is not a page: its path
        return f"{text} (`{repo}`)" if text.strip("`") != repo else f"`{repo}`"
    return match.group(0)            # a link to nothing: mkdocs reports it, --strict fails


_INCLUDE = re.compile(r'^<!-- include (\S+) "([^"]+)" -->$', re.M)


def section(repo_path: str, title: str) -> str:
    """The text of the markdown file ``repo_path`` under the heading that contains ``title``:
    from the heading (left out) to the next heading (its subsections are not included)."""
    lines = (REPO / repo_path).read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        m = re.match(r"^(#+)\s+(.*)$", line)
        if m and title in m.group(2):
            out = []
            for rest in lines[i + 1:]:
                if re.match(r"^#+\s", rest):
                    break
                out.append(rest)
            return "\n".join(out).strip("\n")
    raise ValueError(f"{repo_path} has no heading containing {title!r} (an include of the "
                     "documentation site)")


_CODE_PATH = re.compile(r"(?<![\[`])`([\w./-]+\.md)((?:\s+§\s?[\d.]+)?)`(?!\]|\()")


def _link_code_paths(markdown: str, site: str, source: str) -> str:
    """A path in code that names a page of the site (`` `docs/performance.md` ``,
    `` `fmus/catenary/README.md §6.1` ``) becomes a link to it (outside fenced code)."""
    out, fenced = [], False
    for line in markdown.split("\n"):
        if re.match(r"^\s*(```|~~~)", line):
            fenced = not fenced
        elif not fenced:
            def repl(m):
                for base in ("", posixpath.dirname(source)):
                    repo = posixpath.normpath(posixpath.join(base, m.group(1)))
                    if repo in _SITE:
                        rel = posixpath.relpath(_SITE[repo], posixpath.dirname(site) or ".")
                        return f"[`{m.group(1)}{m.group(2)}`]({rel})"
                return m.group(0)
            line = _CODE_PATH.sub(repl, line)
        out.append(line)
    return "\n".join(out)


def on_page_markdown(markdown, page, config, files):
    site = page.file.src_uri
    source = _SOURCE.get(site, f"docs/{site}")
    markdown = _LINK.sub(lambda m: _rewrite(m, site, source), markdown)
    markdown = _link_code_paths(markdown, site, source)

    def include(m):   # a section of another file, its links read from that file's place
        text = section(m.group(1), m.group(2))
        text = _LINK.sub(lambda l: _rewrite(l, site, m.group(1)), text)
        return _link_code_paths(text, site, m.group(1))

    return _INCLUDE.sub(include, markdown)
