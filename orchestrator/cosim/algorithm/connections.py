"""Connections and the exchange of values between slaves.

:class:`Connection` is one output → input link; :func:`check_connection` its rules (causality
output → input, equal types); :class:`Exchange` caches every slave's connected outputs (one get
per variable type) and assembles every slave's inputs (one set per type), FMI-NOTES point 7.
"""

from __future__ import annotations

import dataclasses
from typing import Mapping, Sequence

import numpy as np

from ..errors import ScenarioError
from ..slave import Slave
from ..variables import Variable

__all__ = ["Connection", "check_connection", "Exchange", "same_values"]


@dataclasses.dataclass(frozen=True)
class Connection:
    """Output ``source.source_variable`` feeds input ``target.target_variable``."""

    source: str
    source_variable: Variable
    target: str
    target_variable: Variable

    def __str__(self) -> str:
        return (f"{self.source}.{self.source_variable.name} -> "
                f"{self.target}.{self.target_variable.name}")


def check_connection(conn: Connection) -> None:
    """Causality output → input and equal types, else ScenarioError."""
    s, t = conn.source_variable, conn.target_variable
    if s.causality != "output":
        raise ScenarioError(
            f"connection `{conn}`: source `{conn.source}.{s.name}` has causality `{s.causality}`, "
            "rule: a connection starts at an `output`", key=str(conn))
    if t.causality != "input":
        raise ScenarioError(
            f"connection `{conn}`: target `{conn.target}.{t.name}` has causality `{t.causality}`, "
            "rule: a connection ends at an `input`", key=str(conn))
    if s.base_type != t.base_type:
        raise ScenarioError(
            f"connection `{conn}`: type mismatch, `{conn.source}.{s.name}` is {s.type} but "
            f"`{conn.target}.{t.name}` is {t.type} (rule: equal types)", key=str(conn))


