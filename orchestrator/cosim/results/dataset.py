"""A run's results as an :class:`xarray.Dataset`, read lazily from ``results.h5``.

:func:`results_dataset` gives the ``time`` coordinate [s] and one data variable per recorded
variable, named ``instance.variable``. A vector variable (``catenary.cw_dz[1]`` …
``catenary.cw_dz[51]``) is one data variable ``catenary.cw_dz`` along a dimension of its own,
``catenary.cw_dz_index``, whose coordinate is the FMI index i of each recorded element
(ascending). Every variable's attributes: ``units``, ``description`` (the FMU's, from the model
description), ``fmi_type``; a caller may add coordinates along the index (the line layer adds
the position along the line, :mod:`ocsim.line.positions`).

Nothing but ``time`` is read when the Dataset is made: every data variable is backed by the
HDF5 datasets through an :class:`xarray.backends.BackendArray`, and a selection reads only the
rows and columns it needs (``ds["pantograph1.contact_force"].values`` reads that one column;
``ds["catenary.cw_dz"].isel(time=slice(0, 100))`` 100 rows of each of its columns). The file is
opened for each read and closed after it, so a Dataset holds no file handle.

The rows are the exact prefix that is on disk: ``n`` = the shortest of ``/time`` and the
selected columns (they differ only in a file whose writer was killed between two columns'
writes).
"""

from __future__ import annotations

import json
import re
import threading
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from .layout import NP_TYPES

__all__ = ["results_dataset", "split_vector", "index_dim"]

_VECTOR = re.compile(r"^(?P<base>.+)\[(?P<i>\d+)\]$")
_LOCK = threading.Lock()


def split_vector(name: str):
    """``("catenary.cw_dz", 3)`` for ``"catenary.cw_dz[3]"``; ``(name, None)`` for a scalar."""
    m = _VECTOR.match(name)
    return (m.group("base"), int(m.group("i"))) if m else (name, None)


def index_dim(base: str) -> str:
    """The dimension of the vector variable ``base`` (``catenary.cw_dz_index``)."""
    return f"{base}_index"


def _backend_array_class():
    from xarray.backends import BackendArray
    from xarray.core import indexing

    class H5Columns(BackendArray):
        """Columns ``names`` of the results file, rows ``0:n``: 1-D (one column) or 2-D
        (rows × columns); read at indexing, the file opened for that read."""

        def __init__(self, path: Path, names: Sequence[str], n: int, dtype, vector: bool):
            self.path, self.names, self.n, self.vector = Path(path), list(names), int(n), vector
            self.shape = (self.n, len(self.names)) if vector else (self.n,)
            self.dtype = np.dtype(dtype)

        def __getitem__(self, key):
            return indexing.explicit_indexing_adapter(key, self.shape,
                                                      indexing.IndexingSupport.BASIC, self._raw)

        def _raw(self, key: tuple):
            import h5py

            rows = key[0]
            cols = key[1] if self.vector else 0
            picked = self.names[cols] if isinstance(cols, slice) else [self.names[cols]]
            if isinstance(rows, slice):
                start, stop, step = rows.indices(self.n)
                rows = slice(start, stop, step)
            else:
                rows = int(rows) if rows >= 0 else self.n + int(rows)
            with _LOCK, h5py.File(self.path, "r") as f:
                data = [_column(f, name, rows, self.dtype) for name in picked]
            if not self.vector:
                return data[0]
            if isinstance(cols, slice):
                return np.stack(data, axis=-1) if data else np.empty(
                    (len(range(*rows.indices(self.n))) if isinstance(rows, slice) else 0,), self.dtype)
            return data[0]

    return H5Columns, indexing.LazilyIndexedArray


def _column(f, name: str, rows, dtype):
    inst, var = name.split(".", 1)
    ds = f["signals"][inst][var]
    a = ds[rows]
    if ds.attrs.get("type") == "String":
        a = np.array([x.decode() if isinstance(x, bytes) else x for x in np.atleast_1d(a)],
                     dtype=object)
        if not isinstance(rows, slice):
            a = a[0]
    return a


def _dtype(type_: str):
    return np.dtype(object) if type_ == "String" else np.dtype(NP_TYPES[type_])


def _text(value) -> str:
    if isinstance(value, bytes):
        return value.decode()
    return "" if value is None else str(value)


