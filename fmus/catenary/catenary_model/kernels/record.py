"""The constants of the fast step as one record, its layout declared once (:data:`FIELDS`).

The model builds a :class:`StepRecord` once (:func:`make_record`, each field checked against its
kind: a wrong dtype or shape would make numba compile another specialisation at the first step)
and hands the kernel ``tuple(record)``, kept; the kernel names it again with
``StepRecord(*constants)``, which costs nothing in compiled code.

Why a plain tuple at the call and not the namedtuple itself (measured, numba 0.68, 50 fields of
arrays and scalars, median of 7 × 20 000 calls of an empty kernel): the dispatcher types a plain
tuple in C (its fingerprint), a namedtuple through Python's ``typeof`` of every field:
5.5 µs per call against 2.7 µs for the same values as positional arguments and 3.6 µs for the
plain tuple named again inside.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

#: (name, kind) of every constant of :func:`.step.fast_step`, in the record's order; kind
#: ``f8``/``i8`` a scalar, else ``<dtype>[:…]`` a C-contiguous array of that many dimensions
FIELDS = (
    # the integrator: step, Newmark/HHT-α, Rayleigh, v = w + cu·u, the slack block factor,
    # the fixed point's tolerance and iterates, the guarded predictor's bound (< 0: off)
    ("h", "f8"), ("beta", "f8"), ("gamma", "f8"), ("hht", "f8"), ("alpha_r", "f8"),
    ("beta_r", "f8"), ("cu", "f8"), ("cs", "f8"), ("tol", "f8"), ("max_iter", "i8"),
    ("r_tol", "f8"),
    # the fixed DOFs, lumped masses, cables' consistent-mass terms, f0, x0
    ("fixed_idx", "i8[:]"), ("mass", "f8[:]"), ("c_mc", "f8[:]"), ("f0", "f8[:]"),
    ("x0", "f8[:]"),
    # the factor as banded.scaled_factor gives it
    ("fac", "f8[:,:]"), ("fac_d2", "f8[:]"),
    # the slack droppers' columns A⁻¹Gⱼᵀ (slack.dropper_columns; filled per dropper)
    ("zstore", "f8[:,:,:]"), ("zhave", "b1[:]"), ("zwin", "i8[:,:]"), ("zg", "f8[:,:,:,:]"),
    # cables (stride, nodes, compact record), droppers, springs
    ("c_st", "i8"), ("c_a", "i8[:]"), ("c_b", "i8[:]"), ("c_rec", "f8[:,:]"),
    ("d_a", "i8[:]"), ("d_b", "i8[:]"), ("d_l0", "f8[:]"), ("d_k", "f8[:]"), ("d_n0", "f8[:]"),
    ("d_n0e0", "f8[:,:]"), ("d_ke", "f8[:,:]"), ("d_blk", "f8[:,:,:]"),
    ("d_blk0", "f8[:,:,:]"), ("s_dof", "i8[:]"), ("s_k", "f8[:]"),
    # anchored bars (steady arms): first DOF of each node, its 3×3 tangent block at x0,
    # hinge → node at x0, unstressed length, stiffness, N0 e0
    ("g_dof", "i8[:]"), ("g_blk", "f8[:,:,:]"), ("g_d0", "f8[:,:]"), ("g_l0", "f8[:]"),
    ("g_k", "f8[:]"), ("g_n0e0", "f8[:,:]"),
    # wind elements and their tables (aerodynamics.aero_force)
    ("w_a", "i8[:]"), ("w_b", "i8[:]"), ("w_ny", "f8[:,:]"), ("w_half_coef", "f8[:]"),
    ("w_group", "i8[:]"), ("t_alpha", "f8[:]"), ("t_cd", "f8[:]"), ("t_cl", "f8[:]"),
    ("t_off", "i8[:]"), ("t_const", "b1[:]"), ("s_speed", "f8[:]"), ("s_cd", "f8[:]"),
    ("s_off", "i8[:]"), ("s_ref", "f8[:]"),
)

StepRecord = namedtuple("StepRecord", [name for name, _ in FIELDS])

#: the fields of the aerodynamic force (:func:`.aerodynamics.aero_force`'s arguments after
#: the velocity and the element wind, in its order)
AERO_FIELDS = ("w_a", "w_b", "w_ny", "w_half_coef", "w_group", "t_alpha", "t_cd", "t_cl",
               "t_off", "t_const", "s_speed", "s_cd", "s_off", "s_ref")

_DTYPES = {"f8": np.float64, "i8": np.int64, "b1": np.bool_}


def make_record(**values) -> StepRecord:
    """The :class:`StepRecord` of ``values`` (every field of :data:`FIELDS` by name), each
    checked against its kind."""
    missing = [name for name, _ in FIELDS if name not in values]
    extra = sorted(set(values) - set(StepRecord._fields))
    if missing or extra:
        raise ValueError(f"the fast step's record needs exactly the fields of FIELDS: "
                         f"missing {missing}, unknown {extra}")
    out = {}
    for name, kind in FIELDS:
        x = values[name]
        dtype = _DTYPES[kind[:2]]
        if kind in ("f8", "i8"):
            out[name] = float(x) if kind == "f8" else int(x)
            continue
        ndim = kind.count(":")
        if not (isinstance(x, np.ndarray) and x.dtype == dtype and x.ndim == ndim
                and x.flags.c_contiguous):
            raise ValueError(f"the fast step's record field `{name}` must be a C-contiguous "
                             f"{np.dtype(dtype).name} array of {ndim} dimensions, got "
                             f"{type(x).__name__} {getattr(x, 'dtype', '')} "
                             f"{getattr(x, 'shape', '')}")
        out[name] = x
    return StepRecord(**out)
