"""The compiled kernels' codes, one table each, read by the kernels and by the model (pure
Python: importing it needs no numba).

- the status of a step (:func:`.step.fast_step` returns it; the caller raises the model's
  errors): 0 converged; 1 the slack set did not settle; 2 non-finite increment; 3 no
  convergence;
- the wind mode ``with_wind`` of a step: no wind, or one per ``aero_velocity`` of the
  parameters (:data:`AERO_MODES`, whose keys are the parameter's choices);
- the columns of an element's aerodynamic linearisation (``aero_velocity = "linear"``).
"""

OK, SLACK_UNSETTLED, DIVERGED, NOT_CONVERGED = 0, 1, 2, 3
#: ``with_wind`` of :func:`.step.fast_step`: no wind; the aerodynamic force at every iterate's
#: wire velocity; once per step at the predictor's velocity; once per step at the predictor's
#: velocity from a linearisation made when the element wind changes
NO_WIND, AERO_ITERATE, AERO_PREDICTOR, AERO_LINEAR = 0, 1, 2, 3
#: ``aero_velocity`` (the parameter's choices, in this order) -> its ``with_wind`` code
AERO_MODES = {"iterate": AERO_ITERATE, "predictor": AERO_PREDICTOR, "linear": AERO_LINEAR}

#: columns of the aerodynamic linearisation ``lin`` (E, 8) of ``aero_velocity = "linear"``
#: (:func:`.aerodynamics.aero_linearise`), one row per wind element: the relative wind (w_y', w_z) it was made
#: at, the element's half force (F_y', F_z) there (what :func:`.aerodynamics.aero_force` gives each node) and
#: its Jacobian ∂(F_y', F_z)/∂(w_y', w_z), row by row (∂F_y'/∂w_y', ∂F_y'/∂w_z, ∂F_z/∂w_y',
#: ∂F_z/∂w_z)
LIN_WY, LIN_WZ, LIN_FY, LIN_FZ, LIN_J = 0, 1, 2, 3, 4
LIN_COLUMNS = 8
