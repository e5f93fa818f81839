"""Run folders and study folders as objects: :class:`Run` (:func:`open_run`) and
:class:`Study` (:func:`open_study`), part of ocsim's public API (:mod:`ocsim.api`).

A run folder holds ``manifest.json`` (what ran, status, times), ``results.h5`` (or
``results.csv``) and, for a completed run, ``summary.json``; a study folder ``table.*``,
``aggregates.*``, ``cases/<id>/`` (each a run folder) and ``plots/``
(``orchestrator/README.md`` §3 and §6).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable, Optional

from .errors import DamagedResultsError, NewerFormatError, NotARunError, UsageError

__all__ = ["Run", "Study", "open_run", "open_study", "check_run_folder"]


def check_run_folder(folder) -> dict:
    """The manifest of the run folder ``folder``, after checking that it is one, of a format
    this ocsim reads, and that its results file is the one the run wrote (the checks of
    ``ocsim report``). Raises :class:`~ocsim.errors.NotARunError`,
    :class:`~ocsim.errors.NewerFormatError` or :class:`~ocsim.errors.DamagedResultsError`."""
    from .cosim.errors import OrchestratorError
    from .cosim.results import RESULTS_VERSION, check_integrity, recoverable, results_file

    d = Path(folder)
    if not (d / "manifest.json").is_file():
        why = "it does not exist" if not d.exists() else ("it is a file" if not d.is_dir()
                                                           else "no manifest.json")
        raise NotARunError(f"`{d}` is not a run folder: {why} (make one with "
                           "`ocsim run SCENARIO --out DIR`)")
    try:
        manifest = json.loads((d / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise NotARunError(f"`{d / 'manifest.json'}` cannot be read: {exc}") from None
    if not isinstance(manifest, dict) or "ocsim_results_version" not in manifest:
        raise NotARunError(f"`{d / 'manifest.json'}` is not an ocsim run's manifest (no "
                           "`ocsim_results_version`)")
    version = manifest["ocsim_results_version"]
    if not isinstance(version, int) or version > RESULTS_VERSION:
        raise NewerFormatError(
            f"`{d}` was written by a newer ocsim (results format {version!r}; this ocsim "
            f"{_version()} reads format {RESULTS_VERSION} and older): upgrade ocsim to read it")
    try:
        damage = check_integrity(d)
    except (OSError, ValueError) as exc:
        raise NotARunError(f"`{d / 'manifest.json'}` cannot be read: {exc}") from None
    if damage:
        try:
            path = results_file(d)
        except OrchestratorError:
            raise DamagedResultsError(damage) from None
        raise DamagedResultsError(f"{damage}; {recoverable(path).sentence(path)}")
    return manifest


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("ocsim")
    except metadata.PackageNotFoundError:
        return "(not installed)"


def open_run(folder) -> "Run":
    """Open a run folder (written by :func:`ocsim.run`, ``ocsim run`` or a study's case).

    Parameters
    ----------
    folder : str or path-like
        The run folder.

    Returns
    -------
    Run

    Raises
    ------
    NotARunError
        ``folder`` does not exist, has no ``manifest.json``, or its manifest is not ocsim's.
    NewerFormatError
        The run was written by a newer ocsim (a higher results format).
    DamagedResultsError
        The results file is missing, is not the file the run wrote (size or SHA-256 differ
        from the manifest's record), or cannot be read; the message says how many rows
        ``ocsim salvage`` can recover.
    """
    from .cosim.errors import OrchestratorError
    from .cosim.results import RESULTS_VERSION, recoverable, results_file

    d = Path(folder)
    manifest = check_run_folder(d)
    try:
        path = results_file(d)
    except OrchestratorError as exc:
        raise DamagedResultsError(f"{exc} (status {manifest.get('status')!r}: the run wrote "
                                  "no results)") from None
    if path.suffix == ".h5":
        import h5py

        try:
            with h5py.File(path, "r") as f:
                version = f.attrs.get("ocsim_results_version")
                json.loads(f.attrs["signal_names"])
                f["time"].shape
        except (OSError, KeyError, ValueError) as exc:
            raise DamagedResultsError(
                f"`{path}` cannot be read as ocsim results ({type(exc).__name__}: {exc}); "
                f"{recoverable(path).sentence(path)}") from None
        if version is not None and int(version) > RESULTS_VERSION:
            raise NewerFormatError(f"`{path}` has results format {int(version)}; this ocsim "
                                   f"reads format {RESULTS_VERSION} and older: upgrade ocsim")
    return Run(d, manifest, path)


class Run:
    """One run folder (see :func:`open_run`): what ran, its status, its summary and its
    results.

    Attributes
    ----------
    folder : pathlib.Path
        The run folder.
    manifest : dict
        ``manifest.json``: scenario text and overrides, FMUs (GUID, build options), versions,
        status, simulated time ``sim_time_s`` [s], wall times ``wall_time_s``,
        ``startup_wall_s`` and ``stepping_wall_s`` [s].
    results_path : pathlib.Path
        ``results.h5`` (or ``results.csv``).
    """

    def __init__(self, folder: Path, manifest: dict, results_path: Path):
        self.folder = Path(folder)
        self.manifest = manifest
        self.results_path = Path(results_path)
        self._summary = None
        #: the loaded Scenario and the RunResult, when this Run was made by :func:`ocsim.run`
        self.scenario_object = None
        self.result = None

    def __repr__(self) -> str:
        return (f"Run({str(self.folder)!r}, title={self.title!r}, status={self.status!r}, "
                f"sim_time_s={self.manifest.get('sim_time_s')!r})")

    @property
    def title(self) -> str:
        """The scenario's title (with the overrides, if any)."""
        return self.manifest.get("title") or ""

    @property
    def status(self) -> str:
        """``"completed"``, ``"interrupted"``, ``"failed"``, ``"running"`` (or killed),
        ``"salvaged"``."""
        return self.manifest.get("status") or ""

    @property
    def partial(self) -> bool:
        """True unless the run completed: its results end before the stop time."""
        return self.status != "completed"

    @property
    def partial_note(self) -> str:
        """``""`` for a completed run, else what is partial about it."""
        from .cosim.results import partial_run_note

        return partial_run_note(self.manifest)

    @property
    def scenario(self) -> str:
        """The scenario's TOML text as run (the overrides as comments at its end)."""
        return self.manifest.get("scenario") or ""

    @property
    def overrides(self) -> dict:
        """The overrides applied (``set=`` / ``--set``), dotted key → value."""
        return dict(self.manifest.get("overrides") or {})

    @property
    def summary(self) -> Optional[dict]:
        """``summary.json`` (EN 50317 statistics per pantograph, eq. 16 indices, the filter,
        times), or None when the run wrote none (not completed)."""
        if self._summary is None:
            p = self.folder / "summary.json"
            if not p.is_file():
                return None
            self._summary = json.loads(p.read_text(encoding="utf-8"))
        return self._summary

    @property
    def statistics(self) -> dict:
        """Contact-force statistics per pantograph (``summary["pantographs"]``): instance →
        {``mean`` [N], ``std`` [N], ``max``, ``min`` [N], ``uplift_max`` [m], …, or ``error``
        when they could not be computed}; ``{}`` without a summary."""
        return dict((self.summary or {}).get("pantographs") or {})

    @property
    def signals(self) -> list[str]:
        """The recorded signals, ``instance.variable``, in column order (no data read)."""
        if self.results_path.suffix == ".csv":
            with open(self.results_path, encoding="utf-8") as fh:     # the header only
                return fh.readline().rstrip("\n").split(",")[1:]
        import h5py

        with h5py.File(self.results_path, "r") as f:
            return json.loads(f.attrs["signal_names"])

    def to_xarray(self, signals: Optional[Iterable[str]] = None):
        """The results as an :class:`xarray.Dataset`, read lazily.

        ``time`` [s] is the coordinate; each recorded variable is a data variable
        ``instance.variable`` with ``units``, ``description`` (the FMU's) and ``fmi_type``;
        a vector variable ``instance.base[i]`` is one variable along the dimension
        ``instance.base_index`` (coordinate: the FMI index i), with its position along the
        line, ``instance.base_x`` [m], where it has one (:mod:`ocsim.line.positions`).
        Attributes: ``title``, ``status``, ``partial`` (1 unless completed), ``partial_note``,
        ``scenario`` (TOML text), ``overrides`` and ``manifest`` (JSON text), the file's
        ``step_size`` [s] and ``output_interval`` [s].

        Only ``time`` is read here; a variable's values are read when used. A partial run
        (interrupted, killed) gives the exact rows on disk.

        Parameters
        ----------
        signals : iterable of str, optional
            Only these: ``instance.variable``, ``instance.base`` (a whole vector) or
            ``instance.base[i]``; default all.

        Raises
        ------
        KeyError
            A name in ``signals`` that is not recorded.
        """
        from .cosim.results.dataset import results_dataset
        from .line.positions import position_coordinates

        attrs = {"status": self.status, "partial": int(self.partial),
                 "partial_note": self.partial_note, "scenario": self.scenario,
                 "overrides": json.dumps(self.overrides),
                 "manifest": json.dumps(self.manifest, default=str),
                 "run_folder": str(self.folder)}
        coordinates = position_coordinates(self.manifest)
        if self.results_path.suffix == ".csv":
            return _csv_dataset(self.results_path, signals, attrs, coordinates)
        return results_dataset(self.results_path, signals=signals,
                               descriptions=self._descriptions,   # read if needed
                               attrs=attrs, coordinates=coordinates)

    def _descriptions(self) -> dict:
        """``instance.variable`` → description from the run's FMUs (for results files written
        before they stored the descriptions): an FMU whose GUID is still the manifest's."""
        from .cosim.fmu_file import describe_fmu

        out = {}
        fmus = self.manifest.get("fmus") or {}
        for inst, spec in (self.manifest.get("instances") or {}).items():
            info = fmus.get(spec.get("fmu")) or {}
            path = Path(info.get("path") or "")
            try:
                if not path.is_file():
                    continue
                desc = describe_fmu(path)
            except Exception:   # noqa: BLE001 -- descriptions are optional here
                continue
            if desc.guid != info.get("guid"):
                continue
            out.update({f"{inst}.{name}": v.description or ""
                        for name, v in desc.variables.items()})
        return out

    def to_netcdf(self, path=None, signals: Optional[Iterable[str]] = None) -> Path:
        """Write :meth:`to_xarray` as netCDF-4 (engine h5netcdf); default path
        ``<folder>/results.nc``. Returns the path (``ocsim export-netcdf``)."""
        path = Path(path) if path is not None else self.folder / "results.nc"
        ds = self.to_xarray(signals)
        ds.to_netcdf(path, engine="h5netcdf")
        return path


def _csv_dataset(path: Path, signals, attrs: dict, coordinates):
    """A run recorded as CSV (``record.format = "csv"``): read whole (CSV has no lazy
    columns), with the same layout and positions as the HDF5 Dataset but no units or
    descriptions (CSV stores none)."""
    import numpy as np
    import xarray as xr

    from .cosim.results import read_results
    from .cosim.results.dataset import index_dim, split_vector

    res = read_results(path)
    names = list(res.signals) if signals is None else [
        n for n in res.signals if n in set(signals) or split_vector(n)[0] in set(signals)]
    data, coords, groups = {}, {"time": ("time", res.time, {"units": "s"})}, {}
    for n in names:
        base, i = split_vector(n)
        if i is None:
            data[n] = ("time", res.signals[n], {"units": "1", "description": ""})
        else:
            groups.setdefault(base, []).append((i, n))
    for base, members in groups.items():
        members.sort()
        dim = index_dim(base)
        data[base] = (("time", dim), np.column_stack([res.signals[n] for _, n in members]),
                      {"units": "1", "description": ""})
        idx = [i for i, _ in members]
        coords[dim] = (dim, np.array(idx))
        coords.update(coordinates(base, idx))
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(attrs)
    return ds


def open_study(folder) -> "Study":
    """Open a study folder (written by :func:`ocsim.study` or ``ocsim study``).

    Raises
    ------
    UsageError
        ``folder`` holds no study table (``table.parquet`` or ``table.csv``).
    """
    d = Path(folder)
    if not any((d / f"table.{ext}").is_file() for ext in ("parquet", "csv")):
        raise UsageError(f"`{d}` is not a study folder: no table.parquet or table.csv "
                         "(make one with `ocsim study STUDY --out DIR`)")
    return Study(d)


class Study:
    """One study folder (see :func:`open_study`).

    Attributes
    ----------
    folder : pathlib.Path
    counts : dict
        Set by :func:`ocsim.study`: cases ``run``, ``completed``, ``failed``, ``skipped``
        in that call (``{}`` for a study opened from disk).
    plots : list of pathlib.Path
        The figures :func:`ocsim.study` drew (``[]`` when opened).
    page : pathlib.Path or None
        ``index.html`` of the folder (the figures with the seed's claims and our verdicts,
        the aggregates, the cases linked), None if the folder has none yet.
    """

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.counts: dict = {}
        self.plots: list = []
        self.page = self.folder / "index.html" if (self.folder / "index.html").is_file() else None

    def __repr__(self) -> str:
        return f"Study({str(self.folder)!r})"

    def _frame(self, stem: str):
        import pandas as pd

        parquet, csv = self.folder / f"{stem}.parquet", self.folder / f"{stem}.csv"
        if parquet.is_file():
            return pd.read_parquet(parquet)
        if csv.is_file():
            return pd.read_csv(csv)
        raise UsageError(f"`{self.folder}` has no {stem}.parquet or {stem}.csv")

    @property
    def table(self):
        """One row per case (:class:`pandas.DataFrame`): ``case``, ``point``, the axes,
        ``seed``, ``status``, ``message``, ``wall_time_s`` [s], ``worker`` and every summary
        quantity (``pantograph1.mean`` [N], …; units in ``orchestrator/README.md`` §6)."""
        return self._frame("table")

    @property
    def aggregates(self):
        """One row per point over its completed seeds (:class:`pandas.DataFrame`): the axes,
        ``n`` and for every quantity ``<q>.mean``, ``<q>.std`` (ddof 1), ``<q>.ci95``."""
        return self._frame("aggregates")

    @property
    def case_ids(self) -> list[str]:
        """The case folders' names (``cases/<id>``), sorted."""
        cases = self.folder / "cases"
        return sorted(p.name for p in cases.iterdir() if p.is_dir()) if cases.is_dir() else []

    def case(self, case_id: str) -> Run:
        """The run of one case (:func:`open_run` of ``cases/<case_id>``)."""
        if case_id not in self.case_ids:
            from .cosim.variables import suggest

            raise UsageError(f"no case `{case_id}` in `{self.folder}`"
                             f"{suggest(case_id, self.case_ids)}")
        return open_run(self.folder / "cases" / case_id)

    @property
    def cases(self) -> dict:
        """case id → :class:`Run` of every case that has a run folder (a case that failed
        before its run started has none; see ``table``'s ``status`` and ``message``)."""
        out = {}
        for cid in self.case_ids:
            if (self.folder / "cases" / cid / "manifest.json").is_file():
                out[cid] = open_run(self.folder / "cases" / cid)
        return out
