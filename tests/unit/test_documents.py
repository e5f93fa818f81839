"""Every document the repository cites is in the repository, and the tree names no machine and
no branch.

Read: every tracked text file (``git ls-files``; binary files and files missing from the working
tree are skipped). Four rules, one test each; a failure lists ``file:line: citation -> what is
wrong``, one line per place to fix.

(a) **Project documents.** ``FMI-NOTES``, ``REFERENCE-DATA`` and ``SPEC`` (optionally ``.md``)
    name ``docs/<NAME>.md``. A number after the name, with or without ``§``, ``point``,
    ``points``, ``section`` (``FMI-NOTES 2``, ``FMI-NOTES.md point 7``, ``REFERENCE-DATA §3``,
    ``SPEC §4.4``), names a section: the document must have a heading numbered so
    (``## 2. ...``, ``### 4.4 ...``). Lists and ranges are read whole (``SPEC.md §3, §4.2``,
    ``points 2-6``: every number in between). The citation may wrap onto the next comment line.
(b) **Markdown files of the repository.** An explicit path (``fmus/catenary/README.md §6.1``,
    ``orchestrator/cosim/SSP.md``, ``docs/journal/<file>.md``) resolves from the repository root
    or, failing that, from the citing file's folder (a relative link). A bare name
    (``ARCHITECTURE.md``, ``README.md``) is the nearest file of that name up the citing file's
    folders; it starts with a capital or a digit, as every markdown file of the tree does
    (``self.md`` is an attribute). The informal forms ``catenary README``, ``pantograph
    README``, ``wind README`` (``fmus/<kind>/README.md``), ``orchestrator README``, ``studies
    README``, ``top-level README`` (the repository's ``README.md``) and a bare ``README``
    (the nearest up the folders) count too. A section is ``§N``/``§N.M`` (or a dotted ``N.M``
    without ``§``): a heading with that number must exist. A quoted title right after the
    citation (``README, "Rebuilding after a change"``) must be contained in a heading or in the
    bold lead of a paragraph. A relative markdown link (``[entries](journal/)``) must point at a
    file or folder of the repository, or at a page the documentation site generates
    (``docs/site_pages.py``).
(c) **No absolute path of a machine.** Refused: a path from the root into a work area
    (``work``, the folder itself too), into the administrator's or a user's home (``root/…``,
    ``home/<user>``, ``Users/…``, a Windows user folder), and any *named* folder under the
    system's temporary folder. Allowed: the temporary folder itself, bare (``HOME=/tmp`` for a
    subprocess that needs a writable home, ``tests/unit/test_cli_readonly.py``), and the
    administrator's home named as a place ("the interpreter lives under /root"): each is the
    same on every POSIX machine and names nobody's files. Code that needs a folder of its own
    makes one (``tempfile``, pytest's ``tmp_path``), so a named folder under the temporary
    folder in a tracked file is always a place on one machine (a worktree, a run folder);
    example commands write relative folders (``--out runs/x``). ``~`` paths (a user's own
    cache) are not machine paths. URLs are not read.
(d) **No branch names.** ``branch <name>`` fires when the name is quoted or in backticks, or
    holds a digit, a hyphen or a slash (``branch w61b``, ``(branch heldy-stop18)``); "a branch
    on the kind of right-hand side", "this branch", "branch-free" do not. The names of the
    development branches merged so far (:data:`KNOWN_BRANCHES`, the ones that are not English
    words) fire anywhere as whole words.

This file is the one tracked file not scanned: it holds an example of every form each rule
reads or refuses (the self-tests at the end check that the rules read them as stated).

Run alone: ``python -m pytest -q -n 0 tests/unit/test_documents.py``.
"""
from __future__ import annotations

import re
import subprocess
from functools import lru_cache
from pathlib import Path, PurePosixPath

import pytest

REPO = Path(__file__).resolve().parents[2]
THIS = PurePosixPath("tests/unit/test_documents.py")

