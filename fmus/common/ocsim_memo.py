"""Results computed once per process and reused: an exact, bounded memo (generic part).

Each model package ships this file as ``<package>/memo.py`` (a link to this file in the source
tree; the FMU build copies its content), so the FMUs never share a module name. A study runs
many cases in one worker process; what a case computes from its parameters alone (the wind
model's AR fit, the catenary's form-finding and static configuration) is the same for every
case with the same parameters, and is computed once here.

Rules:

- **Key**: the SHA-256 :func:`digest` of every input the computation reads, listed by the
  caller (numbers by their exact value, arrays by dtype, shape and bytes, text, nested
  tuples, dataclasses field by field) and of the memo's name. Equal digests mean the same
  function of the same inputs in the same process, hence the same bits: reusing the value is
  exact, and tests compare a case with and without the memo bit for bit.
- **Invalid** when any input differs (another key), and with the process: the memo lives in
  memory only, so new code is never served an old value. The computations are deterministic
  for a fixed number of BLAS threads, which ocsim's runs hold at one (the master's
  ``BLAS_THREADS``); a host that changes the thread count between two instances should clear
  the memo (:meth:`Memo.clear`) or switch it off.
- **Bounded**: at most ``max_bytes`` (the numpy arrays a value holds, counted once each); the
  value used the longest ago is dropped first; a value larger than the bound is not kept.
- **Shared values are never handed out**: :meth:`Memo.get` returns what ``copy`` makes of the
  kept value (by default the value itself, for values made read-only by the caller).
- **Off** with the environment variable ``OCSIM_MEMO=0`` (read at each call): every value is
  computed afresh, as before the memo existed.
"""
from __future__ import annotations

import collections
import dataclasses
import hashlib
import os
import struct
import threading
from typing import Any, Callable

import numpy as np

#: environment variable that switches every memo of the process off when set to "0"
ENV_SWITCH = "OCSIM_MEMO"


def enabled() -> bool:
    """The memos are on (``OCSIM_MEMO`` is not "0")."""
    return os.environ.get(ENV_SWITCH, "1").strip() != "0"


def _feed(h, value: Any) -> None:
    """Feed ``value`` into the hash ``h`` with its type, so that 1, 1.0 and "1" differ."""
    if value is None or isinstance(value, bool):
        h.update(f"<{value!r}>".encode())
    elif isinstance(value, (int, np.integer)):
        h.update(b"i" + str(int(value)).encode() + b";")
    elif isinstance(value, (float, np.floating)):
        h.update(b"f" + struct.pack("<d", float(value)))
    elif isinstance(value, str):
        data = value.encode("utf-8")
        h.update(b"s" + str(len(data)).encode() + b":" + data)
    elif isinstance(value, bytes):
        h.update(b"b" + str(len(value)).encode() + b":" + value)
    elif isinstance(value, np.ndarray):
        a = np.ascontiguousarray(value)
        h.update(f"a{a.dtype.str}{a.shape}:".encode())
        h.update(a.tobytes())
    elif isinstance(value, (tuple, list)):
        h.update(f"t{len(value)}(".encode())
        for v in value:
            _feed(h, v)
        h.update(b")")
    elif isinstance(value, dict):
        h.update(f"d{len(value)}{{".encode())
        for k in sorted(value, key=repr):
            _feed(h, k)
            _feed(h, value[k])
        h.update(b"}")
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        h.update(f"D{type(value).__qualname__}(".encode())
        for f in dataclasses.fields(value):
            _feed(h, f.name)
            _feed(h, getattr(value, f.name))
        h.update(b")")
    else:
        raise TypeError(f"memo key: cannot digest a {type(value).__name__} ({value!r:.80}); "
                        "rule: numbers, text, bytes, numpy arrays, tuples, lists, dicts, "
                        "dataclasses")


def digest(*parts: Any) -> str:
    """SHA-256 (hex) of ``parts`` (see the module docstring for what may be digested)."""
    h = hashlib.sha256()
    _feed(h, parts)
    return h.hexdigest()


def nbytes(value: Any, _seen: set | None = None, _depth: int = 0) -> int:
    """[bytes] the numpy arrays ``value`` holds (in containers and object attributes, each
    array's memory counted once), plus a small fixed cost per object."""
    seen = set() if _seen is None else _seen
    if id(value) in seen or _depth > 12:
        return 0
    seen.add(id(value))
    if isinstance(value, np.ndarray):
        base = value
        while isinstance(base.base, np.ndarray):
            base = base.base
        if base is not value:
            return nbytes(base, seen, _depth + 1)
        return int(value.nbytes)
    if isinstance(value, (int, float, str, bytes, bool, type(None), np.generic)):
        return 64
    if isinstance(value, dict):
        items = list(value.values()) + list(value.keys())
    elif isinstance(value, (list, tuple, set, frozenset)):
        items = list(value)
    elif hasattr(value, "__dict__"):
        items = list(vars(value).values())
    elif hasattr(value, "__slots__"):
        items = [getattr(value, s) for s in value.__slots__ if hasattr(value, s)]
    else:
        return 64
    return 64 + sum(nbytes(v, seen, _depth + 1) for v in items)


class Memo:
    """An exact, bounded, process-level memo (see the module docstring).

    ``copy`` makes what :meth:`get` hands out from the kept value (default: the value itself,
    for read-only values); ``keep`` makes what is kept from a value just computed (default:
    the value itself; e.g. ``copy.deepcopy`` when the caller goes on changing its value)."""

    def __init__(self, name: str, max_bytes: int, *, copy: Callable[[Any], Any] | None = None,
                 keep: Callable[[Any], Any] | None = None):
        self.name = name
        self.max_bytes = int(max_bytes)
        self._copy = copy or (lambda v: v)
        self._keep = keep or (lambda v: v)
        self._values: "collections.OrderedDict[str, tuple[Any, int]]" = collections.OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    @property
    def bytes(self) -> int:
        """[bytes] held now."""
        with self._lock:
            return sum(n for _, n in self._values.values())

    def __len__(self) -> int:
        with self._lock:
            return len(self._values)

    def clear(self) -> None:
        """Drop every kept value and reset the counts of hits and misses."""
        with self._lock:
            self._values.clear()
            self.hits = self.misses = 0

    def get(self, key: str, make: Callable[[], Any]) -> Any:
        """The value of ``key``: kept from an earlier call, else ``make()`` (and kept if it
        fits). With the memos off (``OCSIM_MEMO=0``) always ``make()``, nothing kept."""
        return self.lookup(key, make)[0]

    def lookup(self, key: str, make: Callable[[], Any]) -> tuple[Any, bool]:
        """(:meth:`get`'s value, whether it was kept from an earlier call)."""
        if not enabled() or self.max_bytes <= 0:
            return make(), False
        with self._lock:
            hit = self._values.get(key)
            if hit is not None:
                self._values.move_to_end(key)
                self.hits += 1
                return self._copy(hit[0]), True
        value = make()
        kept = self._keep(value)
        size = nbytes(kept)
        with self._lock:
            self.misses += 1
            if size <= self.max_bytes:
                self._values[key] = (kept, size)
                self._values.move_to_end(key)
                total = sum(n for _, n in self._values.values())
                while total > self.max_bytes and len(self._values) > 1:
                    _, (_, n) = self._values.popitem(last=False)
                    total -= n
        return value, False
