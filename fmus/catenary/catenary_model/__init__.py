"""ocsim_catenary: nonlinear 3D finite element model of a railway overhead contact line.

Pure numpy/scipy (no FMI). Seed: Song et al. 2018, J. Vib. Acoust. 140(1) 011010, §2, §3.2, §5.
See ``fmus/catenary/README.md`` for the equations, the decisions and the validation evidence.
"""

from .catenary import HELD_WIND, CatenaryModel, substeps
from .formfinding import wind_points
from .errors import CatenaryError, ConvergenceError, InputError, ParameterError
from .parameters import (PARAMETER_SETS, CatenaryBuild, CatenaryParams, ParameterSetChoice,
                         build_for, get_parameter_set)
from .reports import (SEED_TABLE_3, SEED_TABLE_4, SEED_TABLE_5, FirstFrequencies,
                      first_frequencies, modes_table, statics_report)

__all__ = [
    "CatenaryModel", "HELD_WIND", "substeps", "CatenaryParams", "CatenaryBuild", "PARAMETER_SETS", "get_parameter_set",
    "ParameterSetChoice",
    "build_for", "wind_points", "CatenaryError", "ConvergenceError", "InputError", "ParameterError",
    "statics_report", "modes_table", "first_frequencies", "FirstFrequencies",
    "SEED_TABLE_3", "SEED_TABLE_4", "SEED_TABLE_5",
]
