"""Per-process work folders in the temporary directory, named ``<prefix><pid>_<random>``.

Two kinds: one run's folder (:data:`WORK_PREFIX`, :func:`make_work_dir`, removed when the run
ends) and one process's folder of extracted FMU files (:data:`EXTRACT_PREFIX`, made by
:mod:`.fmu_file` at the first extraction, removed at process exit). A process that is killed
(SIGKILL) cannot clean up, so every new folder of a kind first removes the folders of that kind
whose process no longer exists (:func:`process_dir`). This module imports nothing of the
co-simulation core: :mod:`.execution` and :mod:`.fmu_file` both import it.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

__all__ = ["WORK_PREFIX", "EXTRACT_PREFIX", "process_dir", "make_work_dir"]

#: prefix of the per-run folders where a run's FMU instances work
WORK_PREFIX = "ocsim_run_"
#: prefix of the per-process folders that hold the extracted FMU files
EXTRACT_PREFIX = "ocsim_fmus_"


def process_dir(prefix: str) -> Path:
    """A new private folder ``<prefix><pid>_<random>`` of this process in the temporary
    directory; the folders of the same prefix left by processes that no longer exist are
    removed first."""
    root = Path(tempfile.gettempdir())
    for old in root.glob(f"{prefix}*"):
        pid = old.name[len(prefix):].split("_", 1)[0]
        if pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(old, ignore_errors=True)
    return Path(tempfile.mkdtemp(prefix=f"{prefix}{os.getpid()}_"))


def make_work_dir() -> Path:
    """A private folder for one run's FMU instances (:data:`WORK_PREFIX`)."""
    return process_dir(WORK_PREFIX)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True   # someone else's process
    return True
