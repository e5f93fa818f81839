"""ocsim_wind: the spatial 3D stochastic wind field of Song et al. (2018) §3.1.

Pure numpy/scipy, no FMI and no I/O: spectra (:mod:`.spectra`), Davenport coherence and
Wiener-Khinchin correlation matrices (:mod:`.correlation`), the multivariate AR(p) model
(:mod:`.autoregressive`), the wind-axes rotation (:mod:`.rotation`), the point geometry
(:mod:`.geometry`) and the streaming generator (:class:`WindField`).
"""
from .autoregressive import ARModel, fit_ar
from .correlation import coherence_distance, correlation_matrices, davenport
from .errors import ModelError, ParameterError, WindError
from .field import COMPONENTS, WindField
from .geometry import WindSites, wind_points, wind_sites
from .parameters import WindBuild, WindParams
from .rotation import wind_axes
from .spectra import DEFAULT_SPECTRA, SPECTRA, VARIANCE_FACTOR

__all__ = [
    "ARModel", "fit_ar", "coherence_distance", "correlation_matrices", "davenport",
    "ModelError", "ParameterError", "WindError", "COMPONENTS", "WindField", "WindSites",
    "wind_points", "wind_sites",
    "WindBuild", "WindParams", "wind_axes", "DEFAULT_SPECTRA", "SPECTRA", "VARIANCE_FACTOR",
]
