"""The study table and its ensemble aggregates.

``STUDY/table.csv`` and ``STUDY/table.parquet``: one row per case — ``case``, ``point``, one
column per axis (its value; an array value as JSON text), ``seed``, ``status`` ("completed",
"failed", "pending", "running"), ``message`` (why a case failed), ``wall_time_s``, ``worker``
and every summary quantity (:func:`ocsim.line.study.case_folder.flatten_summary`).

``STUDY/aggregates.csv`` and ``.parquet``: one row per point over its completed seeds —
the axis values, ``n`` (completed seeds), and for every quantity ``<q>.mean``, ``<q>.std``
(sample standard deviation across seeds, ddof = 1) and ``<q>.ci95`` (half-width of the 95 %
confidence interval of the mean, Student t: t₀.₉₇₅,ₙ₋₁ · std / √n; empty for n < 2).

Both files are rewritten whole (temporary file, then rename) each time a case lands, so a
reader never sees half a file and an interrupted study keeps the table of its finished cases.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

__all__ = ["case_row", "frame", "write_table", "write_frame", "aggregate", "t_quantile", "TABLE_COLUMNS"]

#: the leading columns of the table, before the axes and the quantities
TABLE_COLUMNS = ("case", "point", "seed", "status", "message", "wall_time_s", "worker")


def _axis_cell(v):
    return json.dumps(v) if isinstance(v, list) else v


def case_row(info: Mapping, quantities: Mapping, axis_names: Sequence[str]) -> dict:
    """One table row from a ``case.json`` content and the case's flattened summary."""
    values = dict(info.get("values") or [])
    worker = info.get("worker") or {}
    row = {"case": info.get("id"), "point": info.get("point"), "seed": info.get("seed"),
           "status": info.get("status"), "message": info.get("message"),
           "wall_time_s": info.get("wall_time_s"),
           "worker": f"{worker.get('host')}:{worker.get('pid')}" if worker else None}
    for n in axis_names:
        row[n] = _axis_cell(values.get(n))
    row.update(quantities)
    return row


def frame(rows: Iterable[Mapping], axis_names: Sequence[str]):
    import pandas as pd

    rows = list(rows)
    lead = ["case", "point", *axis_names, "seed", "status", "message", "wall_time_s", "worker"]
    rest: list[str] = []
    for r in rows:
        rest += [k for k in r if k not in lead and k not in rest]
    df = pd.DataFrame(rows, columns=lead + rest)
    for c in ("point", "seed"):
        df[c] = df[c].astype("Int64")
    return df


def _atomic(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    write(tmp)
    tmp.replace(path)


def write_frame(df, out_dir: Path, stem: str) -> list[Path]:
    """``stem.csv`` and ``stem.parquet`` in ``out_dir``, each written atomically."""
    out_dir = Path(out_dir)
    csv, parquet = out_dir / f"{stem}.csv", out_dir / f"{stem}.parquet"
    _atomic(csv, lambda p: df.to_csv(p, index=False, float_format="%.17g"))
    _atomic(parquet, lambda p: df.to_parquet(p, index=False))
    return [csv, parquet]


def write_table(rows: Iterable[Mapping], axis_names: Sequence[str], out_dir: Path):
    """Write the study table and its aggregates; returns (table, aggregates) DataFrames."""
    df = frame(rows, axis_names)
    write_frame(df, out_dir, "table")
    agg = aggregate(df, axis_names)
    write_frame(agg, out_dir, "aggregates")
    return df, agg


def t_quantile(n: int) -> float:
    """t₀.₉₇₅ with n − 1 degrees of freedom (NaN for n < 2)."""
    if n < 2:
        return math.nan
    from scipy.stats import t

    return float(t.ppf(0.975, n - 1))


def aggregate(df, axis_names: Sequence[str]):
    """Mean, standard deviation (ddof = 1) and 95 % CI half-width of the mean of every numeric
    quantity per point, over the point's completed cases (see the module docstring)."""
    import pandas as pd

    skip = set(TABLE_COLUMNS) | set(axis_names)
    done = df[(df["status"] == "completed") & df["point"].notna()]
    quantities = [c for c in df.columns if c not in skip and c != "sim_time_s"
                  and pd.api.types.is_numeric_dtype(df[c])]
    out = []
    for point, g in done.groupby("point", sort=True):
        row = {"point": int(point), **{n: g[n].iloc[0] for n in axis_names}, "n": len(g)}
        for q in quantities:
            x = g[q].to_numpy(dtype=float)
            x = x[np.isfinite(x)]
            tq = t_quantile(x.size)
            mean = float(np.mean(x)) if x.size else math.nan
            std = float(np.std(x, ddof=1)) if x.size >= 2 else math.nan
            row[f"{q}.mean"] = mean
            row[f"{q}.std"] = std
            row[f"{q}.ci95"] = tq * std / math.sqrt(x.size) if x.size >= 2 else math.nan
        out.append(row)
    cols = ["point", *axis_names, "n"] + [f"{q}.{s}" for q in quantities
                                           for s in ("mean", "std", "ci95")]
    return pd.DataFrame(out, columns=cols)
