"""``report.html`` of a run (``ocsim report RUN``): the summary table beside the ranges it is
checked against, the plots, the scenario and its overrides, and the facts of the manifest.

One self-contained page in the run folder (:mod:`ocsim.line.html_page`): the plots are
linked relatively, so the folder can be moved or zipped whole. What the page shows comes from
``manifest.json``, ``summary.json`` and the PNGs :func:`ocsim.line.plots.report` wrote;
it reads nothing else and computes no statistic of its own.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping, Sequence

from .en50318 import check_en50318
from .html_page import esc, figure, link, number, page, table, write_page
from .summary_text import SUMMARY_ROWS, format_timing

__all__ = ["write_run_page", "PLOT_CAPTIONS", "overrides_of", "REPORT_PAGE"]

#: the file name of the page in the run folder
REPORT_PAGE = "report.html"

#: what each plot of :func:`ocsim.line.plots.report` shows (file name prefix → caption)
PLOT_CAPTIONS = {
    "contact_force_spectrum_": "Welch spectrum of the raw and the 0–20 Hz filtered contact "
                               "force, with the 20 Hz cut-off and the span-passing frequency "
                               "v/L and its harmonics.",
    "contact_force_": "Contact force over the pantograph's position: raw, filtered 0–20 Hz, "
                      "mean F<sub>m</sub> and F<sub>m</sub> ± 3σ of the evaluated spans "
                      "(shaded), span boundaries dotted (EN 50317 presentation).",
    "support_uplift": "Uplift at each support over time, and its maximum per support; the "
                      "supports of the evaluated spans are marked.",
    "midspan_displacement": "Lateral and vertical displacement of the contact wire at mid-span "
                            "over time, from the still-air equilibrium (seed Fig. 7).",
    "midspan_spectra": "Welch and Yule–Walker AR spectra of the mid-span displacement, mean "
                       "removed (seed Fig. 8).",
    "max_deviation": "Maximum lateral and vertical deviation along the evaluated spans "
                     "(seed Fig. 6).",
    "b_indices": "The seed's eq. 16 indices b<sub>p</sub>, b<sub>v</sub>, b<sub>g</sub> of the "
                 "mid-span displacement (seed Figs. 11, 13, 15).",
}

#: the line the run layer writes before the overrides at the end of the scenario text
#: (:func:`ocsim.cosim.system.read_document`)
_OVERRIDES_MARK = "# overrides applied by the caller (not TOML of this file):"


def caption_of(path: Path) -> str:
    for prefix, text in PLOT_CAPTIONS.items():
        if path.name.startswith(prefix):
            return text
    return esc(path.stem.replace("_", " "))


def overrides_of(scenario_text: str) -> list[tuple[str, str]]:
    """The (key, value as written) overrides recorded at the end of a manifest's scenario
    text (``ocsim run --set``, a study case's values); [] if there are none."""
    if _OVERRIDES_MARK not in scenario_text:
        return []
    out = []
    for line in scenario_text.split(_OVERRIDES_MARK, 1)[1].splitlines():
        line = line.lstrip("#").strip()
        if " = " in line:
            key, value = line.split(" = ", 1)
            out.append((key, value))
    return out


def _statistics(name: str, stats: Mapping, speed) -> str:
    if "error" in stats:
        return f"<h3>{esc(name)}</h3><p class=\"out\">statistics not available: {esc(stats['error'])}</p>"
    ranges = {r["quantity"]: r for r in check_en50318(stats, speed)} if speed else {}
    headers = ["quantity", "unit", "ocsim"] + ([f"EN 50318:2002, {speed} km/h", "in range"]
                                              if ranges else [])
    rows = []
    for key, label, unit, fmt in SUMMARY_ROWS:
        row = [esc(label), esc(unit), number(stats.get(key), fmt)]
        if key in ranges:
            r = ranges[key]
            rng = f"{r['low']:g}" if r["low"] == r["high"] else f"{r['low']:g} – {r['high']:g}"
            row += [esc(rng), '<span class="in">in</span>' if r["inside"]
                    else '<span class="out">OUT</span>']
        elif ranges:
            row += ["—", '<span class="na">not checked</span>']
        rows.append(row)
    spans = stats.get("spans_evaluated")
    head = (f"<h3>{esc(name)}: contact force filtered 0–20 Hz over spans "
            f"{esc(', '.join(map(str, spans or [])))}</h3>")
    text = table(headers, rows, numeric=[False, False, True, True, False])
    if ranges:
        n_in = sum(r["inside"] for r in ranges.values())
        cls = "in" if n_in == len(ranges) else "out"
        text += (f'<p><span class="{cls}">{n_in} of {len(ranges)}</span> quantities inside the '
                 "EN 50318:2002 ranges (REFERENCE-DATA §3; seed Table 6).</p>")
    else:
        text += ("<p class=\"na\">No reference ranges for this run: the scenario sets no "
                 "<code>postprocess.en50318_speed</code> (250 or 300 km/h).</p>")
    return head + text


def _displacements(summary: Mapping) -> str:
    parts = []
    b = summary.get("displacement_indices")
    if b:
        where = "exact mid-span" if b.get("exact_midspan") else "nearest monitor point"
        x = f", X = {b['x']:.1f} m" if b.get("x") is not None else ""
        parts.append(f"<h3>Seed eq. 16 indices, contact wire ({esc(where)}{esc(x)}), from the "
                     f"{esc(b.get('reference', 'equilibrium'))}</h3>")
        parts.append(table(["index", "value [m·s]"],
                           [[esc(k), number(b.get(k))] for k in ("b_p", "b_v", "b_g")],
                           numeric=[False, True]))
    mid = summary.get("midspan_displacement") or {}
    if mid:
        keys = ("mean", "std", "min", "q1", "median", "q3", "max")
        rows = []
        for span, m in mid.items():
            for comp in ("lateral", "vertical"):
                if comp in m:
                    rows.append([esc(span), esc(comp)]
                                + [number(1e3 * m[comp][k], "{:.3g}") if m[comp].get(k) is not None
                                   else "—" for k in keys])
        parts.append("<h3>Mid-span displacement of the contact wire [mm]</h3>")
        parts.append(table(["span", "direction", *keys], rows,
                           numeric=[True, False] + [True] * len(keys)))
    return "".join(parts)


def _facts(manifest: Mapping) -> str:
    """The manifest's facts: one row per scalar entry, then versions, counters, FMUs and the
    results file (new scalar entries of later manifests show up without a change here)."""
    skip = {"scenario", "instances", "fmus", "versions", "counters", "results_file",
            "postprocess", "algorithm_options", "salvage"}
    rows = [[f"<code>{esc(k)}</code>", f'<span class="wrap">{esc(_plain(v))}</span>'
             + (" s" if v is not None and (k in _SECONDS or k.endswith("_s")) else "")]
            for k, v in manifest.items() if k not in skip and not isinstance(v, (dict, list))]
    for group in ("algorithm_options", "postprocess", "versions", "counters", "results_file",
                  "salvage"):
        v = manifest.get(group)
        if isinstance(v, dict) and v:
            rows.append([f"<code>{esc(group)}</code>",
                         esc("; ".join(f"{k} = {_plain(x)}" for k, x in v.items()))])
    out = table(["entry", "value"], rows, key_column=True)
    fmus = manifest.get("fmus")
    if isinstance(fmus, dict) and fmus:
        frows = []
        for key, f in fmus.items():
            opts = (f.get("build_options") or {}) if isinstance(f, dict) else {}
            frows.append([esc(key), esc(f.get("kind")), esc(Path(str(f.get("path", ""))).name),
                          esc(f.get("guid")), esc(f.get("generation_tool")),
                          esc(_plain(opts.get("counts") or "default"))])
        out += "<h3>FMUs</h3>" + table(["table", "kind", "file", "GUID", "generated by",
                                        "build counts"], frows)
    return out


#: the manifest's scalar entries in seconds besides those named ``*_s``
_SECONDS = {"step_size", "output_interval", "start_time", "stop_time"}


def _plain(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (dict, list)):
        return json.dumps(v, ensure_ascii=False)
    return "—" if v is None else str(v)


def write_run_page(run_dir, plots: Sequence[Path], note: str = "") -> Path:
    """Write ``RUN/report.html`` from the run's manifest, summary and ``plots``; returns its
    path. ``note``: what is partial about the run (shown at the top), "" for a complete run."""
    run_dir = Path(run_dir)
    manifest = json.loads((run_dir / "manifest.json").read_text(encoding="utf-8"))
    summary_path = run_dir / "summary.json"
    summary = json.loads(summary_path.read_text(encoding="utf-8")) if summary_path.is_file() else {}
    post = manifest.get("postprocess") or {}
    body = ['<nav><a href="#summary">summary</a><a href="#plots">plots</a>'
            '<a href="#scenario">scenario</a><a href="#manifest">manifest</a></nav>']
    if note:
        body.append(f'<p class="note">{esc(note)}: the statistics and plots cover what was '
                    "simulated, not the whole scenario.</p>")
    body.append('<h2 id="summary">Summary</h2>')
    if not summary:
        body.append("<p class=\"na\">No summary.json in this run folder.</p>")
    for name, stats in (summary.get("pantographs") or {}).items():
        body.append(_statistics(name, stats, post.get("en50318_speed")))
    body.append(_displacements(summary))
    timing = format_timing(summary)
    if timing:
        body.append(f"<p>{esc(timing[0].upper() + timing[1:])}.</p>")
    files = [p for p in ("summary.json", "manifest.json", "results.h5", "results.csv")
             if (run_dir / p).is_file()]
    body.append("<p>Files: " + ", ".join(link(run_dir / p, run_dir, p) for p in files) + "</p>")
    body.append('<h2 id="plots">Plots</h2>')
    if not plots:
        body.append("<p class=\"na\">This run recorded nothing to plot.</p>")
    for p in plots:
        body.append(figure(Path(p), run_dir, caption_of(Path(p)), alt=Path(p).stem))
    text = str(manifest.get("scenario") or "")
    overrides = overrides_of(text)
    body.append('<h2 id="scenario">Scenario</h2>')
    body.append(f"<p>File <code>{esc(manifest.get('scenario_path', '—'))}</code>; "
                + (f"{len(overrides)} override(s) applied on top of it:" if overrides
                   else "no overrides.") + "</p>")
    if overrides:
        body.append(table(["key", "value"], [[f"<code>{esc(k)}</code>", f"<code>{esc(v)}</code>"]
                                            for k, v in overrides], key_column=True))
    body.append(f"<h3>The scenario as run</h3><pre>{esc(text)}</pre>")
    body.append('<h2 id="manifest">Manifest</h2>')
    body.append(_facts(manifest))
    status = manifest.get("status", "?")
    subtitle = (f"Run folder <code>{esc(run_dir.name)}</code>, status <b>{esc(status)}</b>, "
                f"started {esc(manifest.get('started', '—'))}")
    return write_page(run_dir / REPORT_PAGE,
                      page(str(manifest.get("title") or run_dir.name), "\n".join(body),
                           subtitle=subtitle))
