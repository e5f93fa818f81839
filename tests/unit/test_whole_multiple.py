"""One rule for "a whole multiple of a step": ``whole_multiple`` of ``fmus/common/ocsim_bounds.py``,
shipped into the catenary and pantograph packages as ``bounds.py`` and loaded by the master
(``ocsim.cosim.shared_rules``). The models' step rule and the master's whole numbers of
steps accept and refuse the same ratios, each with its own error."""
from __future__ import annotations

import math

import pytest

from ocsim_catenary import InputError, substeps
from ocsim_catenary import bounds as cat_bounds
from ocsim.cosim.algorithm import whole_steps
from ocsim.cosim.errors import ScenarioError
from ocsim.cosim.shared_rules import WHOLE_MULTIPLE_RTOL, whole_multiple
from ocsim_pantograph import Pantograph, PantographError, PantographParams
from ocsim_pantograph import bounds as pan_bounds

#: (ratio, whole number or None)
CASES = [
    (4.6 / 0.00025, 18400),          # decimal times: a few ulp off their integer
    (0.001 / 0.0005, 2),
    (0.003 / 0.001, 3),
    (1.0, 1),
    (7.0 * (1 + 0.5 * WHOLE_MULTIPLE_RTOL), 7),
    (7.0 * (1 + 2 * WHOLE_MULTIPLE_RTOL), None),
    (1.5, None),
    (0.4, None),
    (0.0, None),
    (-2.0, None),
    (math.nan, None),
    (math.inf, None),
]


def test_the_models_ship_the_masters_function():
    for module in (cat_bounds, pan_bounds):
        assert module.WHOLE_MULTIPLE_RTOL == WHOLE_MULTIPLE_RTOL
        assert module.whole_multiple.__code__.co_code == whole_multiple.__code__.co_code


@pytest.mark.parametrize("ratio, n", CASES)
def test_whole_multiple(ratio, n):
    assert whole_multiple(ratio) == n


@pytest.mark.parametrize("ratio, n", [c for c in CASES if c[0] > 0 and math.isfinite(c[0])])
def test_the_models_and_the_master_agree(ratio, n):
    time_step = 0.0005
    h = ratio * time_step
    pantograph = Pantograph(PantographParams(time_step=time_step))
    if n is None:
        with pytest.raises(InputError, match="must be an integer multiple of `time_step`"):
            substeps(h, time_step)
        with pytest.raises(PantographError, match="must be an integer multiple of `time_step`"):
            pantograph.substeps(h)
        with pytest.raises(ScenarioError, match="must be a whole number ≥ 1"):
            whole_steps(h / time_step, "`x` / `step_size`", "simulation.x")
    else:
        assert substeps(h, time_step) == pantograph.substeps(h) == n
        assert whole_steps(h / time_step, "`x` / `step_size`", "simulation.x") == n