class Exchange:
    """Caches the connected outputs of every slave and assembles every slave's inputs.

    Each slave's connected outputs are read with one prepared get per variable type
    (:meth:`Slave.reader`) right after it stepped (:meth:`refresh`), its inputs written with
    one prepared set per type (:meth:`push`). An observer that reads other variables of a
    slave after every ``stride``-th step (the recorder) asks for them with
    :meth:`request_reads`: in the steps that end at a multiple of ``stride`` the slave's
    refresh then reads them in the same get as its connected outputs, and
    :meth:`requested_values` hands them over, as long as nothing was set on the slave since
    that read (a set may change a direct-feedthrough output; the observer then reads
    itself)."""

    def __init__(self, slaves: Mapping[str, Slave], connections: Sequence[Connection]):
        self.slaves = slaves
        out_vrs: dict[str, dict[str, list[int]]] = {n: {} for n in slaves}
        for c in connections:
            lst = out_vrs[c.source].setdefault(c.source_variable.base_type, [])
            if c.source_variable.vr not in lst:
                lst.append(c.source_variable.vr)
        self.out_vrs = {
            n: {t: np.asarray(v, dtype=np.uint32) for t, v in d.items()} for n, d in out_vrs.items()
        }
        pos = {n: {t: {vr: i for i, vr in enumerate(v)} for t, v in d.items()}
               for n, d in out_vrs.items()}
        # per target, per type: target vrs and (source, index array) segments in that order
        self.in_plan: dict[str, dict[str, tuple[np.ndarray, list[tuple[str, np.ndarray]]]]] = {}
        self.sources_of: dict[str, set[str]] = {n: set() for n in slaves}
        grouped: dict[tuple[str, str, str], list[Connection]] = {}
        for c in connections:
            grouped.setdefault((c.target, c.target_variable.base_type, c.source), []).append(c)
            self.sources_of[c.target].add(c.source)
        for (target, type_, source), conns in grouped.items():
            vrs, segs = self.in_plan.setdefault(target, {}).get(type_, (np.empty(0, np.uint32), []))
            idx = np.asarray([pos[source][type_][c.source_variable.vr] for c in conns], dtype=np.intp)
            vrs = np.concatenate([vrs, np.asarray([c.target_variable.vr for c in conns], np.uint32)])
            segs = segs + [(source, idx)]
            self.in_plan[target][type_] = (vrs, segs)
        self.cache: dict[str, dict[str, object]] = {n: {} for n in slaves}
        # human-readable names of the cached outputs, for convergence reports
        self.out_names = {
            n: {t: [f"{n}.{_name_of(slaves[n], vr)}" for vr in v] for t, v in d.items()}
            for n, d in self.out_vrs.items()
        }
        # gather: per target, per type, the segments; a segment that is a whole cached array
        # in order is handed on as it is (index None)
        self._gather_plan = {
            target: [(type_, [(src, None if _whole(idx, self.out_vrs[src][type_].size) else idx)
                              for src, idx in segs])
                     for type_, (vrs, segs) in plan.items()]
            for target, plan in self.in_plan.items()}
        self._writers: dict[str, list] = {}
        # requested reads (request_reads): per slave a list of (stride, type, vrs); the read
        # plans per slave and set of due requests; the values of the last refresh with them
        self._requests: dict[str, list[tuple[int, str, np.ndarray]]] = {n: [] for n in slaves}
        self._read_plans: dict[tuple[str, tuple], list] = {}
        self._due_requests: dict[str, tuple] = {n: () for n in slaves}
        self._requested: dict[str, dict[int, np.ndarray] | None] = {n: None for n in slaves}
        self._request_list: list = []
        # held outputs (set_held_sources): per target the sources held over several of its
        # steps; how often each source refreshed; the refresh count of each (target, type,
        # source) segment when it was last set on the target; per target its plan of writers
        self._held: dict[str, frozenset] = {}
        self._version: dict[str, int] = {n: 0 for n in slaves}
        self._pushed: dict[tuple[str, str, str], int] = {}
        self._held_writers: dict[str, list] = {}
        #: sets of held values skipped since the exchange was made (for benches and tests)
        self.skipped_sets = 0

    # -- held outputs -------------------------------------------------------------------------
    def set_held_sources(self, held: Mapping[str, Sequence[str]]) -> None:
        """``held``: target → the sources whose outputs it receives that stay the same over
        several of its steps (a decimated slower source). :meth:`push_fresh` sets their values
        on the target only when the source refreshed since they were last set there."""
        self._held = {t: frozenset(s) & self.sources_of.get(t, set()) for t, s in held.items()}
        self._held = {t: s for t, s in self._held.items() if s}
        self._held_writers = {}
        self._pushed = {}

    def forget(self, target: str) -> None:
        """The inputs of ``target`` are no longer known to be the values last set (its FMU
        state was restored): :meth:`push_fresh` sets every one of them again. Rule: whatever
        restores a slave's FMU state, or sets its inputs other than through this exchange,
        while the exchange steps, calls this (the iterative algorithm does after each
        ``set_state``)."""
        for key in [k for k in self._pushed if k[0] == target]:
            del self._pushed[key]

    def _held_plan(self, target: str) -> list:
        """Per type: (writer of the other segments and those segments, or None; [(source,
        index or None, writer)] of the held sources). Text inputs are never split."""
        slave = self.slaves[target]
        held = self._held[target]
        plan = []
        for type_, (vrs, segs) in self.in_plan.get(target, {}).items():
            fresh_vrs, fresh, singles, start = [], [], [], 0
            for src, idx in segs:
                seg_vrs = vrs[start:start + idx.size]
                start += idx.size
                whole = None if _whole(idx, self.out_vrs[src][type_].size) else idx
                if src in held and type_ != "String":
                    singles.append((src, whole, slave.writer(type_, seg_vrs)))
                else:
                    fresh_vrs.append(seg_vrs)
                    fresh.append((src, idx, whole))
            write = (slave.writer(type_, np.concatenate(fresh_vrs)), fresh) if fresh else None
            plan.append((type_, write, singles))
        return plan

    def push_fresh(self, target: str) -> None:
        """``push(target, gather(target))``, except that values of a held source
        (:meth:`set_held_sources`) that has not refreshed since they were last set on
        ``target`` are not set again: the FMU holds its inputs (FMI 2.0: an input keeps its
        value until it is set), so the same values would be set once more for nothing."""
        if target not in self._held:
            self.push(target, self.gather(target))
            return
        plan = self._held_writers.get(target)
        if plan is None:
            plan = self._held_writers[target] = self._held_plan(target)
        cache, wrote = self.cache, False
        for type_, fresh, singles in plan:
            if fresh is not None:
                write, segs = fresh
                if type_ == "String":
                    write([cache[s][type_][i] for s, idx, _ in segs for i in idx])
                else:
                    parts = [cache[s][type_] if whole is None else np.asarray(cache[s][type_])[idx]
                             for s, idx, whole in segs]
                    write(parts[0] if len(parts) == 1 else np.concatenate(parts))
                wrote = True
            for src, idx, write in singles:
                key = (target, type_, src)
                version = self._version[src]
                if self._pushed.get(key) == version:
                    self.skipped_sets += 1
                    continue
                values = cache[src][type_]
                write(values if idx is None else np.asarray(values)[idx])
                self._pushed[key] = version
                wrote = True
        if wrote:
            self._requested[target] = None      # a set may change what was read

    # -- requested reads ----------------------------------------------------------------------
    def request_reads(self, name: str, type_: str, vrs, stride: int) -> tuple[str, int]:
        """Read ``vrs`` (one base type) of slave ``name`` in its refresh of every step that ends
        at a multiple of ``stride`` steps; returns the handle for :meth:`requested_values`."""
        self._requests[name].append((int(stride), type_, np.asarray(vrs, dtype=np.uint32)))
        self._read_plans = {k: v for k, v in self._read_plans.items() if k[0] != name}
        # per slave with requests: (name, requests, all of them when every one is due at every
        # step, else None: worked out at each step)
        self._request_list = [
            (n, r, tuple(range(len(r))) if all(q[0] == 1 for q in r) else None)
            for n, r in self._requests.items() if r]
        return name, len(self._requests[name]) - 1

    def begin_step(self, k_next: int) -> None:
        """The algorithm starts the step that ends at step count ``k_next``: the refreshes in
        it include the requests due then (:meth:`request_reads`)."""
        for name, requests, every in self._request_list:
            self._due_requests[name] = every if every is not None else _due_now(requests, k_next)

    def end_requests(self) -> None:
        """No request is due in the refreshes that follow (initial exchange)."""
        for name in self._due_requests:
            self._due_requests[name] = ()

    def requested_values(self, handle: tuple[str, int]):
        """The values of a request read at the slave's last refresh, or None if they were not
        read there or something was set on the slave since."""
        name, i = handle
        got = self._requested[name]
        return None if got is None else got.get(i)

    def _read_plan(self, name: str, due: tuple) -> list:
        """Per type: (reader, number of connected outputs, {request: slice}): one get of the
        connected outputs followed by the variables of each due request in the request's
        order (also those among the connected outputs: each request is then one slice of
        the values read, not a gather)."""
        key = (name, due)
        plan = self._read_plans.get(key)
        if plan is not None:
            return plan
        slave = self.slaves[name]
        types: dict[str, list[int]] = {t: list(map(int, v)) for t, v in self.out_vrs[name].items()}
        n_conn = {t: len(v) for t, v in types.items()}
        wanted: dict[str, dict[int, slice]] = {}
        for i in due:
            _, type_, vrs = self._requests[name][i]
            lst = types.setdefault(type_, [])
            start = len(lst)
            lst.extend(map(int, vrs))
            wanted.setdefault(type_, {})[i] = slice(start, len(lst))
        plan = [(type_, slave.reader(type_, vrs), n_conn.get(type_), wanted.get(type_, {}))
                for type_, vrs in types.items()]
        self._read_plans[key] = plan
        return plan

    # -- exchange -----------------------------------------------------------------------------
    def refresh(self, name: str) -> None:
        self._version[name] += 1
        cache = self.cache[name]
        due = self._due_requests[name]
        requested = {} if due else None
        for type_, read, n_conn, wanted in self._read_plan(name, due):
            values = read()
            if n_conn is not None:
                cache[type_] = values if not wanted else values[:n_conn]
            for i, sel in wanted.items():
                requested[i] = values[sel]     # a view of the new array of this read
        self._requested[name] = requested

    def gather(self, target: str) -> dict[str, object]:
        values = {}
        for type_, segs in self._gather_plan.get(target, ()):
            if type_ == "String":
                values[type_] = [self.cache[s][type_][i] for s, idx in self.in_plan[target][type_][1]
                                 for i in idx]
                continue
            parts = [self.cache[s][type_] if idx is None else np.asarray(self.cache[s][type_])[idx]
                     for s, idx in segs]
            values[type_] = parts[0] if len(parts) == 1 else np.concatenate(parts)
        return values

    def push(self, target: str, values: Mapping[str, object]) -> None:
        writers = self._writers.get(target)
        if writers is None:
            slave = self.slaves[target]
            writers = self._writers[target] = [
                (type_, slave.writer(type_, vrs)) for type_, (vrs, _) in self.in_plan.get(target, {}).items()]
        for type_, write in writers:
            write(values[type_])
        if writers:
            self._requested[target] = None      # a set may change what was read
            if self._pushed:
                self.forget(target)             # set by this path: push_fresh sets all again

    def snapshot(self, names: Sequence[str] | None = None) -> dict[str, dict[str, object]]:
        names = list(self.slaves) if names is None else names
        return {n: {t: (list(v) if t == "String" else np.array(v)) for t, v in self.cache[n].items()}
                for n in names}


def _due_now(requests: list, k_next: int) -> tuple:
    """The indices of the ``requests`` (stride, type, vrs) due at step count ``k_next``."""
    return tuple(i for i, (stride, _, _) in enumerate(requests) if k_next % stride == 0)


def _whole(idx: np.ndarray, size: int) -> bool:
    """``idx`` takes a whole array of ``size`` in order (0, 1, …, size − 1)."""
    return idx.size == size and bool(np.array_equal(idx, np.arange(size)))


def _name_of(slave: Slave, vr: int) -> str:
    for v in slave.variables.values():
        if v.vr == vr:
            return v.name
    return f"vr{vr}"


def same_values(a: dict, b: dict) -> bool:
    for n in a:
        for t in a[n]:
            if t not in b.get(n, {}):
                return False
            x, y = a[n][t], b[n][t]
            if t == "String":
                if list(x) != list(y):
                    return False
            elif not np.array_equal(np.asarray(x), np.asarray(y), equal_nan=(t == "Real")):
                return False  # a NaN that stays NaN has settled
    return True
