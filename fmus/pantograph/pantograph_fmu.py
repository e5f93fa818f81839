"""Pantograph.fmu: the pythonfmu slave of one pantograph (thin layer over ``ocsim_pantograph``).

Inputs ``wire_z`` [m], ``wire_vz`` [m/s] (height and vertical velocity of the contact wire at
the pantograph); outputs ``contact_force`` [N] (>= 0), ``x`` [m], ``head_z`` [m], ``head_vz``
[m/s], ``in_contact`` (Boolean). Parameters are the fields of
:class:`ocsim_pantograph.PantographParams`; the tuple fields become ``mass[1..3]``,
``stiffness[1..3]``, ``damping[1..3]`` (index 1 = head).

Sentinel: FMI parameters cannot be "unset", so every parameter whose model value may be
``None`` ("use the preset's value") has the start value NaN, and the slave maps NaN to
``None`` for exactly those parameters. A NaN anywhere else is an error of the model.

Initialisation contract (``ocsim_fmi_common``): every output is ``initial=calculated`` and
right when read in initialisation mode: the first read builds the model from the parameters
set so far and puts it in static contact against the wire on the inputs (contact force =
static + aerodynamic force, head at ``wire_z`` + F_s/k_c, ``x`` = ``x0``); a parameter set
to another value rebuilds it; a changed ``wire_z``/``wire_vz`` only puts the built model in
static contact again (cheap). ``exitInitializationMode`` does the same if nothing was read,
so a run starts without a transient whichever master drives it.

Direct feedthrough: ``contact_force`` and ``in_contact`` are the penalty force of the current
state against the wire on the inputs, so setting ``wire_z``/``wire_vz`` after a step changes
them (declared in ``<ModelStructure>``); right after a step they are those of the step's end.
"""
from __future__ import annotations

import dataclasses
import functools
import math

from ocsim_fmi_common import (Boolean, Fmi2Causality, Fmi2Status, OcsimSlave, SlaveError,
                              describe_build)
from ocsim_pantograph import PRESETS, Pantograph, PantographParams, ParameterError

#: parameters whose FMI start value NaN means "use the preset's value" (model value None)
SENTINEL_FIELDS = ("static_force", "aero_c0", "aero_c1", "aero_c2",
                   "mass", "stiffness", "damping")
SENTINEL_TEXT = "NaN (the start value): the preset's value"

#: role of each entry of the tuple fields (index 1 = head, counting down to the frame)
_ENTRY_ROLE = {
    "mass": ("Mass 1: the head (collector strips)",
             "Mass 2: the pan head (3-mass models) or the frame (2-mass en50318-2002)",
             "Mass 3: the frame (3-mass models; dsa380-multibody: the frame's equivalent mass "
             "at the apex; unused by the 2-mass en50318-2002, leave NaN)"),
    "stiffness": ("Spring 1: head to mass 2",
                  "Spring 2: mass 2 to mass 3 (3-mass) or frame to roof (2-mass)",
                  "Spring 3: frame to roof (3-mass; dsa380-multibody: frame equivalent at the "
                  "apex; unused by the 2-mass en50318-2002, leave NaN)"),
    "damping": ("Damper 1, parallel to spring 1",
                "Damper 2, parallel to spring 2",
                "Damper 3, parallel to spring 3 (unused by the 2-mass en50318-2002, leave NaN)"),
}



def _is_nan(value) -> bool:
    return isinstance(value, float) and math.isnan(value)


@functools.lru_cache(maxsize=None)
def fmi_parameter_class():
    """The FMI view of :class:`PantographParams`: the same fields and metadata, with NaN
    (type float) as the default of the sentinel fields instead of ``None``. (The shared
    ``add_parameters`` takes the FMI type from a field's type or default, and ``None`` /
    ``Optional[float]`` has none.)"""
    specs = []
    for f in dataclasses.fields(PantographParams):
        if f.name in SENTINEL_FIELDS:
            default = (math.nan,) * 3 if f.name in _ENTRY_ROLE else math.nan
            specs.append((f.name, "float", dataclasses.field(default=default,
                                                             metadata=f.metadata)))
        else:
            specs.append((f.name, f.type, dataclasses.field(default=f.default,
                                                            metadata=f.metadata)))
    return dataclasses.make_dataclass("PantographFmiParams", specs, frozen=True)


def fmi_descriptions() -> dict:
    """[str] FMI description of every parameter, by FMI variable name: ``[unit] text``, from
    the dataclass metadata, with the FMI sentinel (NaN) instead of the model's ``None``."""
    out = {}
    for f in dataclasses.fields(PantographParams):
        unit = f.metadata["unit"] or "1"
        text = f.metadata["description"]
        if f.name in _ENTRY_ROLE:
            for i, role in enumerate(_ENTRY_ROLE[f.name], start=1):
                out[f"{f.name}[{i}]"] = f"[{unit}] {role}; {SENTINEL_TEXT}"
        elif f.name in SENTINEL_FIELDS:
            out[f.name] = f"[{unit}] {text.replace('None: preset value', SENTINEL_TEXT)}"
        else:
            out[f.name] = f"[{unit}] {text}"
    return out


