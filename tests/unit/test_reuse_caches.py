"""Work done once per process, not per case (issue 24): the memo's rules, and each reuse
bit-identical to computing afresh.

- ``fmus/common/ocsim_memo.py`` (shipped as ``wind_model/memo.py``, ``catenary_model/memo.py``):
  keys are digests of every input, values bounded in bytes, ``OCSIM_MEMO=0`` switches it off;
- the wind model's AR fit reused across seeds (``ocsim_wind.field.AR_FITS``);
- the catenary's static configuration reused across cases (``ocsim_catenary.reuse``);
- the FMU model descriptions read once per file version (``ocsim.cosim.fmu_file``).
"""
from __future__ import annotations

import copy
import os
import shutil

import numpy as np
import pytest

from ocsim_catenary import CatenaryBuild, CatenaryParams, CatenaryModel
from ocsim_catenary import memo
from ocsim_catenary.reuse import STATIC_MODELS, static_model
from ocsim_wind import WindBuild, WindField, WindParams
from ocsim_wind import field as wind_field

SMALL_WIND = WindBuild(spans=2, wind_points_per_span=5)
SMALL_LINE = CatenaryBuild(spans=2, droppers_per_span=5, wind_points_per_span=5, pantographs=1)


@pytest.fixture
def memo_on(monkeypatch):
    monkeypatch.setenv(memo.ENV_SWITCH, "1")
    wind_field.AR_FITS.clear()
    STATIC_MODELS.clear()
    yield
    wind_field.AR_FITS.clear()
    STATIC_MODELS.clear()


# -- the memo's rules -------------------------------------------------------------------------
def test_digest_tells_types_values_and_array_layouts_apart():
    d = memo.digest
    assert d(1) != d(1.0) != d("1") and d(1) != d(True)
    assert d(0.1) != d(np.nextafter(0.1, 1.0))              # the next double differs
    assert d(np.zeros(3)) != d(np.zeros(3, np.float32)) != d(np.zeros((3, 1)))
    assert d(np.arange(4.0)) == d(np.arange(4.0)[::1].copy())
    assert d((1, 2)) != d((2, 1)) and d({"a": 1, "b": 2}) == d({"b": 2, "a": 1})
    assert d(CatenaryParams()) != d(CatenaryParams(contact_tension=27001.0))
    with pytest.raises(TypeError, match="cannot digest a function"):
        d(lambda: 0)


def test_memo_is_bounded_least_recently_used_and_can_be_switched_off(monkeypatch):
    monkeypatch.setenv(memo.ENV_SWITCH, "1")
    m = memo.Memo("test", max_bytes=3 * 8000 + 500)
    made = []

    def make(i):
        made.append(i)
        return np.full(1000, float(i))                   # 8000 bytes

    for i in (1, 2, 3):
        m.get(str(i), lambda i=i: make(i))
    assert len(m) == 3 and m.bytes <= m.max_bytes
    m.get("1", lambda: make(-1))                          # a hit: 1 used last now
    m.get("4", lambda: make(4))                           # drops 2, the oldest used
    assert made == [1, 2, 3, 4] and len(m) == 3
    m.get("2", lambda: make(2))
    assert made[-1] == 2                                  # made again: it had been dropped
    big = memo.Memo("big", max_bytes=100)
    big.get("x", lambda: np.zeros(1000))
    assert len(big) == 0                                  # larger than the bound: not kept
    monkeypatch.setenv(memo.ENV_SWITCH, "0")
    m.get("1", lambda: make(100))
    assert made[-1] == 100 and m.lookup("3", lambda: 0) == (0, False)


# -- the wind model's fit, reused across seeds ------------------------------------------------
def _wind_series(seed: int, **params) -> np.ndarray:
    wf = WindField(WindParams(seed=seed, sample_target="aliased", **params), SMALL_WIND)
    return np.array([wf.velocity(0.05 * k) for k in range(120)])


def test_the_ar_fit_is_shared_by_seeds_and_the_series_are_bit_identical(memo_on, monkeypatch):
    monkeypatch.setenv(memo.ENV_SWITCH, "0")
    fresh = {s: _wind_series(s) for s in (1, 2)}
    other_speed = _wind_series(2, mean_speed=25.0)
    assert len(wind_field.AR_FITS) == 0
    monkeypatch.setenv(memo.ENV_SWITCH, "1")
    reused = {s: _wind_series(s) for s in (1, 2)}
    assert wind_field.AR_FITS.misses == 3 and wind_field.AR_FITS.hits == 3   # 3 components
    for s in (1, 2):
        assert reused[s].tobytes() == fresh[s].tobytes()
    assert not np.array_equal(reused[1], reused[2])       # the seed still draws another field
    # another mean speed is another fit (another key), and equal to its fresh value
    assert _wind_series(2, mean_speed=25.0).tobytes() == other_speed.tobytes()
    assert wind_field.AR_FITS.misses == 6


