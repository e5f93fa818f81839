"""The catenary's compiled kernel, said before it is compiled, and compiled by ``ocsim build``.

The fast path of the catenary (``solver = "fast"``, ``kernel = "compiled"``: the shipped
scenarios) runs a numba kernel. The first time on a machine numba compiles it, inside the
catenary FMU's initialisation (about 40 s on a 2-core machine); it is then cached in the user
cache (``~/.cache/ocsim/catenary-kernels/``, ``$OCSIM_CACHE_DIR`` or
``$XDG_CACHE_HOME/ocsim``; fmus/catenary/README.md §6.2) and later runs load it in about a
second. Before a run (or a build) that will compile it, :class:`KernelNotice` says so on
stderr: what, why, about how long, that it happens once per machine and where it is cached,
as a progress bar of the elapsed time on a terminal, as plain lines otherwise.

Whether a run will compile is read without importing the model package: the key of the cache
is the digest of the FMU's own shipped kernel sources (read from the FMU file), numba's
version, Python's and the machine's (``kernel_cache.py`` of the catenary model, loaded from
its file under the name ``ocsim_kernel_cache``), and the cache holds a marker once compiled.
"""

from __future__ import annotations

import importlib.util
import sys
import threading
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Optional

from ..cosim.observers import Observer

__all__ = ["KernelState", "KernelNotice", "kernel_state", "pending_kernels", "compile_kernel",
           "ensure_kernels", "DEFAULT_ESTIMATE_S", "KERNEL_CACHE_FILE"]

#: the catenary model's cache rules (standard library only)
KERNEL_CACHE_FILE = (Path(__file__).resolve().parents[2] / "fmus" / "catenary" /
                     "catenary_model" / "kernel_cache.py")
#: [s] the compile's duration said when this machine has compiled none yet: 35-50 s measured
#: on a loaded 2-core machine (fmus/catenary/README.md §6.2)
DEFAULT_ESTIMATE_S = 45.0
_SHIPPED = "resources/ocsim_catenary/kernels/"


def _cache_rules():
    module = sys.modules.get("ocsim_kernel_cache")
    if module is None:
        spec = importlib.util.spec_from_file_location("ocsim_kernel_cache", KERNEL_CACHE_FILE)
        module = importlib.util.module_from_spec(spec)
        sys.modules["ocsim_kernel_cache"] = module
        spec.loader.exec_module(module)
    return module


@dataclass(frozen=True)
class KernelState:
    """The kernel of one catenary FMU on this machine."""

    fmu: Path
    key: str
    folder: Path
    compiled: bool
    estimate_s: float


def kernel_state(fmu) -> Optional[KernelState]:
    """The kernel state of the catenary FMU file ``fmu``; None when it ships no compiled
    kernel or numba is not installed (the FMU then says what to install)."""
    from importlib import metadata

    try:
        numba_version = metadata.version("numba")
    except metadata.PackageNotFoundError:
        return None
    with zipfile.ZipFile(fmu) as z:
        sources = {n[len(_SHIPPED):]: z.read(n) for n in z.namelist()
                   if n.startswith(_SHIPPED) and n.endswith(".py") and "/" not in n[len(_SHIPPED):]}
    if not sources:
        return None
    rules = _cache_rules()
    root = rules.cache_root()
    key = rules.digest(sources, numba_version)
    estimate = rules.last_compile_seconds(root) or DEFAULT_ESTIMATE_S
    return KernelState(Path(fmu), key, rules.package_folder(root, key).parent,
                       rules.is_compiled(root, key), estimate)


def _uses_kernel(parameters) -> bool:
    return parameters.get("solver") == "fast" and parameters.get("kernel", "compiled") == "compiled"


def pending_kernels(scenario) -> list[KernelState]:
    """The kernels this scenario's run will compile (catenary instances on the fast path
    whose kernel is not in the cache), one per cache key."""
    out: dict[str, KernelState] = {}
    for name, inst in scenario.instances.items():
        spec = scenario.fmus[inst.fmu]
        if spec.kind != "catenary" or not _uses_kernel(inst.parameters):
            continue
        state = kernel_state(spec.path)
        if state is not None and not state.compiled:
            out.setdefault(state.key, state)
    return list(out.values())