class PantographSlave(OcsimSlave):
    build_file = "pantograph_build.json"
    model_name = "Pantograph"
    refusal_errors = (ParameterError,)
    state_attributes = OcsimSlave.state_attributes + ("_wire_changed",)
    #: the contact force is a function of the wire on the inputs (direct feedthrough);
    #: position and head follow the state only. In initialisation (static contact) the head
    #: sits at wire_z + F_s/k_c.
    dependencies = {
        "outputs": {"contact_force": ("wire_z", "wire_vz"), "in_contact": ("wire_z", "wire_vz"),
                    "x": (), "head_z": (), "head_vz": ()},
        "initial": {"contact_force": ("wire_z", "wire_vz"), "in_contact": ("wire_z", "wire_vz"),
                    "x": (), "head_z": ("wire_z",), "head_vz": ()},
    }

    def __init__(self, **kwargs):
        self._fmi_descriptions = fmi_descriptions()
        super().__init__(**kwargs)
        self.description = describe_build(
            "Pantograph: lumped 2-/3-mass presets (" + ", ".join(sorted(PRESETS)) + ") and a "
            "DSA-type multibody frame, penalty contact, static plus aerodynamic uplift, "
            "fixed-step RK4 with sub-stepping (Song et al. 2018 §6)", self.build_options)
        self._inputs_set: set = set()
        self._set_names: dict = {}          # tuple(vrs) of a set call -> input names
        self._wire_changed = False          # step mode: wire inputs set since the outputs
        self.add_parameters(fmi_parameter_class())
        self.add_inputs("wire_z", None, "m",
                        "Height of the contact wire at the pantograph (set it before "
                        "exitInitializationMode: the run starts in static contact with it)")
        self.add_inputs("wire_vz", None, "m/s",
                        "Vertical velocity of the contact wire at the pantograph")
        self.add_outputs("contact_force", None, "N",
                         "Contact force on the contact wire (upward, >= 0)")
        self.add_outputs("x", None, "m", "Position along the track, x0 + speed*t")
        self.add_outputs("head_z", None, "m", "Height of the head (collector strips)")
        self.add_outputs("head_vz", None, "m/s", "Vertical velocity of the head")
        self.add_outputs("in_contact", None, "1", "Head touches the wire (contact_force > 0)",
                         kind=Boolean)

    # -- registration: FMI descriptions (NaN sentinel) instead of the model's --------------
    #    (the shared base writes a NaN start in the XML spelling "NaN")
    def _register(self, kind, name, causality, description, getter, setter=None):
        description = self._fmi_descriptions.get(name, description)
        return super()._register(kind, name, causality, description, getter, setter)

    def _set_input(self, key, index, value):
        super()._set_input(key, index, value)
        self._inputs_set.add(key)
        self._wire_changed = True

    def set_real(self, vrs, values):
        # step mode: the master's set of the wire inputs, by item (the names of a list of
        # references are worked out once); what _set_input does, without a call per value
        if self._mode != "step":
            return super().set_real(vrs, values)
        key = tuple(vrs)
        names = self._set_names.get(key, False)
        if names is False:
            names = self._set_names[key] = self._input_names(key)
        if names is None:
            return super().set_real(vrs, values)
        inputs = self._inputs
        for name, value in zip(names, values):
            inputs[name][0] = value
        self._inputs_set.update(names)
        self._wire_changed = True

    def _input_names(self, key: tuple):
        """The names of the (scalar) inputs ``key``, or None if any is not an input."""
        names = []
        for vr in key:
            var = self.vars.get(vr)
            if var is None or var.causality != Fmi2Causality.input or var.name not in self._inputs:
                return None
            names.append(var.name)
        return tuple(names) or None

    def before_get(self, vrs):
        if self._wire_changed and self._mode == "step" and self.model is not None \
                and self._failed is None:
            self._wire_changed = False
            try:
                force = self.model.force_against(float(self._inputs["wire_z"][0]),
                                                 float(self._inputs["wire_vz"][0]))
            except Exception as exc:   # a get cannot fail in pythonfmu: log, NaN
                self.log(f"contact force against the wire on the inputs failed at t = "
                         f"{self._time:.9g} s: {type(exc).__name__}: {exc}", Fmi2Status.error)
                force = math.nan
            self.set_output("contact_force", force)
            self.set_output("in_contact", force > 0.0)

    # -- model ---------------------------------------------------------------------------
    def pantograph_params(self) -> PantographParams:
        """The model's parameters from the FMI values, NaN -> None for the sentinel fields."""
        values = {}
        for f in dataclasses.fields(PantographParams):
            v = self._params[f.name]
            if isinstance(v, list):
                v = tuple(None if _is_nan(e) else e for e in v)
            elif f.name in SENTINEL_FIELDS and _is_nan(v):
                v = None
            values[f.name] = v
        return PantographParams(**values)

    def create_model(self):
        model = Pantograph(self.pantograph_params())
        self._static_contact(model)
        return model

    def apply_initial_inputs(self):
        self._static_contact(self.model)      # no rebuild: the model only resets its state

    def _static_contact(self, model) -> None:
        model.initialize(float(self.inputs("wire_z")[0]), float(self.inputs("wire_vz")[0]))

    def exit_initialization_mode(self):
        if "wire_z" not in self._inputs_set:
            self.log(f"input `wire_z` was not set before exitInitializationMode: the "
                     f"pantograph starts in static contact with the wire at its start value "
                     f"{float(self._inputs['wire_z'][0])!r} m", Fmi2Status.warning)
        return super().exit_initialization_mode()

    def step_model(self, current_time, step_size):
        inputs = self._inputs
        self.model.step(step_size, inputs["wire_z"].item(0), inputs["wire_vz"].item(0))

    def update_outputs(self):
        self._wire_changed = False
        m, out = self.model, self._outputs      # scalar outputs: one item each
        out["contact_force"][0] = m.contact_force
        out["x"][0] = m.x
        out["head_z"][0] = m.head_z
        out["head_vz"][0] = m.head_vz
        out["in_contact"][0] = m.in_contact
