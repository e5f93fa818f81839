"""Catenary.fmu: the pythonfmu slave of the overhead contact line (thin layer over
``ocsim_catenary``).

Inputs ``wind_vx[i]``, ``wind_vy[i]``, ``wind_vz[i]`` (i = 1..N, N = 2W, W = S*P + 1; 1..W
contact wire, W+1..N messenger, ordered by X: the WindField FMU's points), ``contact_force[k]``
[N] (upward on the contact wire) and ``pantograph_x[k]`` [m], k = 1..K. Outputs
``contact_z[k]``, ``contact_vz[k]``, ``contact_y[k]``, monitors ``cw_dy[i]``, ``cw_dz[i]``,
``mw_dy[i]``, ``mw_dz[i]`` (i = 1..W), ``support_uplift[j]`` (j = 1..S+1), ``slack_droppers``
(Integer), ``dropper_length[m]`` and ``dropper_force[m]`` (m = 1..S*D, span-major).
Parameters: every field of :class:`ocsim_catenary.CatenaryParams`.

Initialisation contract (``ocsim_fmi_common``): every output is ``initial=calculated`` and
right when read in initialisation mode. The first read of an output there builds the model
(mesh, form-finding, factorisation) in its static equilibrium under gravity and, with
``wind_static_start``, under the wind on the inputs; a parameter set to another value makes
the next read (or ``exitInitializationMode``) build it again. Inputs changed in
initialisation mode are applied without a rebuild: ``pantograph_x`` moves the contact
outputs (``contact_z`` = the static wire height at ``pantograph_x``); a changed wind redoes
only the wind equilibrium from the stored gravity equilibrium. ``contact_force`` is checked
and held, and acts from the first ``doStep``: it is not part of the initial equilibrium, so
no output depends on it, in initialisation or step mode (no algebraic loop with a
pantograph).

Stepping: inputs are held over a communication step (zero-order hold); the step must be an
integer multiple of ``time_step``; outputs are those at the end of the step, the contact
outputs at the ``pantograph_x`` held over it.

Outputs are evaluated lazily, per group (contact; each monitor output on its own; droppers),
the first time a group is read after a step, so a master that reads only the contact outputs
(and, say, ``support_uplift``) each step does not pay for the other monitors. FMU state is
the model's light state (``get_state``/``set_state``), not a copy of the model object.
"""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from ocsim_fmi_common import Integer, OcsimSlave, SlaveError, describe_build
from pythonfmu.enums import Fmi2Status
from ocsim_catenary import (HELD_WIND, PARAMETER_SETS, CatenaryBuild, CatenaryModel, CatenaryParams,
                            ParameterError, ParameterSetChoice)
from ocsim_catenary import aero_tables, ranges
from ocsim_catenary.parameters import suggest
from ocsim_catenary.reuse import static_model

#: output groups, evaluated lazily
#: monitor outputs, each evaluated on its own (a recorder of the EN 50318 uplift reads only
#: ``support_uplift``, a gather; the wire monitors are interpolations to W points each)
_MONITORS = ("cw_dy", "cw_dz", "mw_dy", "mw_dz", "midspan_cw_dy", "midspan_cw_dz",
             "support_uplift")
_GROUPS = {
    "contact": ("contact_z", "contact_vz", "contact_y"),
    **{name: (name,) for name in _MONITORS},
    "dropper_force": ("dropper_force",),
    "slack_droppers": ("slack_droppers",),
    "steady_arm_compressed": ("steady_arm_compressed",),
}
#: every group: all are stale after a step
_ALL_GROUPS = frozenset(_GROUPS)


def default_dropper_x(span_length: float, droppers: int) -> tuple:
    """Default dropper positions for D droppers: the middles of D equal parts of the span
    (for D = 5 on 50 m: 5, 15, ..., 45 m, the seed default)."""
    return tuple(span_length * (d + 0.5) / droppers for d in range(droppers))


_WIND = ("wind_vx", "wind_vy", "wind_vz")


