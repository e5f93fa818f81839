"""FMPy adapter: one FMI 2.0 co-simulation FMU instance as a :class:`~.slave.Slave`.

:class:`FMPySlave` wraps FMPy's ``FMU2Slave``. It always instantiates with ``loggingOn=True``
and routes every FMU message into Python :mod:`logging` under the logger
``ocsim.fmu.<instance>`` (FMI-NOTES point 5), keeping the last messages for error reports.
Get/set are vectorised: one FMI call per variable type and call, value references and values
passed as numpy buffers (FMI-NOTES point 7). Every FMI call whose status is not ``fmi2OK``
raises :class:`~ocsim.cosim.errors.SimulationError`; so does an error (or fatal) message
logged during ``fmi2EnterInitializationMode``/``fmi2ExitInitializationMode`` even when the call
returned OK (pythonfmu's initialisation hooks cannot return a status). After an ``fmi2Fatal``
the instance is never terminated or freed again (FMI-NOTES point 4: doing so segfaults); after
``fmi2Error`` it is freed without ``fmi2Terminate`` (the FMI 2.0 state machine forbids it).
"""

from __future__ import annotations

import ctypes
import logging
import weakref
from pathlib import Path

import numpy as np

from .errors import (PARAMETER_REFUSED, OrchestratorError, ParameterRefused, ScenarioError,
                     SimulationError)
from .fmu_file import acquire_extraction, release_extraction
from .slave import ERROR, FATAL, LOG_HISTORY, LOG_LEVELS, OK, WARNING, LogBook, Slave
from .variables import variables_from_model_description

__all__ = ["FMPySlave"]

#: instantiated last. Each message carries its instance name, so :meth:`FMPySlave._on_log`
#: routes it to the log book of the slave of that name.
#: One callback for the whole process, created once and never freed, so the proxy's static
#: pointer never dangles when a slave is garbage-collected.
_LOG_ROUTES: "weakref.WeakValueDictionary[str, FMPySlave]" = weakref.WeakValueDictionary()
_LOG_ROUTER = None


def _route_log(component_env, instance_name, status, category, message):
    # Called from C through ctypes: never raise.
    try:
        name = instance_name.decode("utf-8", "replace") if instance_name else ""
        slave = _LOG_ROUTES.get(name)
        if slave is None:
            logging.getLogger(f"ocsim.fmu.{name or '?'}").log(
                LOG_LEVELS.get(int(status), logging.ERROR), "%s",
                message.decode("utf-8", "replace") if message else "")
            return
        slave._on_log(component_env, instance_name, status, category, message)
    except Exception:  # noqa: BLE001 -- an exception here would be swallowed by ctypes
        logging.getLogger("ocsim.fmu").exception("failed to route an FMU message")


def _log_router():
    global _LOG_ROUTER
    if _LOG_ROUTER is None:
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE

        _LOG_ROUTER = fmi2CallbackLoggerTYPE(_route_log)
    return _LOG_ROUTER


def _keeping_gil(raw):
    """``raw`` (a ctypes function of a ``CDLL``) called without releasing the interpreter lock:
    a ``PYFUNCTYPE`` prototype of its argument and result types at the same address."""
    argtypes = getattr(raw, "argtypes", None)
    if not isinstance(raw, ctypes._CFuncPtr) or argtypes is None:
        return raw
    prototype = ctypes.PYFUNCTYPE(raw.restype, *argtypes)
    return prototype(ctypes.cast(raw, ctypes.c_void_p).value)