def test_a_kept_fit_cannot_be_changed_through_a_field(memo_on):
    wf = WindField(WindParams(seed=1, sample_target="aliased"), SMALL_WIND)
    with pytest.raises(ValueError, match="read-only"):
        wf.models[0].coefficients[0, 0, 0] = 1.0
    # an FMU state (deep copy) of a field continues bit-identically
    twin = copy.deepcopy(wf)
    a = np.array([wf.velocity(0.05 * k) for k in range(40)])
    b = np.array([twin.velocity(0.05 * k) for k in range(40)])
    assert a.tobytes() == b.tobytes()


# -- the catenary's static configuration, reused across cases ---------------------------------
def _run_line(model: CatenaryModel, wind_scale: float) -> np.ndarray:
    wind = np.zeros((SMALL_LINE.wind_points, 3))
    wind[:, 1] = 12.0 * wind_scale
    model.hold_inputs(None, np.array([5.0]))
    model.start_in_wind_equilibrium(wind)
    for k in range(60):
        model.step(model.params.time_step * 2, np.array([110.0 + k]), np.array([5.0 + 0.3 * k]),
                   wind * (1.0 + 0.002 * (k // 10)))
    return np.concatenate([model.dynamics.u, model.dynamics.v, model.contact_z(), model.cw_dy(),
                           model.dropper_force()])


@pytest.mark.parametrize("solver", ["fast", "nonlinear"])
def test_a_reused_static_configuration_runs_bit_identically(memo_on, monkeypatch, solver):
    params = CatenaryParams(solver=solver, element_length=1.0, time_step=0.001 if solver ==
                            "fast" else 0.0025)
    monkeypatch.setenv(memo.ENV_SWITCH, "0")
    fresh = [_run_line(CatenaryModel(params, SMALL_LINE), s) for s in (1.0, 1.5)]
    monkeypatch.setenv(memo.ENV_SWITCH, "1")
    first, reused_1 = static_model(params, SMALL_LINE)
    second, reused_2 = static_model(params, SMALL_LINE)
    assert (reused_1, reused_2) == (False, True) and first is not second
    # the first one steps (changing its state); a third, copied from the kept model, still
    # starts from the static configuration
    assert _run_line(first, 1.0).tobytes() == fresh[0].tobytes()
    assert _run_line(second, 1.5).tobytes() == fresh[1].tobytes()
    third, _ = static_model(params, SMALL_LINE)
    assert _run_line(third, 1.5).tobytes() == fresh[1].tobytes()
    other, reused = static_model(CatenaryParams(solver=solver, element_length=1.0,
                                                contact_tension=25000.0,
                                                time_step=params.time_step), SMALL_LINE)
    assert not reused and STATIC_MODELS.misses == 2 and STATIC_MODELS.hits == 2
    assert STATIC_MODELS.bytes <= STATIC_MODELS.max_bytes


# -- model descriptions read once per FMU file version ----------------------------------------
def test_model_descriptions_are_read_once_per_file_version(built_fmus, tmp_path, monkeypatch):
    from ocsim.cosim import fmu_file

    src = built_fmus("pantograph")
    path = tmp_path / "Pantograph.fmu"
    shutil.copy(src, path)
    reads = []
    real = fmu_file.read_fmu_description
    monkeypatch.setattr(fmu_file, "read_fmu_description", lambda p: reads.append(p) or real(p))
    a = fmu_file.describe_fmu(path)
    b = fmu_file.describe_fmu(path)
    assert len(reads) == 1 and a is not b and a.variables is not b.variables
    assert a.guid == b.guid and a.variables == b.variables and a.build_options == b.build_options
    b.variables.clear()                                    # a caller's change stays its own
    assert fmu_file.describe_fmu(path).variables == a.variables
    # a new file version (rebuilt: another modification time) is read again
    st = os.stat(path)
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 10 ** 9))
    fmu_file.describe_fmu(path)
    assert len(reads) == 2