def _equal(a, b) -> bool:
    return list(a) == list(b) if isinstance(a, (list, tuple)) else a == b


class CatenarySlave(OcsimSlave):
    build_file = "catenary_build.json"
    model_name = "Catenary"
    refusal_errors = (ParameterError,)
    #: step mode: outputs are those at the end of the last step, for the inputs held over
    #: it (no direct feedthrough). Initialisation: the initial state depends on the wind
    #: (``wind_static_start``), the contact outputs also on ``pantograph_x`` of their index;
    #: nothing on ``contact_force`` (it acts from the first doStep); ``contact_vz`` is 0 (at
    #: rest) and ``dropper_length`` comes from the parameters only.
    dependencies = {
        "outputs": {
            "contact_z": (), "contact_vz": (), "contact_y": (), "cw_dy": (), "cw_dz": (),
            "mw_dy": (), "mw_dz": (), "midspan_cw_dy": (), "midspan_cw_dz": (),
            "support_uplift": (), "slack_droppers": (), "dropper_length": (),
            "dropper_force": (), "steady_arm_compressed": (),
        },
        "initial": {
            "contact_z": ("pantograph_x[k]", "wind_vx", "wind_vy", "wind_vz"),
            "contact_vz": (),
            "contact_y": ("pantograph_x[k]", "wind_vx", "wind_vy", "wind_vz"),
            "cw_dy": ("wind_vx", "wind_vy", "wind_vz"),
            "cw_dz": ("wind_vx", "wind_vy", "wind_vz"),
            "mw_dy": ("wind_vx", "wind_vy", "wind_vz"),
            "mw_dz": ("wind_vx", "wind_vy", "wind_vz"),
            "midspan_cw_dy": ("wind_vx", "wind_vy", "wind_vz"),
            "midspan_cw_dz": ("wind_vx", "wind_vy", "wind_vz"),
            "support_uplift": ("wind_vx", "wind_vy", "wind_vz"),
            "slack_droppers": ("wind_vx", "wind_vy", "wind_vz"),
            "dropper_length": (),
            "dropper_force": ("wind_vx", "wind_vy", "wind_vz"),
            "steady_arm_compressed": ("wind_vx", "wind_vy", "wind_vz"),
        },
    }

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.cat_build = b = CatenaryBuild(**self.build_counts(
            "spans", "droppers_per_span", "wind_points_per_span", "pantographs"))
        self.description = describe_build(
            "Overhead contact line: nonlinear 3D cable/dropper finite elements, form-finding, "
            "Newmark/HHT-alpha, moving contact forces, aerodynamic forces from the wind inputs "
            f"(Song et al. 2018 §2, §3.2); {b.spans} spans, {b.droppers_per_span} droppers "
            f"per span, {b.wind_points} wind points, {b.pantographs} pantograph(s)",
            self.build_options)
        self._set_plans: dict = {}          # tuple(vrs) of a set call -> buffer positions
        self._wind_set = True               # wind inputs set since the model last took them
        self._vr_groups: dict = {}          # vr of an output -> its lazy group
        self._groups_of_call: dict = {}     # tuple(vrs) of a get call -> groups it needs
        self._stale = frozenset()
        self._gravity_state = None          # initialisation: the state before any wind
        self._start_wind = None             # initialisation: wind of the current start
        self._arm_warned = False            # steady_arm_compression logged (once)
        span = CatenaryParams().span_length
        self._explicit: set = set()         # CatenaryParams fields the master has set
        self.add_parameters(
            CatenaryParams, counts={"droppers_per_span": b.droppers_per_span},
            defaults={"dropper_x": default_dropper_x(span, b.droppers_per_span)})
        self._seed_defaults = {k: copy.deepcopy(v) for k, v in self._params.items()}
        self.add_parameters(ParameterSetChoice)
        N, W, K = b.wind_points, b.wire_points, b.pantographs
        S, M = b.spans, b.droppers
        for axis in ("x", "y", "z"):
            self.add_inputs(f"wind_v{axis}", N, "m/s",
                            f"Total wind velocity {axis.upper()} at point {{i}} (1..{W} "
                            f"contact wire, {W + 1}..{N} messenger, ordered by X; all zero: "
                            f"no wind load)")
        self.add_inputs("contact_force", K, "N",
                        "Upward contact force of pantograph {i} on the contact wire (held "
                        "over a step; acts from the first doStep)")
        self.add_inputs("pantograph_x", K, "m",
                        f"Position of pantograph {{i}} along the track, in [0, S*span_length] "
                        f"(set it before exitInitializationMode: contact_z is valid there)")
        self._input_buffer()
        self._output("contact", "contact_z", K, "m",
                     "Height of the contact wire at pantograph {i}")
        self._output("contact", "contact_vz", K, "m/s",
                     "Vertical velocity of the contact wire at pantograph {i}")
        self._output("contact", "contact_y", K, "m",
                     "Lateral position of the contact wire at pantograph {i}")
        for wire, name in (("cw", "contact"), ("mw", "messenger")):
            for axis, what in (("y", "Lateral"), ("z", "Vertical")):
                self._output(f"{wire}_d{axis}", f"{wire}_d{axis}", W, "m",
                             f"{what} displacement of the {name} wire from its static "
                             f"equilibrium at point {{i}} of {W} (X = (i-1)*span_length/{b.wind_points_per_span})")
        for axis, what in (("y", "Lateral"), ("z", "Vertical")):
            self._output(f"midspan_cw_d{axis}", f"midspan_cw_d{axis}", S, "m",
                         f"{what} displacement of the contact wire from its static "
                         f"equilibrium at the middle of span {{i}} of {S} (seed eq. 16)")
        self._output("support_uplift", "support_uplift", S + 1, "m",
                     f"Vertical displacement of the contact wire at support {{i}} of {S + 1} "
                     f"(steady arm; 0 at the anchored ends)")
        self._output("slack_droppers", "slack_droppers", None, "1",
                     "Number of slack droppers (force exactly zero)", kind=Integer)
        self._output(None, "dropper_length", M, "m",
                     f"Cut (unstressed) length of dropper {{i}} from the form-finding "
                     f"(span-major: m = (span-1)*{b.droppers_per_span} + d)")
        self._output("dropper_force", "dropper_force", M, "N",
                     f"Axial force of dropper {{i}} (span-major; exactly 0 when slack)")
        self._output("steady_arm_compressed", "steady_arm_compressed", None, "1",
                     "Number of steady-arm bars in compression (registration = steady_arm; a "
                     "hinged arm cannot carry it, warning steady_arm_compression); 0 with the "
                     "spring", kind=Integer)

    # -- registration ----------------------------------------------------------------------
    def _output(self, group, name, count, unit, text, **kwargs):
        first = len(self.vars)
        self.add_outputs(name, count, unit, text, **kwargs)
        if group is not None:
            for vr in range(first, len(self.vars)):
                self._vr_groups[vr] = group

    def _input_buffer(self):
        """All Real inputs (registered last, so contiguous value references) in one array;
        ``self._inputs[name]`` become views into it, so the base class's setters still work
        and :meth:`set_real` can store a whole vector of inputs with one numpy assignment."""
        n = sum(v.size for v in self._inputs.values())
        self._in_vr0 = len(self.vars) - n
        self._in_buf = np.zeros(n)
        inputs = [v.name for vr, v in sorted(self.vars.items()) if vr >= self._in_vr0]
        expected = [label for name, values in self._inputs.items()
                    for _, label in self._labels(name, values.size)]
        if inputs != expected:
            raise SlaveError("the Real inputs must be the last variables registered, in order")
        if tuple(self._inputs)[:3] != _WIND:
            raise SlaveError("the wind inputs must come first, x, y, z (`_wind` reads them "
                             "from the buffer)")
        start = 0
        for name, values in self._inputs.items():
            view = self._in_buf[start:start + values.size]
            view[:] = values
            self._inputs[name] = view
            start += values.size

    def set_real(self, vrs, values):
        # vectorised path for calls that set inputs only (the master's per-step calls); where
        # in the input buffer a list of references goes is worked out once per distinct list
        key = tuple(vrs)
        where = self._set_plans.get(key, False)
        if where is False:
            where = self._set_plans[key] = self._set_plan(key)
        if where is None or (type(where) is tuple and self._mode == "initialization"):
            super().set_real(vrs, values)         # parameters; a few inputs in initialisation
            return
        buf = self._in_buf
        if type(where) is tuple:                  # a few inputs (the contact inputs): by item
            for i, value in zip(where, values):
                buf[i] = value
        else:
            if self._mode == "initialization" and not np.array_equal(buf[where], values):
                self._inputs_changed = True
            buf[where] = values
        if not self._wind_set:
            self._wind_set = self._touches_wind(where)

    def _touches_wind(self, where) -> bool:
        n = 3 * self.cat_build.wind_points           # the wind: the first 3N of the buffer
        if type(where) is tuple:
            return min(where) < n
        return where.start < n if isinstance(where, slice) else bool(where.min() < n)

    def _set_input(self, key, index, value):
        super()._set_input(key, index, value)
        if key in _WIND:
            self._wind_set = True

    def _set_plan(self, key: tuple):
        """Positions of the references ``key`` in the input buffer: a tuple of ints for up to
        4 of them (set by item), a slice when they are consecutive inputs in order (the wind
        of a WindField FMU), else an index array; None if any is not an input (or ``key`` is
        empty)."""
        if not key:
            return None
        idx = np.asarray(key, dtype=np.intp) - self._in_vr0
        if idx.min() < 0 or idx.max() >= self._in_buf.size:
            return None
        if idx.size <= 4:
            return tuple(idx.tolist())
        if np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
            return slice(int(idx[0]), int(idx[0]) + idx.size)
        return idx

    # -- model -----------------------------------------------------------------------------
    def _wind(self) -> np.ndarray:
        """(N, 3) copy of the wind inputs (they lie in the input buffer as x, y, z blocks)."""
        n = self.cat_build.wind_points
        return self._in_buf[:3 * n].reshape(3, n).T.copy()

    # -- param_set: fills every CatenaryParams value the master has not set ---------------
    def _set_param(self, key, value, index=None):
        super()._set_param(key, value, index)
        if key == "param_set":
            self._fill_from_set()
        else:
            self._explicit.add(key)

    def _fill_from_set(self) -> None:
        """Write the chosen set's values into every parameter not set explicitly (so reading
        a parameter back gives the value the model will use). An unknown name or a set whose
        droppers per span differ from the build fail at the build (create_model)."""
        name = self._params["param_set"]
        chosen = PARAMETER_SETS.get(name)
        if chosen is None:
            return
        for key in self._seed_defaults:
            if key in self._explicit:
                continue
            if name == "seed-2018":     # the FMU's defaults (dropper_x from the build count)
                value = copy.deepcopy(self._seed_defaults[key])
            else:
                value = getattr(chosen, key)
                if isinstance(value, tuple):
                    if len(value) != len(self._params[key]):
                        continue        # reported by create_model
                    value = list(value)
            if not _equal(self._params[key], value):
                self._params[key] = value
                self._params_changed = True

    def _check_param_set(self) -> None:
        name = ParameterSetChoice(self._params["param_set"]).param_set   # names the rule
        chosen = PARAMETER_SETS[name]
        D = self.cat_build.droppers_per_span
        if name != "seed-2018" and "dropper_x" not in self._explicit \
                and len(chosen.dropper_x) != D:
            raise ParameterError(
                f"`param_set` = {name!r} has {len(chosen.dropper_x)} droppers per span, the "
                f"build has `droppers_per_span` = {D}: build with {len(chosen.dropper_x)} or "
                f"set every `dropper_x[*]`")

    def create_model(self):
        self._check_param_set()
        self._register_own_tables()
        model, reused = static_model(self.build_params(CatenaryParams), self.cat_build)
        if reused:
            self.log("static configuration (form-finding, gravity equilibrium, factorisation) "
                     "reused from an earlier instance of this process with the same parameters "
                     "(ocsim_catenary.reuse)")
        if model.params.solver == "fast" and model.params.kernel == "compiled":
            self._log_kernel(model.dynamics.kernel_info, reused)
        self._gravity_state = model.get_state()
        self._start_wind = None
        self._start(model)
        self.set_output("dropper_length", model.dropper_length())
        return model

    def _register_own_tables(self) -> None:
        """Register the aerodynamic tables this FMU carries (its resources'
        ``ocsim_catenary/data/``; ``ocsim build --aero-table`` adds some) and refuse a
        selected table it does not carry: the package may have been imported from another
        catenary FMU's folder (FMI-NOTES 1), whose tables are not this FMU's."""
        folder = Path(self.resources or "") / "ocsim_catenary" / "data"
        if not self.resources or not folder.is_dir():
            return                      # outside an FMU: the imported package's own tables
        own = aero_tables.register_folder(folder)
        for key in ("contact_aero_table", "messenger_aero_table"):
            name = self._params[key]
            if name not in own:
                raise ParameterError(
                    f"`{key}` must be one of the tables this FMU carries, {', '.join(own)}, "
                    f"got {name!r}" + suggest(str(name), own)
                    + "; `ocsim build --aero-table FILE` builds more in")

    def _log_kernel(self, info: dict, reused: bool = False) -> None:
        """Say where the compiled kernel came from and what it cost (numba's JIT cache);
        ``reused``: it came with a reused static configuration, loaded by an earlier instance."""
        where = (f"cache folder {info['folder']}" if info["persistent"] else
                 f"temporary folder {info['folder']} (the user cache could not be written: "
                 f"compiled again at every run; set OCSIM_CACHE_DIR to a writable folder)")
        if reused:
            self.log(f"fast solver: compiled kernel (numba) ready in 0.00 s (loaded by an "
                     f"earlier instance of this process, in {info['import_s'] + info['first_call_s']:.2f} "
                     f"s then); {where}")
            return
        self.log(f"fast solver: compiled kernel (numba) ready in "
                 f"{info['import_s'] + info['first_call_s']:.2f} s (import "
                 f"{info['import_s']:.2f} s, first call {info['first_call_s']:.2f} s: compiled, "
                 f"or loaded from numba's cache); {where}")

    def apply_initial_inputs(self):
        self._start(self.model)

    def _start(self, model) -> None:
        """The initial state for the current inputs: the contact outputs at
        ``pantograph_x``; with ``wind_static_start`` the equilibrium under the wind on the
        inputs, computed again (from the gravity equilibrium) only when that wind changed."""
        x = self.inputs("pantograph_x")
        # checked by the model (it owns its input rules) and held: acts from the first doStep
        model.check_inputs(self.inputs("contact_force"), x)
        if not model.params.wind_static_start:
            model.hold_inputs(None, x)
            return
        wind = self._wind()
        if self._start_wind is None or not np.array_equal(wind, self._start_wind):
            model.set_state(self._gravity_state)
            model.hold_inputs(None, x)
            model.start_in_wind_equilibrium(wind)
            self._start_wind = wind
        else:
            model.hold_inputs(None, x)

    def exit_initialization_mode(self):
        ok = super().exit_initialization_mode()
        self._gravity_state = self._start_wind = None    # only needed in initialisation
        if ok and self.model is not None and self.model.structure.anchor_node.size:
            self._warn_arm_compression(self._time)        # the wind start's state
            mesh = ranges.steady_arm_mesh_warning(self.model.params)
            if mesh:
                self.log(mesh, Fmi2Status.warning)
        return ok

    def step_model(self, current_time, step_size):
        # the model owns the step rule (ocsim_catenary.substeps) and the input rules. With
        # `wind_enabled` false the model applies no wind at all (the wind is then only checked):
        # a wind it has checked and that was not set again since is not passed again, and with
        # it on, such a wind is the model's HELD_WIND (neither copied, checked nor
        # interpolated again)
        model, inputs = self.model, self._inputs
        if self._wind_set:
            wind = self._wind()
        elif model.params.wind_enabled:     # not set since the model's last step: that wind
            wind = HELD_WIND if model.holds_wind() else self._wind()
        else:
            wind = None
        model.step(step_size, inputs["contact_force"], inputs["pantograph_x"], wind)
        self._wind_set = False
        if model.structure.anchor_node.size and not self._arm_warned:
            self._warn_arm_compression(current_time + step_size)

    def _warn_arm_compression(self, t: float) -> None:
        """The named warning ``steady_arm_compression``, once per instance: the initial state
        or the first step that ends with a steady-arm bar in compression (a real hinged arm
        cannot carry it)."""
        force = self.model.steady_arm_force()
        bad = np.flatnonzero(force < 0.0)
        if bad.size:
            self._arm_warned = True
            j = int(bad[np.argmin(force[bad])])
            self.log(f"steady_arm_compression: at t = {t:.6g} s {bad.size} steady arm(s) in "
                     f"compression, the most at support {j + 2} ({force[j]:.1f} N): the wind's "
                     f"lateral reaction exceeds the arm's zig-zag pull; a real hinged steady "
                     f"arm cannot carry compression (the model goes on with the bar; output "
                     f"`steady_arm_compressed`)", Fmi2Status.warning)

    def update_outputs(self):
        self._stale = _ALL_GROUPS

    def _refresh(self, groups) -> None:
        """Evaluate the output groups ``groups``. The model's getters return new arrays of the
        outputs' shapes: they become the output arrays (the gets look them up by name), no
        copy; the contact outputs (K values each) are written into theirs item by item."""
        m, out = self.model, self._outputs
        for group in groups:
            if group == "contact":
                m.contact_outputs(out=(out["contact_z"], out["contact_vz"], out["contact_y"]))
            elif group == "slack_droppers":         # the compiled step's count, if it has it
                out["slack_droppers"][0] = m.slack_droppers()
            elif group == "steady_arm_compressed":
                out["steady_arm_compressed"][0] = m.steady_arm_compressed()
            else:                                   # a monitor, the uplift, the dropper forces
                out[group] = getattr(m, group)()
        self._stale = self._stale - frozenset(groups)

    def before_get(self, vrs):
        """Evaluate the stale output groups that the get call ``vrs`` (a tuple) reads (the
        groups of a call are looked up once per distinct list of value references)."""
        if not self._stale or self.model is None:
            return
        groups = self._groups_of_call.get(vrs)
        if groups is None:
            groups = frozenset(self._vr_groups[vr] for vr in vrs if vr in self._vr_groups)
            self._groups_of_call[vrs] = groups
        need = groups & self._stale
        if need:
            self._refresh(need)

    # -- FMU state: the model's light state (bit-identical), not a copy of the model -------
    def _get_fmu_state(self):
        if self.model is not None and self._stale:
            self._refresh(self._stale)
        return {
            "_params": copy.deepcopy(self._params),
            "_inputs": {k: v.copy() for k, v in self._inputs.items()},
            "_outputs": {k: v.copy() for k, v in self._outputs.items()},
            "_failed": self._failed,
            "_time": self._time,
            "model": None if self.model is None else self.model.get_state(),
        }

    def _set_fmu_state(self, state):
        self._params = copy.deepcopy(state["_params"])
        for k, v in state["_inputs"].items():
            self._inputs[k][:] = v          # views into the input buffer stay views
        self._outputs = {k: v.copy() for k, v in state["_outputs"].items()}
        self._failed = state["_failed"]
        self._time = state["_time"]
        self._stale = frozenset()
        self._wind_set = True
        if state["model"] is None:
            self.model = None
            return
        params = self.build_params(CatenaryParams)
        if self.model is None or self.model.params != params:
            # a state from an instance with other parameters (or before this one was
            # initialised): build the model once for those parameters
            self.model = static_model(params, self.cat_build)[0]
        self.model.set_state(state["model"])