class FMPySlave(Slave):
    """One instance of an FMI 2.0 co-simulation FMU, driven through FMPy's ``FMU2Slave``.

    Parameters
    ----------
    fmu_path : path-like
        The ``.fmu`` file (or an already extracted directory).
    instance_name : str
        Instance name (also the logger suffix: ``ocsim.fmu.<instance_name>``).
    model_description : fmpy ModelDescription, optional
        Already read model description (read from ``fmu_path`` otherwise).
    unzip_dir : path-like, optional
        Directory where the FMU is already extracted; otherwise the FMU file's extraction
        shared by every instance of that file in this process (extracted at the first instance,
        its binary kept loaded while the extraction is kept; at most ``UNUSED_KEPT`` unused
        extractions are kept, the others removed, all at process exit:
        :func:`.fmu_file.acquire_extraction`, :func:`.fmu_file.release_extraction`).
    warning_is_error : bool
        Treat ``fmi2Warning`` as a failure (default True: every non-OK status raises).
    log_history : int
        Number of FMU messages kept for error reports.
    """

    def __init__(self, fmu_path, instance_name: str, *, model_description=None, unzip_dir=None,
                 warning_is_error: bool = True, log_history: int = LOG_HISTORY):
        import fmpy

        self.name = instance_name
        self.fmu_path = Path(fmu_path)
        self.model_description = model_description or fmpy.read_model_description(str(fmu_path))
        md = self.model_description
        if md.fmiVersion != "2.0" or md.coSimulation is None:
            raise ScenarioError(
                f"FMU `{fmu_path}` must be FMI 2.0 co-simulation, got FMI {md.fmiVersion} "
                f"{'without' if md.coSimulation is None else 'with'} co-simulation",
                key=instance_name,
            )
        self.guid = md.guid
        self.can_get_and_set_state = bool(md.coSimulation.canGetAndSetFMUstate)
        self.variables = {v.name: v for v in variables_from_model_description(md)}
        self.warning_is_error = warning_is_error
        self._log = LogBook(instance_name, log_history)
        self._shared_unzip = unzip_dir is None and not self.fmu_path.is_dir()
        if unzip_dir is not None:
            self._unzip_dir = str(unzip_dir)
        elif self.fmu_path.is_dir():
            self._unzip_dir = str(self.fmu_path)
        else:  # one extraction per FMU file and process, shared by its instances
            self._unzip_dir = str(acquire_extraction(self.fmu_path, md.coSimulation.modelIdentifier))
        self._fmu = None
        self._callbacks = None
        self._logger_fn = None
        self._broken_status = OK  # worst status seen (decides how to clean up)
        self._time: float | None = None  # time of the current call, for error reports
        self._terminated = False
        self._freed = False
        self._in_initialization = False
        self._refused = False  # the last error message was in the category PARAMETER_REFUSED

    # -- logging ------------------------------------------------------------------------------
    def _on_log(self, component_env, instance_name, status, category, message):
        # Called from C through ctypes (via _route_log): never raise.
        try:
            category = category.decode("utf-8", "replace") if category else ""
            self._log.add(int(status), category,
                          message.decode("utf-8", "replace") if message else "")
            if int(status) >= ERROR:  # a refusal is told by the category, not by the text
                self._refused = category == PARAMETER_REFUSED
        except Exception:  # noqa: BLE001 -- an exception here would be swallowed by ctypes
            logging.getLogger(f"ocsim.fmu.{self.name}").exception("failed to record an FMU message")

    @property
    def last_log_lines(self) -> tuple[str, ...]:
        return tuple(self._log.lines)

    # -- status checking ----------------------------------------------------------------------
    def _fail(self, function: str, status: int | None, detail: str = "", *,
              logged: bool = False) -> SimulationError:
        if status is not None:
            self._broken_status = max(self._broken_status, int(status))
        error = ParameterRefused if self._refused else SimulationError
        return error(self.name, function, status, self._time, self.last_log_lines, detail,
                     logged=logged)

    def _call(self, function: str, *args):
        """Call the raw FMI function ``function`` with ``args``; raise unless status is OK."""
        from fmpy.fmi1 import FMICallException

        try:
            status = getattr(self._fmu, function)(*args)
        except FMICallException as exc:
            status = exc.status
        except OrchestratorError:
            raise
        except Exception as exc:  # ctypes/argument errors: still name the call
            raise self._fail(function, None, f"{type(exc).__name__}: {exc}") from exc
        if status is None:  # void functions
            return
        if status != OK and not (status == WARNING and not self.warning_is_error):
            raise self._fail(function, status)

    # -- lifecycle ----------------------------------------------------------------------------
    def instantiate(self) -> None:
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
        )
        from fmpy.fmi1 import calloc, free
        from fmpy.logging import addLoggerProxy

        callbacks = fmi2CallbackFunctions()
        _LOG_ROUTES[self.name] = self
        self._logger_fn = _log_router()  # process-wide, routes by instance name
        callbacks.logger = self._logger_fn
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(callbacks))  # formats printf-style messages natively
        self._callbacks = callbacks
        try:
            self._fmu = FMU2Slave(
                guid=self.guid,
                unzipDirectory=self._unzip_dir,
                modelIdentifier=self.model_description.coSimulation.modelIdentifier,
                instanceName=self.name,
            )
            self._fmu.instantiate(callbacks=callbacks, loggingOn=True)
        except Exception as exc:
            raise self._fail("fmi2Instantiate", None, f"{exc}") from exc

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        f = self._fmu
        self._time = None
        self._call(
            "fmi2SetupExperiment", f.component,
            tolerance is not None, 0.0 if tolerance is None else tolerance,
            start_time, stop_time is not None, 0.0 if stop_time is None else stop_time,
        )

    def _init_call(self, function: str):
        before = self._log.n_errors
        self._call(function, self._fmu.component)
        self._raise_if_logged(function, before)

    def _raise_if_logged(self, function: str, errors_before: int) -> None:
        """A call that returned OK but during which the FMU logged an error failed (pythonfmu's
        initialisation hooks and getters cannot return a failure status)."""
        if self._log.n_errors > errors_before:
            raise self._fail(function, ERROR, logged=True)

    def enter_initialization_mode(self):
        self._init_call("fmi2EnterInitializationMode")
        self._in_initialization = True

    def exit_initialization_mode(self):
        self._init_call("fmi2ExitInitializationMode")
        self._in_initialization = False

    #: the ctypes fmi2DoStep once a first step went through :meth:`_call` (:meth:`do_step`)
    _do_step_function = None

    def do_step(self, t, h):
        self._time = t
        raw = self._do_step_function
        if raw is None:
            self._call("fmi2DoStep", self._fmu.component, t, h, not self.rollback_enabled)
            self._do_step_function = self._raw_function("fmi2DoStep")
            return OK
        # the FMI function directly (FMPy's wrapper only checks the status)
        try:
            status = raw(self._fmu.component, t, h, not self.rollback_enabled)
        except Exception as exc:
            status = self._raw_exception("fmi2DoStep", exc)
        if status:
            self._raw_status("fmi2DoStep", status)
        return OK

    def terminate(self):
        if self._fmu is None or self._terminated or self._broken_status >= ERROR:
            return
        self._terminated = True
        self._call("fmi2Terminate", self._fmu.component)

    def free(self):
        """Free the instance (never after fmi2Fatal) and remove the private unzip directory."""
        if self._freed:
            return
        self._freed = True
        try:
            if self._fmu is not None and self._fmu.component is not None:
                if self._broken_status >= FATAL:
                    self._log.logger.warning(
                        "instance left allocated after fmi2Fatal (freeing it would crash the host)"
                    )
                    return  # keep the unzip dir too: the library is still loaded
                self._fmu.freeInstance()
        finally:
            if self._shared_unzip and self._broken_status < FATAL:
                self._shared_unzip = False
                release_extraction(self._unzip_dir)

    # -- values -------------------------------------------------------------------------------
    @staticmethod
    def _vr(vrs) -> np.ndarray:
        return np.ascontiguousarray(vrs, dtype=np.uint32)

    def _get_numeric(self, function: str, vrs, dtype, ctype):
        vr = self._vr(vrs)
        out = np.empty(vr.size, dtype=dtype)
        if vr.size:
            before = self._log.n_errors
            self._call(
                function, self._fmu.component,
                vr.ctypes.data_as(ctypes.POINTER(ctypes.c_uint)), vr.size,
                out.ctypes.data_as(ctypes.POINTER(ctype)),
            )
            if self._in_initialization:  # the read built the model (FMI-NOTES 2)
                self._raise_if_logged(function, before)
        return out

    def _set_numeric(self, function: str, vrs, values, dtype, ctype):
        vr = self._vr(vrs)
        val = np.ascontiguousarray(values, dtype=dtype)
        if val.shape != vr.shape:
            raise ValueError(f"{function}: {vr.size} value references but {val.size} values")
        if vr.size:
            self._call(
                function, self._fmu.component,
                vr.ctypes.data_as(ctypes.POINTER(ctypes.c_uint)), vr.size,
                val.ctypes.data_as(ctypes.POINTER(ctype)),
            )

    #: base type -> (get function, set function, numpy dtype, ctypes type) of the numeric types
    _NUMERIC = {
        "Real": ("fmi2GetReal", "fmi2SetReal", np.float64, ctypes.c_double),
        "Integer": ("fmi2GetInteger", "fmi2SetInteger", np.int32, ctypes.c_int),
        "Enumeration": ("fmi2GetInteger", "fmi2SetInteger", np.int32, ctypes.c_int),
        "Boolean": ("fmi2GetBoolean", "fmi2SetBoolean", np.int32, ctypes.c_int),
    }

    def _raw_function(self, function: str):
        """The FMI function ``function`` of the loaded FMU as a ctypes function that keeps the
        interpreter lock (FMPy's wrapper only checks the status, which :meth:`_raw_call` does,
        and logs the call when FMPy's call logger is on: then that wrapper is kept), or None
        before instantiation.

        FMPy loads the binary with ``ctypes.CDLL``, whose functions release the interpreter
        lock for the call; a pythonfmu FMU then takes it back (``PyGILState_Ensure``) to run
        its slave in this interpreter, and gives it up again before ctypes retakes it: two
        hand-overs of the lock per call. The master runs its slaves one at a time from one
        thread, so the same function is called here through a ``ctypes.PYFUNCTYPE`` prototype
        of the same signature, which keeps the lock (``PyGILState_Ensure`` in a thread that
        holds it is a no-op). A C FMU then holds the lock for its call, which nothing else
        of the master's needs meanwhile."""
        fmu = self._fmu
        if fmu is None or fmu.component is None:
            return None
        raw = getattr(fmu, "_functions", {}).get(function)
        if raw is None or getattr(fmu, "fmiCallLogger", None) is not None:
            return getattr(fmu, function)
        return _keeping_gil(raw)

    def _raw_call(self, function: str, raw, *args) -> None:
        """Call the ctypes function ``raw`` (of :meth:`_raw_function`) with ``args``; the
        status rule and the errors of :meth:`_call`. (The per-step calls inline the same
        lines: ``status = raw(...)``, :meth:`_raw_exception`, :meth:`_raw_status`.)"""
        try:
            status = raw(*args)
        except Exception as exc:
            status = self._raw_exception(function, exc)
        if status:
            self._raw_status(function, status)

    def _raw_exception(self, function: str, exc: Exception) -> int:
        """The status of a raw call that raised ``exc``: FMPy's wrapper (call logger on)
        raises with the status; any other exception (ctypes or argument errors) fails naming
        the call."""
        status = getattr(exc, "status", None)
        if status is None:
            raise self._fail(function, None, f"{type(exc).__name__}: {exc}") from exc
        return status

    def _raw_status(self, function: str, status: int) -> None:
        """The status rule of :meth:`_call` for a non-OK ``status`` of a raw call."""
        if not (status == WARNING and not self.warning_is_error):
            raise self._fail(function, status)

    @staticmethod
    def _prepared_buffers(vrs, dtype, ctype):
        """(value references, count, value buffer, their ctypes pointers) of a prepared
        get or set, made once."""
        vr = np.array(vrs, dtype=np.uint32)
        buf = np.empty(vr.size, dtype=dtype)
        return (vr, vr.size, buf, vr.ctypes.data_as(ctypes.POINTER(ctypes.c_uint)),
                buf.ctypes.data_as(ctypes.POINTER(ctype)))

    def reader(self, type_, vrs):
        """A prepared vectorised get (:meth:`Slave.reader`): value references, the result
        buffer and their pointers made once, the FMI function called directly; each call
        returns a new array (the buffer is copied), Booleans as ``bool``. Same statuses and
        errors as :meth:`get`."""
        if type_ not in self._NUMERIC:
            return super().reader(type_, vrs)
        function, _, dtype, ctype = self._NUMERIC[type_]
        vr, n, out, vr_ptr, out_ptr = self._prepared_buffers(vrs, dtype, ctype)
        if n == 0:
            return lambda: out.copy()
        as_bool = type_ == "Boolean"
        raw = None

        def read():
            nonlocal raw
            if raw is None or self._in_initialization:
                # initialisation mode: the checked path (a read there may build the model)
                values = self.get(type_, vr)
                raw = self._raw_function(function)
                return values
            try:
                status = raw(self._fmu.component, vr_ptr, n, out_ptr)
            except Exception as exc:
                status = self._raw_exception(function, exc)
            if status:
                self._raw_status(function, status)
            return out.astype(bool) if as_bool else out.copy()

        read.value_references = vr
        return read

    def writer(self, type_, vrs):
        """A prepared vectorised set (:meth:`Slave.writer`): the values are copied into a
        buffer made once and the FMI function is called directly; same statuses and errors
        as :meth:`set`."""
        if type_ not in self._NUMERIC:
            return super().writer(type_, vrs)
        _, function, dtype, ctype = self._NUMERIC[type_]
        vr, n, buf, vr_ptr, buf_ptr = self._prepared_buffers(vrs, dtype, ctype)
        raw = None

        def write(values):
            nonlocal raw
            if raw is None:
                self.set(type_, vr, values)
                raw = self._raw_function(function)
                return
            if n == 0:
                return
            if (values.shape if type(values) is np.ndarray else np.shape(values)) != (n,):
                raise ValueError(f"{function}: {n} value references but {np.size(values)} values")
            buf[:] = values
            try:
                status = raw(self._fmu.component, vr_ptr, n, buf_ptr)
            except Exception as exc:
                status = self._raw_exception(function, exc)
            if status:
                self._raw_status(function, status)

        write.value_references = vr
        return write

    def get_real(self, vrs):
        return self._get_numeric("fmi2GetReal", vrs, np.float64, ctypes.c_double)

    def set_real(self, vrs, values):
        self._set_numeric("fmi2SetReal", vrs, values, np.float64, ctypes.c_double)

    def get_integer(self, vrs):
        return self._get_numeric("fmi2GetInteger", vrs, np.int32, ctypes.c_int)

    def set_integer(self, vrs, values):
        self._set_numeric("fmi2SetInteger", vrs, values, np.int32, ctypes.c_int)

    def get_boolean(self, vrs):
        return self._get_numeric("fmi2GetBoolean", vrs, np.int32, ctypes.c_int).astype(bool)

    def set_boolean(self, vrs, values):
        self._set_numeric("fmi2SetBoolean", vrs, np.asarray(values, dtype=bool), np.int32, ctypes.c_int)

    def get_string(self, vrs):
        vr = self._vr(vrs)
        out = (ctypes.c_char_p * vr.size)()
        if vr.size:
            self._call("fmi2GetString", self._fmu.component,
                       vr.ctypes.data_as(ctypes.POINTER(ctypes.c_uint)), vr.size, out)
        return [s.decode("utf-8") if s is not None else "" for s in out]

    def set_string(self, vrs, values):
        vr = self._vr(vrs)
        values = list(values)
        arr = (ctypes.c_char_p * vr.size)(*[str(s).encode("utf-8") for s in values])
        if vr.size:
            self._call("fmi2SetString", self._fmu.component,
                       vr.ctypes.data_as(ctypes.POINTER(ctypes.c_uint)), vr.size, arr)

    # -- state --------------------------------------------------------------------------------
    def get_state(self):
        from fmpy.fmi2 import fmi2FMUstate

        if not self.can_get_and_set_state:
            raise self._fail("fmi2GetFMUstate", None, "the FMU does not declare canGetAndSetFMUstate")
        state = fmi2FMUstate()
        self._call("fmi2GetFMUstate", self._fmu.component, ctypes.byref(state))
        return state

    def set_state(self, state):
        self._call("fmi2SetFMUstate", self._fmu.component, state)

    def free_state(self, state):
        if self._fmu is not None and self._broken_status < ERROR:
            self._call("fmi2FreeFMUstate", self._fmu.component, ctypes.byref(state))