#: the project's documents and where they live
DOCUMENTS = {"FMI-NOTES": "docs/FMI-NOTES.md", "REFERENCE-DATA": "docs/REFERENCE-DATA.md",
             "SPEC": "docs/SPEC.md"}
#: informal README names -> the README they mean
README_OF = {"catenary": "fmus/catenary/README.md", "pantograph": "fmus/pantograph/README.md",
             "wind": "fmus/wind/README.md", "orchestrator": "orchestrator/README.md",
             "studies": "studies/README.md", "top-level": "README.md"}
#: development branches merged into main (git log) whose names are not English words
KNOWN_BRANCHES = ("heldy-stop18", "w61b", "fastlim", "aerolin", "fast2p", "fast3", "fast4",
                  "kern6", "over3", "over4", "rel2", "rel3", "rel4", "aero5", "m61", "crash3",
                  "onepass", "twopanto", "wind2", "fmu-contract", "fast-catenary", "ecos-fix")

# -- reading the tree ---------------------------------------------------------------------------


@lru_cache(maxsize=None)
def tracked_texts() -> tuple:
    """(repository path, text) of every tracked file that exists and is UTF-8 text, but this
    one (module docstring)."""
    out = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True)
    files = []
    for name in sorted(set(out.stdout.decode().split("\0")) - {"", str(THIS)}):
        path = REPO / name
        if not path.is_file():
            continue
        data = path.read_bytes()
        if b"\0" in data:
            continue
        try:
            files.append((PurePosixPath(name), data.decode("utf-8")))
        except UnicodeDecodeError:
            continue
    return tuple(files)


_URL = re.compile(r"\b[a-z][a-z+.-]*://[^\s)>\]\"'`]+")


def _mask_urls(text: str) -> str:
    """``text`` with every URL blanked (same length: offsets and line numbers hold)."""
    return _URL.sub(lambda m: " " * len(m.group()), text)


