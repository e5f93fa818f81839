"""Results of a run: streaming HDF5 (or CSV) time series, reading, salvage, the manifest.

One job per module (every public name is re-exported here, so callers import from
``ocsim.cosim.results``):

- :mod:`.layout` — the file layout (``/time``, ``/signals/<instance>/<variable>``, the root
  attributes; the CSV header) and :class:`Signal`, shared by the modules below;
- :mod:`.writers` — :class:`HDF5Writer` (chunked, flushed, Fletcher-32), :class:`CSVWriter`,
  :class:`MemoryWriter`, :func:`export_csv`;
- :mod:`.reading` — :func:`read_results`, :func:`open_results` (columns read when accessed),
  :class:`Results`, :func:`results_file`;
- :mod:`.salvage` — :func:`recoverable` and :func:`salvage_results` for a truncated or damaged
  file (``ocsim salvage``);
- :mod:`.manifest` — ``manifest.json`` (:func:`write_manifest`), :func:`partial_run_note`;
- :mod:`.integrity` — the results file's size and SHA-256 recorded by a completed run and
  checked by ``ocsim report``.

Imports run one way: ``layout`` ← ``salvage`` ← ``reading`` ← ``writers``; ``manifest`` and
``integrity`` stand alone.
"""

from .integrity import check_integrity, results_integrity
from .layout import RESULTS_VERSION, Signal
from .manifest import package_versions, partial_run_note, utc_now, write_json, write_manifest
from .reading import Results, open_results, read_results, results_file
from .salvage import Recovery, recoverable, salvage_results
from .writers import (CSVWriter, HDF5Writer, MemoryWriter, export_csv, metadata_cache_bytes,
                      METADATA_CACHE_MIN_BYTES, METADATA_CACHE_PER_DATASET)

__all__ = [
    "Signal",
    "HDF5Writer",
    "CSVWriter",
    "MemoryWriter",
    "Results",
    "read_results",
    "open_results",
    "results_file",
    "Recovery",
    "recoverable",
    "salvage_results",
    "export_csv",
    "metadata_cache_bytes",
    "METADATA_CACHE_MIN_BYTES",
    "METADATA_CACHE_PER_DATASET",
    "write_manifest",
    "write_json",
    "package_versions",
    "utc_now",
    "partial_run_note",
    "results_integrity",
    "check_integrity",
    "RESULTS_VERSION",
]