class KernelNotice(Observer):
    """Says on stderr that the catenary's kernel is being compiled, from :meth:`start` until
    :meth:`stop` (or the run's initialisation ends: it is an observer of the run).

    Parameters
    ----------
    state : KernelState
    progress : bool or None
        True: a bar of the elapsed time against the estimate; False: plain lines; None: the
        bar on a terminal.
    stream : file, optional
        Default stderr.
    """

    def __init__(self, state: KernelState, progress: Optional[bool] = None, stream=None):
        self.state = state
        self.stream = stream or sys.stderr
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.bar_on = tty if progress is None else bool(progress)
        self._t0 = None
        self._stop = threading.Event()
        self._thread = None
        self.seconds: Optional[float] = None

    def message(self) -> str:
        """The announcement: what, why, about how long, once per machine, where."""
        s = self.state
        return (f"compiling the catenary's fast-path kernel (numba; {s.fmu.name}): the first "
                f"run on this machine compiles it, about {s.estimate_s:.0f} s; once per machine "
                f"(and again after a change of the kernel, numba or Python), cached in "
                f"{s.folder}; later runs load it in about a second")

    def start(self) -> "KernelNotice":
        self._t0 = time.monotonic()
        print(f"ocsim: {self.message()}", file=self.stream, flush=True)
        if self.bar_on:
            self._thread = threading.Thread(target=self._bar, daemon=True,
                                            name="ocsim-kernel-notice")
            self._thread.start()
        return self

    def _bar(self) -> None:
        from tqdm import tqdm

        total = max(1.0, round(self.state.estimate_s))
        with tqdm(total=total, desc="compiling the catenary kernel", unit="s",
                  bar_format="{desc}: {bar} {n:.0f}/{total:.0f} s (estimate)",
                  file=self.stream, leave=False, dynamic_ncols=True) as bar:
            while not self._stop.wait(0.5):
                bar.n = min(time.monotonic() - self._t0, total)
                bar.refresh()

    def stop(self, ok: bool = True) -> None:
        """End the notice (once); says how long it took."""
        if self._t0 is None or self.seconds is not None:
            return
        self.seconds = time.monotonic() - self._t0
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        what = "compiled" if ok else "start-up ended (failed)"
        print(f"ocsim: catenary kernel {what} in {self.seconds:.1f} s; cached in "
              f"{self.state.folder}", file=self.stream, flush=True)

    def simulation_initialized(self, execution) -> None:
        self.stop()

    def simulation_finished(self, execution, error) -> None:
        self.stop(ok=error is None)


#: compiles the kernel of the catenary FMU ``argv[1]``: instantiated and initialised on the
#: fast path (the model compiles its step at its build, before the first step)
_WARM_UP = r"""
import sys
from fmpy import simulate_fmu
simulate_fmu(sys.argv[1], stop_time=0.002, step_size=0.001, output_interval=0.001,
             start_values={"solver": "fast", "kernel": "compiled"}, output=["slack_droppers"])
"""


def compile_kernel(fmu, progress: Optional[bool] = None) -> Optional[KernelState]:
    """Compile the kernel of the catenary FMU ``fmu`` into the user cache if it is not there
    (announced by :class:`KernelNotice`); in a subprocess, so this process imports no model
    package. Returns the kernel's state after (None: the FMU has no compiled kernel, or numba
    is missing). Raises :class:`~ocsim.line.build.BuildError` when the compile fails."""
    import subprocess

    from .build import BuildError

    state = kernel_state(fmu)
    if state is None or state.compiled:
        return state
    notice = KernelNotice(state, progress).start()
    proc = subprocess.run([sys.executable, "-c", _WARM_UP, str(fmu)], capture_output=True,
                          text=True)
    notice.stop(ok=proc.returncode == 0)
    after = kernel_state(fmu)
    if proc.returncode != 0 or after is None or not after.compiled:
        raise BuildError(f"compiling the catenary kernel of {fmu} failed (exit "
                         f"{proc.returncode}):\n{proc.stderr.strip()[-3000:]}")
    return after


def ensure_kernels(scenarios: Iterable[tuple[str, Path]],
                   progress: Optional[bool] = None) -> None:
    """Compile, before a study's local workers start, the kernels the runs of these scenarios
    (``(TOML text, folder its paths are relative to)``: a study's cases, already checked)
    would each compile on their own."""
    import tomllib

    seen = set()
    for text, base in scenarios:
        doc = tomllib.loads(text)
        fmus = doc.get("fmus", {})
        for name, inst in doc.get("instances", {}).items():
            key = inst.get("fmu", name)
            table = fmus.get(key, {})
            if table.get("kind", key) != "catenary" or not _uses_kernel(inst.get("parameters", {})):
                continue
            fmu = Path(table.get("path", ""))
            fmu = fmu if fmu.is_absolute() else Path(base) / fmu
            if fmu.is_file() and fmu not in seen:
                seen.add(fmu)
                compile_kernel(fmu, progress)
