"""``ocsim aero``: aerodynamic coefficients of a wire cross-section by 2D CFD (OpenFOAM + gmsh).

- :mod:`.profiles` — parametric cross-sections with their sources, and their checks;
- :mod:`.mesh` — the gmsh mesh (2D, one cell thick, boundary layer) and its parameter checks;
- :mod:`.foam` — the OpenFOAM installation, the case templates, running the solver;
- :mod:`.coeffs` — reading ``forceCoeffs`` and averaging over whole lift periods;
- :mod:`.case` — one resumable case folder per (angle, speed) and its record;
- :mod:`.table`, :mod:`.report` — the catenary's coefficient CSV, its provenance, Den Hartog;
- :mod:`.validation` — the validation presets (cylinder at Re = 100, the sign convention);
- :mod:`.command` — the sub-parser and the command.

OpenFOAM and gmsh (the optional extra ``aero``) are needed only when a case runs: importing
this package, its profiles, checks, parsing and tables needs neither.
"""
from .command import add_parser

__all__ = ["add_parser"]
