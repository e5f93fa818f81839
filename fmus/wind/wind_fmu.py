"""WindField.fmu: the pythonfmu slave of the spatial stochastic wind field (thin layer).

Parameters are the fields of :class:`ocsim_wind.WindParams`; outputs ``wind_vx[i]``,
``wind_vy[i]``, ``wind_vz[i]`` for i = 1..N (N = 2W, W = S*P + 1; 1..W contact wire,
W+1..2W messenger, ordered by X), the total wind velocity in the global frame. The point
layout is :func:`ocsim_wind.wind_points` (the catenary samples the same points).

Initialisation contract (``ocsim_fmi_common``): the outputs are ``initial=calculated``; the
first read in initialisation mode builds the field (spectra, AR fit: the expensive part) from
the parameters set so far and gives the wind at the start time; a parameter set to another
value rebuilds it. The FMU has no inputs: no output depends on one.
"""
from __future__ import annotations

from ocsim_fmi_common import OcsimSlave, describe_build
from ocsim_wind import ParameterError, WindBuild, WindField, WindParams


class WindFieldSlave(OcsimSlave):
    build_file = "wind_build.json"
    model_name = "WindField"
    refusal_errors = (ParameterError,)
    dependencies = {
        "outputs": {"wind_vx": (), "wind_vy": (), "wind_vz": ()},
        "initial": {"wind_vx": (), "wind_vy": (), "wind_vz": ()},
    }

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.wind_build = WindBuild(**self.build_counts("spans", "wind_points_per_span"))
        self.description = describe_build(
            "3D stochastic wind field (Kaimal/Tieleman/Panofsky spectra, Davenport "
            "coherence, multivariate AR model of Song et al. 2018 §3.1 or spectral "
            "representation) at "
            f"{self.wind_build.n_points} points along contact and messenger wires",
            self.build_options)
        self.add_parameters(WindParams)
        N = self.wind_build.n_points
        W = self.wind_build.points_per_wire
        for axis in ("x", "y", "z"):
            self.add_outputs(f"wind_v{axis}", N, "m/s",
                             f"Wind velocity {axis.upper()} at point {{i}} "
                             f"(1..{W} contact wire, {W + 1}..{N} messenger)")

    def create_model(self):
        return WindField(self.build_params(WindParams), self.wind_build)

    def step_model(self, current_time, step_size):
        pass  # the field is a function of time: outputs are evaluated at the step's end

    def update_outputs(self):
        v = self.model.velocity(self._time)
        self.set_output("wind_vx", v[:, 0])
        self.set_output("wind_vy", v[:, 1])
        self.set_output("wind_vz", v[:, 2])
