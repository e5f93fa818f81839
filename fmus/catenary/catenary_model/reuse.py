"""The catenary's static configuration built once per process and parameter set.

:func:`static_model` is ``CatenaryModel(params, build)`` — mesh, form-finding, the structure,
the dynamics set-up with the gravity equilibrium, the factorisation and (fast path) the
compiled kernel — taken from :data:`STATIC_MODELS` when a model of the same parameters and
build was made before in this process: a study's cases differ in the wind, not in the line.

Exact by construction: the key is the digest of every field of ``params`` and ``build`` (all
the constructor reads), the memo keeps a deep copy of the model as it left the constructor
(never stepped) and hands out a deep copy of that (a copy continues bit-identically, the
model's own contract; ``tests/unit/test_reuse_caches.py`` compares runs with and without).
Invalid with another parameter or build value, or in another process (:mod:`.memo`). The mean
wind equilibrium (``start_in_wind_equilibrium``) is not kept: it depends on the wind at the
start, which is drawn with the seed.
"""
from __future__ import annotations

import copy

from . import memo
from .catenary import CatenaryModel
from .parameters import CatenaryBuild, CatenaryParams

__all__ = ["static_model", "STATIC_MODELS"]

#: models as built, by the digest of (params, build). Choice: 256 MiB, e.g. 10 of the seed
#: catenary's fast path at 0.25 m elements (23 MiB each) or 160 at 1 m on the nonlinear path
#: (1.6 MiB each); the EN 50318 line is about the same size as the seed's.
STATIC_MODELS = memo.Memo("catenary static configuration", 256 * 2 ** 20,
                          copy=copy.deepcopy, keep=copy.deepcopy)


def static_model(params: CatenaryParams, build: CatenaryBuild) -> tuple[CatenaryModel, bool]:
    """(``CatenaryModel(params, build)`` or a copy of the one built before with the same
    values, whether it was such a copy)."""
    key = memo.digest("catenary-model", params, build)
    return STATIC_MODELS.lookup(key, lambda: CatenaryModel(params, build))
