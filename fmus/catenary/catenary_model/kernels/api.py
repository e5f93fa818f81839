"""The compiled kernels' names in one namespace (what :func:`..kernel_loader.load_kernels`
returns); the modules themselves as attributes too (``k.banded._increment``)."""

from . import aerodynamics, banded, codes, forces, record, slack, slack_law, step  # noqa: F401
from .aerodynamics import aero_force, aero_linear, aero_linearise, wind_at_elements  # noqa: F401
from .banded import banded_solve, scaled_factor, step_solve  # noqa: F401
from .codes import *  # noqa: F401,F403
from .forces import cable_record, mass_product, pseudo_force, stiffness_product  # noqa: F401
from .slack import Z_DROP, dropper_columns, dropper_forces  # noqa: F401
from .step import fast_step  # noqa: F401
