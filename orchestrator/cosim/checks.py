"""Checks of scenario values shared by the core and the layers above: each raises a
:class:`~ocsim.cosim.errors.ScenarioError` naming the key, the value and the rule."""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping

from .errors import ScenarioError
from .variables import Variable, suggest

__all__ = ["split_reference", "check_value", "check_keys", "number", "check_settable", "expect"]




def split_reference(ref: str, key: str) -> tuple[str, str]:
    """``"instance.variable"`` → (instance, variable), else ScenarioError naming ``key``."""
    if not isinstance(ref, str) or "." not in ref:
        raise ScenarioError(f"`{key}` = {ref!r} must be \"instance.variable\"", key=key)
    inst, var = ref.split(".", 1)
    return inst, var


def check_value(var: Variable, value: Any, key: str) -> Any:
    """``value`` has the type of ``var`` (Reals finite); returns it converted."""
    t = var.base_type
    ok = {
        "Real": isinstance(value, (int, float)) and not isinstance(value, bool),
        "Integer": isinstance(value, int) and not isinstance(value, bool),
        "Boolean": isinstance(value, bool),
        "String": isinstance(value, str),
    }[t]
    if not ok:
        raise ScenarioError(
            f"`{key}` = {value!r}: variable `{var.name}` is {var.type}, got a "
            f"{type(value).__name__}", key=key)
    if t == "Real":
        value = float(value)
        if not math.isfinite(value):
            raise ScenarioError(f"`{key}` = {value!r} must be finite", key=key)
    return value


def check_keys(table: Mapping, allowed: Iterable[str], where: str) -> None:
    """Every key of ``table`` is in ``allowed``, else ScenarioError with a suggestion."""
    allowed = set(allowed)
    for k in table:
        if k not in allowed:
            raise ScenarioError(f"unknown key `{k}` in {where}{suggest(k, allowed)}; allowed: "
                                f"{sorted(allowed)}", key=f"{where}.{k}")


def number(table: Mapping, name: str, where: str, default=None, *, positive=False):
    """`table[name]` as a finite float (> 0 with ``positive``); ``default`` when absent, or
    required when ``default`` is None."""
    if name not in table:
        if default is None:
            raise ScenarioError(f"`{where}.{name}` is required", key=f"{where}.{name}")
        return default
    v = table[name]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ScenarioError(f"`{where}.{name}` = {v!r} must be a finite number", key=f"{where}.{name}")
    if positive and v <= 0:
        raise ScenarioError(f"`{where}.{name}` = {v!r} must be > 0", key=f"{where}.{name}")
    return float(v)


def check_settable(var: Variable, value: Any, key: str) -> Any:
    """``var`` can be set by a scenario (a non-constant parameter or an input) to ``value``."""
    if var.causality not in ("parameter", "input"):
        raise ScenarioError(f"`{key}`: variable `{var.name}` has causality `{var.causality}`; "
                            "rule: only `parameter` and `input` variables can be set", key=key)
    if var.variability == "constant":
        raise ScenarioError(f"`{key}`: variable `{var.name}` is a constant and cannot be set",
                            key=key)
    return check_value(var, value, key)


_KINDS = {dict: "a table", list: "a list", str: "a string"}


def expect(value: Any, kind: type, key: str, *, items: type | None = None) -> Any:
    """``value`` is a ``kind`` (``dict``, ``list`` or ``str``; a list's elements ``items``),
    else ScenarioError: "`key` = value must be a table" (the TOML shape of a scenario key)."""
    ok = isinstance(value, kind) and not (kind is list and items is not None and not all(
        isinstance(v, items) and not isinstance(v, bool) for v in value))
    if not ok:
        what = _KINDS[kind] + (f" of {_KINDS.get(items, items.__name__ + 's')}"
                               .replace("a string", "strings") if items else "")
        raise ScenarioError(f"`{key}` = {value!r} must be {what}", key=key)
    return value