def _line(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


_FENCE = re.compile(r"^\s*(```|~~~)")
_HEADING = re.compile(r"^#{1,6}\s+(.*?)\s*#*\s*$")
_HEADING_NUMBER = re.compile(r"^(?:§\s*)?(\d+(?:\.\d+)*)\.?(?=[\s:—–)-]|$)")
_BOLD_LEAD = re.compile(r"^\s*(?:[-*]\s+)?\*\*(.+?)\*\*")


@lru_cache(maxsize=None)
def headings(path: Path) -> tuple:
    """(numbers, titles) of the markdown headings of ``path`` (fenced code skipped): numbers
    as strings ("6", "6.1"); titles normalised (:func:`_norm`), with the bold lead of each
    paragraph (``**The abort at exit, found: ...**``), which these documents use as a titled
    paragraph."""
    numbers, titles, fenced = set(), [], False
    for line in path.read_text(encoding="utf-8").splitlines():
        if _FENCE.match(line):
            fenced = not fenced
            continue
        m = None if fenced else _HEADING.match(line)
        bold = None if fenced or m else _BOLD_LEAD.match(line)
        if bold:
            titles.append(_norm(bold.group(1)))
        if m:
            n = _HEADING_NUMBER.match(m.group(1))
            if n:
                numbers.add(n.group(1))
            titles.append(_norm(m.group(1)))
    return frozenset(numbers), tuple(titles)


def _norm(text: str) -> str:
    return " ".join(re.sub(r"[`*_]", "", text).lower().split())


# -- citations ------------------------------------------------------------------------------------

_NUM = r"\d+(?:\.\d+)*"
#: between a name and its section: blanks, or a line end followed by a comment leader
_GAP = r"[ \t]*(?:\n[ \t]*(?:#:?|//|\*|>)?[ \t]*)?"
_DOC = re.compile(r"(?<![\w-])(FMI-NOTES|REFERENCE-DATA|SPEC)(?:\.md)?(?![\w-])")
_DOC_SECTION = re.compile(rf"{_GAP}(§\s*|(?:points?|sections?)\s+)?({_NUM})(?:\s*[-–]\s*({_NUM}))?")
_MORE = re.compile(rf"\s*(?:,|and|or|&)\s*(§\s*)?({_NUM})(?:\s*[-–]\s*({_NUM}))?")
_PATH = re.compile(r"(?<![\w./~:-])((?:\.{1,2}/)*(?:[\w-][\w.-]*/)*[\w-][\w.-]*\.md)(?![\w(-]|\.\w)")
_INFORMAL = re.compile(r"(?:(?<![\w-])((?i:catenary|pantograph|wind|orchestrator|studies|top-level))\s+)?"
                       r"(?<![\w/.-])README(?![\w-]|\.md)")
_FILE_SECTION = re.compile(rf"{_GAP}(?:§\s*({_NUM})|(\d+\.\d+(?:\.\d+)*))(?!\w|\.\d)")
_FILE_MORE = re.compile(rf"\s*(?:,|and|or|&)\s*§\s*({_NUM})")
_LINK = re.compile(r"\]\(\s*<?([^)>\s#]+)>?(?:#[^)\s]*)?(?:\s+\"[^\"]*\")?\s*\)")
_TITLE = re.compile(r"(?:,\s*|\s*\(\s*)[\"“]([^\"”\n]{3,100})[\"”]")


def _numbers(first: str, last: str | None) -> list:
    """The section numbers of ``first`` or of the range ``first``-``last``."""
    if last is None:
        return [first]
    if first.isdigit() and last.isdigit() and int(first) <= int(last):
        return [str(n) for n in range(int(first), int(last) + 1)]
    return [first, last]


def document_citations(text: str):
    """(offset, cited text, document name, section numbers) of every project-document
    citation in ``text`` (rule a)."""
    text = _mask_urls(text)
    for m in _DOC.finditer(text):
        sections, end = [], m.end()
        s = _DOC_SECTION.match(text, end)
        if s:
            sections += _numbers(s.group(2), s.group(3))
            end = s.end()
            marker = (s.group(1) or "").strip()
            plural = marker in ("points", "sections")
            while marker.startswith("§") or plural:
                more = _MORE.match(text, end)
                if not more or not (more.group(1) or plural):
                    break
                sections += _numbers(more.group(2), more.group(3))
                end = more.end()
        yield m.start(), " ".join(text[m.start():end].split()), m.group(1), sections


def _sections_after(text: str, end: int):
    """Section numbers and a quoted title cited right after a file name ending at ``end``."""
    sections, title = [], None
    s = _FILE_SECTION.match(text, end)
    if s:
        sections.append(s.group(1) or s.group(2))
        end = s.end()
        while s.group(1):
            more = _FILE_MORE.match(text, end)
            if not more:
                break
            sections.append(more.group(1))
            end = more.end()
    t = _TITLE.match(text, end)
    if t:
        title = t.group(1)
        end = t.end()
    return sections, title, end


def file_citations(text: str):
    """(offset, cited text, kind, target, sections, title) of every citation of a markdown
    file in ``text`` (rule b). ``kind`` is "path" (``target`` as written) or "readme"
    (``target`` a repository path, or None for the nearest README)."""
    text = _mask_urls(text)
    for m in _PATH.finditer(text):
        name = m.group(1)
        if PurePosixPath(name).stem in DOCUMENTS:
            continue                                  # rule (a) reads these
        if "/" not in name and not name[0].isupper() and not name[0].isdigit():
            continue                                  # ``self.md``: an attribute, not a file
        sections, title, end = _sections_after(text, m.end())
        yield m.start(), " ".join(text[m.start():end].split()), "path", m.group(1), sections, title
    for m in _INFORMAL.finditer(text):
        sections, title, end = _sections_after(text, m.end())
        target = README_OF[m.group(1).lower()] if m.group(1) else None
        yield m.start(), " ".join(text[m.start():end].split()), "readme", target, sections, title


@lru_cache(maxsize=None)
def _site() -> dict:
    import runpy

    return runpy.run_path(str(REPO / "docs" / "site_pages.py"))


def site_pages() -> frozenset:
    """``docs/<page>`` of every page the documentation site generates (docs/site_pages.py):
    a link of docs/ to one resolves on the site, where it exists."""
    return frozenset(f"docs/{p}" for p in _site()["GENERATED"])


def site_copies() -> dict:
    """``docs/<page>`` → the repository file the site shows there (docs/site_pages.py)."""
    return {f"docs/{page}": source for source, page in _site()["COPIES"].items()}


def link_failures(files) -> list:
    """Relative markdown links (``[text](journal/)``, ``[x](../ARCHITECTURE.md#one-run)``) of
    the markdown files whose target is not in the repository (rule b)."""
    out = []
    for path, text in files:
        if path.suffix != ".md":
            continue
        for m in _LINK.finditer(_mask_urls(text)):
            target = m.group(1)
            if re.match(r"[a-z][a-z+.-]*:", target) or not target.strip():
                continue                                  # a URL or mailto:
            parts = _normal_parts(path.parent / target)
            if parts and parts[0] == "..":
                why = "outside the repository"
            elif (REPO / PurePosixPath(*parts)).exists():
                continue
            elif PurePosixPath(*parts).as_posix() in site_pages():
                continue                                  # made by the site's build
            else:
                why = "does not exist"
            out.append(f"{path}:{_line(text, m.start())}: link ({target}) -> {why}")
    return out


def _nearest(folder: PurePosixPath, name: str) -> PurePosixPath | None:
    """The nearest ``folder/.../name`` up from ``folder`` to the repository root."""
    for parent in (folder, *folder.parents):
        candidate = parent / name
        if (REPO / candidate).is_file():
            return candidate
    return None


def resolve(citing: PurePosixPath, kind: str, target: str | None) -> tuple:
    """(repository path or None, why not) of a file citation made in ``citing``."""
    folder = citing.parent
    if kind == "readme":
        if target is not None:
            return (PurePosixPath(target), "") if (REPO / target).is_file() else (
                None, f"{target} does not exist")
        found = _nearest(folder, "README.md")
        return (found, "") if found else (None, "no README.md up the folders")
    if "/" not in target:
        found = _nearest(folder, target)
        return (found, "") if found else (None, f"no {target} in {folder} or a folder above")
    escapes = False
    # mkdocs.yml names the site's pages relative to docs/
    bases = (PurePosixPath(), folder) + ((PurePosixPath("docs"),) if citing.name == "mkdocs.yml"
                                         else ())
    for base in bases:
        candidate = PurePosixPath(*_normal_parts(base / target))
        if candidate.parts and candidate.parts[0] == "..":
            escapes = True
        elif (REPO / candidate).is_file():
            return candidate, ""
        elif candidate.as_posix() in site_copies():           # the site's page of a README
            return PurePosixPath(site_copies()[candidate.as_posix()]), ""
        elif candidate.as_posix() in site_pages():
            return candidate, "generated"
    if escapes:
        return None, f"{target} is outside the repository"
    return None, f"{target} does not exist (from the root or from {folder})"


def _normal_parts(path: PurePosixPath) -> list:
    parts: list = []
    for part in path.parts:
        if part == "..":
            if parts and parts[-1] != "..":
                parts.pop()
            else:
                parts.append("..")
        elif part != ".":
            parts.append(part)
    return parts


def _section_problems(path: PurePosixPath, sections, title) -> list:
    numbers, titles = headings(REPO / path)
    problems = [f"{path} has no heading numbered {n}" for n in sections if n not in numbers]
    if title and not any(_norm(title) in t for t in titles):
        problems.append(f'{path} has no heading containing "{title}"')
    return problems


def document_failures(files) -> list:
    out = []
    for path, text in files:
        for pos, cited, name, sections in document_citations(text):
            doc = PurePosixPath(DOCUMENTS[name])
            if not (REPO / doc).is_file():
                problems = [f"{doc} does not exist"]
            else:
                problems = _section_problems(doc, sections, None)
            out += [f"{path}:{_line(text, pos)}: {cited!r} -> {p}" for p in problems]
    return out


def file_failures(files) -> list:
    out = []
    for path, text in files:
        for pos, cited, kind, target, sections, title in file_citations(text):
            found, why = resolve(path, kind, target)
            if why == "generated":      # a page the site's build writes: no section to check
                problems = ([f"{found} is generated by the site's build: cite it without a "
                             "section"] if sections or title else [])
            else:
                problems = [why] if found is None else _section_problems(found, sections, title)
            if found is not None and kind == "readme" and target is None and problems:
                problems = [f"{p} (a bare README is the nearest one up: {found})"
                            for p in problems]
            out += [f"{path}:{_line(text, pos)}: {cited!r} -> {p}" for p in problems]
    return out


# -- machine paths and branch names -------------------------------------------------------------

_MACHINE_PATH = re.compile(
    r"(?<![\w.~$/-])(?:/wor[k](?![\w-])|/(?:roo[t]|User[s])/|/hom[e]/[A-Za-z_][\w.-]*"
    r"|/tm[p]/[\w.-]+|[A-Za-z]:\\+User[s]\b)")
_PATH_TAIL = re.compile(r"[^\s`'\"),;]*")
_BRANCH = re.compile(r"\bbranch(?:es)?\s+([`'\"(]*)([A-Za-z][\w./-]*[\w])")
_KNOWN = re.compile(r"(?<![\w-])(" + "|".join(map(re.escape, KNOWN_BRANCHES)) + r")(?![\w-])")


def machine_paths(text: str):
    """(offset, path) of every absolute machine path in ``text`` (rule c)."""
    text = _mask_urls(text)
    for m in _MACHINE_PATH.finditer(text):
        yield m.start(), m.group() + _PATH_TAIL.match(text, m.end()).group()


def branch_names(text: str):
    """(offset, what) of every branch named in ``text`` (rule d)."""
    text = _mask_urls(text)
    for m in _BRANCH.finditer(text):
        quote, name = m.group(1), m.group(2)
        if quote.strip("(") or re.search(r"[\d/-]", name) or name in KNOWN_BRANCHES:
            yield m.start(), m.group().strip()
    for m in _KNOWN.finditer(text):
        before = text[max(0, m.start() - 40):m.start()]
        if not re.search(r"\bbranch(?:es)?\s+[`'\"(]*$", before):   # counted above
            yield m.start(), m.group()


def _report(failures: list, what: str) -> None:
    if failures:
        pytest.fail(f"{len(failures)} {what}:\n" + "\n".join(failures), pytrace=False)


# -- the tree -----------------------------------------------------------------------------------


def test_every_cited_project_document_and_section_exists():
    _report(document_failures(tracked_texts()),
            "citations of FMI-NOTES / REFERENCE-DATA / SPEC that do not resolve")


def test_every_cited_markdown_file_and_section_exists():
    _report(file_failures(tracked_texts()) + link_failures(tracked_texts()),
            "citations of markdown files that do not resolve")


def test_no_absolute_path_of_a_machine():
    _report([f"{path}:{_line(text, pos)}: {found}" for path, text in tracked_texts()
             for pos, found in machine_paths(text)],
            "absolute paths of a machine (write a path relative to the repository or a "
            "placeholder)")


def test_no_branch_names():
    _report([f"{path}:{_line(text, pos)}: {found}" for path, text in tracked_texts()
             for pos, found in branch_names(text)],
            "branch names (say what the change is, or cite its journal entry)")


# -- the rules are not vacuous ----------------------------------------------------------------


def test_document_citation_forms_are_read():
    text = ("FMI-NOTES 2 and FMI-NOTES.md point 7; REFERENCE-DATA §3, SPEC.md §3, §4.2;\n"
            "FMI-NOTES.md points 2-4; (SPEC: sweeps) SPECTRA[name]; REFERENCE-DATA.md\n"
            "#: §6 wraps\n")
    got = [(name, sections) for _, _, name, sections in document_citations(text)]
    assert got == [("FMI-NOTES", ["2"]), ("FMI-NOTES", ["7"]), ("REFERENCE-DATA", ["3"]),
                   ("SPEC", ["3", "4.2"]), ("FMI-NOTES", ["2", "3", "4"]), ("SPEC", []),
                   ("REFERENCE-DATA", ["6"])]


def test_file_citation_forms_are_read():
    text = ('see fmus/catenary/README.md §6.1, orchestrator/README.md §2 and §2.1, '
            'catenary README 6.8, wind README; README, "Rebuilding after a change"; '
            'the top-level README §2; '
            "self.md = x; inst.md.modelVariables; https://example.org/x/README.md §9")
    got = [(kind, target, sections, title)
           for _, _, kind, target, sections, title in file_citations(text)]
    assert got == [("path", "fmus/catenary/README.md", ["6.1"], None),
                   ("path", "orchestrator/README.md", ["2", "2.1"], None),
                   ("readme", "fmus/catenary/README.md", ["6.8"], None),
                   ("readme", "fmus/wind/README.md", [], None),
                   ("readme", None, [], "Rebuilding after a change"),
                   ("readme", "README.md", ["2"], None)]


def test_a_missing_section_or_file_is_reported_with_its_line():
    files = [(PurePosixPath("orchestrator/x.py"),
              "ok\n# SPEC §99 and orchestrator/README.md §99.9\n# see nothere/NOPE.md\n")]
    docs = document_failures(files)
    assert docs == ["orchestrator/x.py:2: 'SPEC §99' -> docs/SPEC.md has no heading numbered 99"] \
        or docs == ["orchestrator/x.py:2: 'SPEC §99' -> docs/SPEC.md does not exist"]
    assert link_failures([(PurePosixPath("docs/x.md"), "[a](../ARCHITECTURE.md#one-run) "
                           "[b](https://example.org/y.md) [c](missing.md)")]) == [
        "docs/x.md:1: link (missing.md) -> does not exist"]
    found = file_failures(files)
    assert found[0] == ("orchestrator/x.py:2: 'orchestrator/README.md §99.9' -> "
                        "orchestrator/README.md has no heading numbered 99.9")
    assert found[1].startswith("orchestrator/x.py:3: 'nothere/NOPE.md' -> nothere/NOPE.md "
                               "does not exist")


def test_machine_path_and_branch_rules():
    slash = "/"
    bad = [f"{slash}work{slash}main", f"{slash}root{slash}.cache", f"{slash}home{slash}ana",
           f"{slash}Users{slash}bo", f"{slash}tmp{slash}wt-runs", "C:\\Users\\bo"]
    good = ["HOME=" + slash + "tmp ", "--root runs/x", f"lives under {slash}root, mode 0700", "orchestrator/work_dir", "~/.cache/ocsim",
            f"https://example.org{slash}work{slash}x", "tmp_path / 'x'"]
    assert [len(list(machine_paths(t))) for t in bad] == [1] * len(bad)
    assert [len(list(machine_paths(t))) for t in good] == [0] * len(good)
    fires = ["(branch w61b)", "branch `heldy-stop18`", "branch fastlim", "on branch over3",
             "the fast3 pass"]
    quiet = ["a branch on the kind of right-hand side", "this branch", "branch-free",
             "with two branches:", "the branches are predictable", "fast2 = _model()"]
    assert [len(list(branch_names(t))) for t in fires] == [1] * len(fires)
    assert [len(list(branch_names(t))) for t in quiet] == [0] * len(quiet)
