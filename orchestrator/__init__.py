"""ocsim: a railway overhead contact line under 3D stochastic wind with moving pantographs,
as three FMI 2.0 co-simulation FMUs coupled by an FMPy master.

The public API (:mod:`ocsim.api`; the ``ocsim`` command line calls it):

- :func:`run` a scenario into a run folder → :class:`Run`; :func:`open_run` a run folder
  (``summary``, ``statistics``, ``manifest``, :meth:`Run.to_xarray`, :meth:`Run.to_netcdf`);
- :func:`study` a sweep and seed ensemble on Dask → :class:`Study`; :func:`open_study` a study
  folder (``table`` and ``aggregates`` as pandas DataFrames, ``cases`` as Runs);
- :func:`build` the FMUs (and compile the catenary's kernel);
- the errors they raise (:mod:`ocsim.errors`), the ones the command line reports.

The package is the repository's folder ``orchestrator/``:

- :mod:`ocsim.cosim` — knows nothing about catenaries: variables, the slave contract and
  its FMPy adapter, algorithms (Jacobi, Gauss–Seidel, iterative), execution, observers, results,
  errors, and the generic part of a scenario (the system and its experiment).
- :mod:`ocsim.line` — the overhead line: scenario defaults and shared line geometry, FMU
  kinds and builds, the EN 50317 summary and EN 50318 ranges, the seed's eq. 16, signal
  post-processing, plots, ``wind-check``, model-side commands run in a subprocess.
- :mod:`ocsim.cli` / :mod:`ocsim.commands` — the ``ocsim`` command line.

The models are the packages ``ocsim_wind``, ``ocsim_catenary`` and ``ocsim_pantograph``
(folders ``fmus/<kind>/<kind>_model/``), shipped inside their FMUs under the same names; the
master never imports them. See ``ARCHITECTURE.md`` at the repository root.
"""

from .api import build, open_run, open_study, run, study
from .errors import (DamagedResultsError, Interrupted, NewerFormatError, NotARunError,
                     OcsimError, RunFailed, UsageError)
from .line.build import BuildError
from .runs import Run, Study

__all__ = ["run", "open_run", "study", "open_study", "build", "Run", "Study",
           "OcsimError", "UsageError", "NotARunError", "DamagedResultsError",
           "NewerFormatError", "BuildError", "RunFailed", "Interrupted"]