def results_dataset(path, *, signals: Iterable[str] | None = None,
                    descriptions: Mapping[str, str] | None = None,
                    attrs: Mapping[str, Any] | None = None,
                    coordinates: Callable[[str, list[int]], Mapping[str, Any]] | None = None):
    """The results file ``path`` (``results.h5``) as a lazy :class:`xarray.Dataset` (see the
    module docstring).

    Parameters
    ----------
    path : path-like
        An ocsim results file (HDF5).
    signals : iterable of str, optional
        Recorded names to include: ``instance.variable`` of a scalar, ``instance.base`` (all
        of a vector) or ``instance.base[i]`` (one element); default every recorded signal.
    descriptions : mapping of str to str, or a callable returning one, optional
        ``instance.variable`` → description, for files that do not store it (written before
        the datasets had a ``description`` attribute); a callable is called only then.
    attrs : mapping, optional
        Attributes of the Dataset, added to the file's (title, step_size, …).
    coordinates : callable(base, indices) → {name: (dim, values, attrs)}, optional
        Extra coordinates of the vector variable ``base`` along its index dimension.

    Raises
    ------
    KeyError
        A name in ``signals`` that is not recorded (with a suggestion).
    """
    import h5py
    import xarray as xr

    H5Columns, Lazy = _backend_array_class()
    path = Path(path)
    with h5py.File(path, "r") as f:
        names = json.loads(f.attrs["signal_names"])
        file_attrs = {k: (v.item() if isinstance(v, np.generic) else _text(v)
                          if isinstance(v, bytes) else v) for k, v in f.attrs.items()
                      if k not in ("signal_names", "units", "types")}
        chosen = _select(names, signals)
        n = int(f["time"].shape[0])
        meta = {}
        for name in chosen:
            inst, var = name.split(".", 1)
            ds = f["signals"][inst][var]
            n = min(n, int(ds.shape[0]))
            meta[name] = (_text(ds.attrs.get("unit", "")), _text(ds.attrs.get("type", "Real")),
                          _text(ds.attrs.get("description", "")))
        time = f["time"][:n]
    groups: dict[str, list[tuple[int, str]]] = {}
    scalars: list[str] = []
    for name in chosen:
        base, i = split_vector(name)
        if i is None:
            scalars.append(name)
        else:
            groups.setdefault(base, []).append((i, name))
    if callable(descriptions):
        descriptions = descriptions() if any(not m[2] for m in meta.values()) else {}
    descriptions = dict(descriptions or {})
    data_vars, coords = {}, {"time": ("time", time, {"units": "s", "long_name": "time",
                                                     "description": "[s] communication time"})}
    for name in scalars:
        unit, type_, desc = meta[name]
        arr = Lazy(H5Columns(path, [name], n, _dtype(type_), vector=False))
        data_vars[name] = xr.Variable(("time",), arr, _var_attrs(unit, type_, desc or
                                                                 descriptions.get(name, "")))
    for base, members in groups.items():
        members.sort()
        idx = [i for i, _ in members]
        cols = [nm for _, nm in members]
        unit, type_, desc = meta[cols[0]]
        desc = desc or descriptions.get(cols[0], "")
        dim = index_dim(base)
        arr = Lazy(H5Columns(path, cols, n, _dtype(type_), vector=True))
        # the element's description names its index ("at point 3 of 51"): said of i
        attrs_v = _var_attrs(unit, type_, re.sub(
            r"\b(point|span|support|dropper|pantograph) \d+\b", r"\1 i", desc))
        data_vars[base] = xr.Variable(("time", dim), arr, attrs_v)
        coords[dim] = (dim, np.asarray(idx, dtype=np.int64),
                       {"long_name": f"FMI index i of {base}[i]", "units": "1"})
        for cname, value in (coordinates(base, idx) if coordinates else {}).items():
            coords[cname] = value
    ds = xr.Dataset(data_vars, coords=coords)
    ds.attrs.update(file_attrs)
    ds.attrs.update(attrs or {})
    return ds


def _var_attrs(unit: str, type_: str, description: str) -> dict:
    return {"units": unit or "1", "description": description, "fmi_type": type_}


def _select(names: list[str], wanted: Iterable[str] | None) -> list[str]:
    if wanted is None:
        return list(names)
    present = set(names)
    out: list[str] = []
    for w in wanted:
        if w in present:
            hit = [w]
        else:
            hit = [nm for nm in names if split_vector(nm)[0] == w]
        if not hit:
            from ..variables import suggest

            bases = sorted({split_vector(nm)[0] for nm in names} | present)
            raise KeyError(f"no recorded signal `{w}`{suggest(w, bases)}")
        out += [h for h in hit if h not in out]
    return out
