"""The FMI initialisation contract of the three FMUs (FMI-NOTES.md point 2, issue 9): outputs
are ``initial=calculated`` and right when read in initialisation mode; a changed parameter
rebuilds, a changed input is applied; the ``<ModelStructure>`` dependencies are those each
slave declares; and a libcosim/ecos-style master (read outputs in initialisation mode, copy
them to the connected inputs, leave initialisation for all FMUs at once, Jacobi steps)
couples the catenary and the pantograph in contact.

Symbol glossary
---------------
H   [m]   contact_wire_height: the design height at every dropper (presag 0, the default)
L   [m]   span_length (50 m); droppers at 5, 15, …, 45 m of each span (default dropper_x)
x0  [m]   pantograph start position; v [m/s] its speed; t0 [s] the start time
F_s [N]   static + aerodynamic force of the pantograph (en50318-2002: 120 N)
k_c [N/m] contact stiffness (default 50 kN/m)
"""
import numpy as np
import pytest
from fmpy import read_model_description

from ocsim.line.build import FMU_SOURCES, slave_declarations

H = 5.3
X_DROPPER = 55.0          # first dropper of span 2: the wire is at H exactly (form-finding)
X_OTHER = 75.0            # third dropper of span 2: at H too
F_S_EN50318 = 120.0
K_C = 50_000.0
#: [m] the form-finding holds the dropper points at H to its fixed-point tolerance (1e-13 m)
#: plus the static solve of the FE model (Newton tolerance 1e-9 m)
HEIGHT_TOL = 1e-9


def _enter(inst, start_time=0.0, **values):
    inst.slave.setupExperiment(startTime=start_time)
    inst.set(**values)
    inst.slave.enterInitializationMode()


def _bool(inst, name):
    return bool(inst.slave.getBoolean([inst.vr[name]])[0])


# -- every output calculated ---------------------------------------------------------------
@pytest.mark.parametrize("kind", list(FMU_SOURCES))
def test_every_output_is_calculated_and_an_initial_unknown(built_fmus, kind):
    md = read_model_description(str(built_fmus(kind)))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert outputs
    assert {v.initial for v in outputs} == {"calculated"}
    assert all(v.start is None for v in outputs)
    assert [u.variable.name for u in md.initialUnknowns] == [v.name for v in outputs]


# -- catenary ------------------------------------------------------------------------------
def test_catenary_contact_z_read_in_initialisation_is_the_static_wire_height(built_fmus,
                                                                              fmu_instance):
    inst = fmu_instance(built_fmus("catenary"))
    _enter(inst, **{"pantograph_x[1]": X_DROPPER})
    z, vz = inst.get(["contact_z[1]", "contact_vz[1]"])
    assert z == pytest.approx(H, abs=HEIGHT_TOL) and vz == 0.0
    # a changed input moves the contact point without a rebuild (between two droppers the
    # wire sags below H; at the next dropper it is at H again)
    inst.set(**{"pantograph_x[1]": 60.0})
    assert inst.get(["contact_z[1]"])[0] < H - 1e-4
    inst.set(**{"pantograph_x[1]": X_OTHER})
    assert inst.get(["contact_z[1]"])[0] == pytest.approx(H, abs=HEIGHT_TOL)
    # contact_force is held for the first step: no output depends on it
    before = inst.get(["contact_z[1]", "cw_dz[3]"])
    inst.set(**{"contact_force[1]": 150.0})
    assert inst.get(["contact_z[1]", "cw_dz[3]"]) == before
    read = inst.get(["contact_z[1]"])
    inst.slave.exitInitializationMode()
    assert inst.errors() == []
    assert inst.get(["contact_z[1]"]) == read       # exit keeps the state read


def test_catenary_parameter_changed_between_two_reads_rebuilds(built_fmus, fmu_instance):
    inst = fmu_instance(built_fmus("catenary"))
    _enter(inst, **{"pantograph_x[1]": X_DROPPER})
    assert inst.get(["contact_z[1]"])[0] == pytest.approx(H, abs=HEIGHT_TOL)
    inst.set(contact_wire_height=5.5)
    assert inst.get(["contact_z[1]"])[0] == pytest.approx(5.5, abs=HEIGHT_TOL)
    lengths = inst.get(["dropper_length[1]"])
    inst.set(encumbrance=1.8)                      # 0.2 m more system height
    assert inst.get(["dropper_length[1]"])[0] > lengths[0] + 0.1
    inst.slave.exitInitializationMode()
    assert inst.errors() == []


def test_catenary_read_equals_the_exit_only_path_bit_for_bit(built_fmus, fmu_instance):
    path = built_fmus("catenary")
    names = ["contact_z[1]", "contact_y[1]", "cw_dy[4]", "mw_dz[4]", "dropper_force[2]"]
    wind = {f"wind_vy[{i}]": 15.0 + 0.1 * i for i in range(1, 23)}
    read = fmu_instance(path, "read")
    _enter(read, **{"pantograph_x[1]": 30.0})
    read.get(names)                                # built here, without wind
    read.set(**wind, **{"pantograph_x[1]": 32.0})  # wind equilibrium redone, then moved
    first = read.get(names)
    read.slave.exitInitializationMode()
    exit_only = fmu_instance(path, "exit")
    _enter(exit_only, **wind, **{"pantograph_x[1]": 32.0})
    exit_only.slave.exitInitializationMode()
    assert read.errors() == exit_only.errors() == []
    assert first == read.get(names) == exit_only.get(names)
    assert abs(first[2]) > 1e-3                    # the wind did displace the wire laterally


def test_catenary_bad_parameter_read_logs_and_exit_fails_unless_corrected(built_fmus,
                                                                         fmu_instance):
    inst = fmu_instance(built_fmus("catenary"))
    _enter(inst, contact_tension=-1.0)
    assert np.isnan(inst.get(["contact_z[1]"])[0])
    assert any("output read in initialisation mode" in m and
               "`contact_tension` must be positive" in m for m in inst.errors())
    inst.set(contact_tension=20000.0)              # corrected before exit: builds
    assert np.isfinite(inst.get(["contact_z[1]"])[0])
    n_errors = len(inst.errors())
    inst.slave.exitInitializationMode()
    assert len(inst.errors()) == n_errors
    failed = fmu_instance(built_fmus("catenary"), "failed")
    _enter(failed, contact_tension=-1.0)
    failed.get(["contact_z[1]"])
    failed.slave.exitInitializationMode()
    assert any("initialisation (exit_initialization_mode) failed" in m and
               "`contact_tension` must be positive" in m for m in failed.errors())


# -- pantograph ----------------------------------------------------------------------------
def test_pantograph_outputs_read_in_initialisation_are_static_contact(built_fmus,
                                                                     fmu_instance):
    inst = fmu_instance(built_fmus("pantograph"))
    x0, v, t0 = 12.5, 50.0, 2.0
    _enter(inst, start_time=t0, model="en50318-2002", x0=x0, speed=v, wire_z=H)
    f, x, head_z, head_vz = inst.get(["contact_force", "x", "head_z", "head_vz"])
    # x0 is the position at the start of the run (README: x = x0 + v·(t − t_start))
    assert x == x0
    assert f == pytest.approx(F_S_EN50318, rel=1e-12)      # rounding of wire_z + F_s/k_c
    assert head_z == pytest.approx(H + F_S_EN50318 / K_C, abs=1e-12) and head_vz == 0.0
    assert _bool(inst, "in_contact")
    # the wire on the input moves: the head follows, the force stays F_s (static contact)
    inst.set(wire_z=5.0)
    f2, head_z2 = inst.get(["contact_force", "head_z"])
    assert f2 == pytest.approx(F_S_EN50318, rel=1e-12)
    assert head_z2 == pytest.approx(5.0 + F_S_EN50318 / K_C, abs=1e-12)
    # a changed parameter rebuilds: another static force, another start position
    inst.set(static_force=90.0, x0=40.0)
    f3, x3 = inst.get(["contact_force", "x"])
    assert f3 == pytest.approx(90.0, rel=1e-12) and x3 == 40.0
    inst.slave.exitInitializationMode()
    assert inst.errors() == []
    assert inst.get(["contact_force", "x"]) == [f3, x3]


def test_pantograph_contact_force_feeds_through_the_wire_inputs(built_fmus, fmu_instance):
    inst = fmu_instance(built_fmus("pantograph"))
    _enter(inst, model="en50318-2002", wire_z=H)
    inst.slave.exitInitializationMode()
    inst.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    f, head_z = inst.get(["contact_force", "head_z"])
    inst.set(wire_z=H + 1e-3)                      # the wire 1 mm higher: less penetration
    f_up, head_z_up = inst.get(["contact_force", "head_z"])
    assert head_z_up == head_z                     # the state does not move
    assert f_up == pytest.approx(f - K_C * 1e-3, rel=1e-9)
    inst.set(wire_z=head_z + 0.01)                 # the wire above the head: no contact
    assert inst.get(["contact_force"])[0] == 0.0 and not _bool(inst, "in_contact")


# -- wind ----------------------------------------------------------------------------------
def test_wind_read_in_initialisation_equals_the_exit_only_path(built_fmus, fmu_instance):
    path = built_fmus("wind")
    names = ["wind_vx[1]", "wind_vy[7]", "wind_vz[12]"]
    read = fmu_instance(path, "read")
    _enter(read, mean_speed=15.0, seed=3)
    first = read.get(names)
    read.set(mean_speed=25.0)                      # rebuilt: about 25/15 times the mean wind
    second = read.get(names)
    assert second[1] / first[1] == pytest.approx(25.0 / 15.0, rel=0.3)
    read.slave.exitInitializationMode()
    exit_only = fmu_instance(path, "exit")
    _enter(exit_only, mean_speed=25.0, seed=3)
    exit_only.slave.exitInitializationMode()
    assert read.get(names) == exit_only.get(names) == second


# -- model structure -----------------------------------------------------------------------
def _dependencies(md, table):
    unknowns = md.outputs if table == "outputs" else md.initialUnknowns
    return {u.variable.name: {d.name for d in (u.dependencies or [])} for u in unknowns}


@pytest.mark.parametrize("kind", list(FMU_SOURCES))
def test_model_structure_dependencies_are_the_declared_ones(built_fmus, kind):
    md = read_model_description(str(built_fmus(kind)))
    declared = slave_declarations(FMU_SOURCES[kind].folder / FMU_SOURCES[kind].script)
    inputs = {v.name: v for v in md.modelVariables if v.causality == "input"}
    params = {v.name for v in md.modelVariables if v.causality == "parameter"}
    for table in ("outputs", "initial"):
        got = _dependencies(md, table)
        for name, deps in got.items():
            base, _, index = name.partition("[")
            want = set()
            for token in declared["dependencies"][table][base]:
                if token.endswith("[k]"):
                    want.add(f"{token[:-3]}[{index}")
                else:
                    want |= {n for n in inputs if n.partition("[")[0] == token}
            if table == "initial":
                want |= params
            assert deps == want, (table, name)


def test_declared_dependencies_give_no_algebraic_loop(built_fmus):
    cat = _dependencies(read_model_description(str(built_fmus("catenary"))), "outputs")
    pan = _dependencies(read_model_description(str(built_fmus("pantograph"))), "outputs")
    wind = _dependencies(read_model_description(str(built_fmus("wind"))), "outputs")
    assert cat["contact_z[1]"] == cat["contact_vz[1]"] == set()     # no direct feedthrough
    assert pan["contact_force"] == {"wire_z", "wire_vz"}
    assert pan["x"] == set()
    assert all(deps == set() for deps in wind.values())
    init = _dependencies(read_model_description(str(built_fmus("catenary"))), "initial")
    assert "pantograph_x[1]" in init["contact_z[1]"]
    assert "contact_force[1]" not in init["contact_z[1]"]


# -- a libcosim/ecos-style master ------------------------------------------------------------
V, X0, H_STEP, N_STEPS = 20.0, 30.0, 1e-3, 200


def _pair(fmu_instance, built_fmus, tag):
    cat = fmu_instance(built_fmus("catenary"), f"catenary_{tag}")
    pan = fmu_instance(built_fmus("pantograph"), f"pantograph_{tag}")
    _enter(cat)
    _enter(pan, model="en50318-2002", x0=X0, speed=V)
    connections = [(pan, "x", cat, "pantograph_x[1]"),
                   (pan, "contact_force", cat, "contact_force[1]"),
                   (cat, "contact_z[1]", pan, "wire_z"), (cat, "contact_vz[1]", pan, "wire_vz")]

    def exchange():
        values = [src.get([out])[0] for src, out, _, _ in connections]
        for (_, _, dst, inp), value in zip(connections, values):
            dst.set(**{inp: value})

    return cat, pan, exchange


def _jacobi(cat, pan, exchange):
    forces, contact = [], []
    for k in range(N_STEPS):
        exchange()
        for inst in (cat, pan):
            inst.slave.doStep(currentCommunicationPoint=k * H_STEP, communicationStepSize=H_STEP)
        forces.append(pan.get(["contact_force"])[0])
        contact.append(_bool(pan, "in_contact"))
    assert cat.errors() == [] and pan.errors() == []
    return np.array(forces), np.array(contact)


def test_master_that_leaves_initialisation_for_all_at_once_starts_in_contact(built_fmus,
                                                                            fmu_instance):
    """libcosim/ecos style: both FMUs in initialisation mode, outputs read and copied to the
    connected inputs in a few propagation sweeps, both leave initialisation together, then
    Jacobi steps. With outputs that were their start values (the old contract) the pantograph
    met a wire at 0 m: no contact at all. The run must be the one of ocsim's own sequence
    (no read before the catenary has left initialisation, then the pantograph), bit for bit."""
    cat, pan, exchange = _pair(fmu_instance, built_fmus, "all_at_once")
    for _ in range(3):
        exchange()
    for inst in (cat, pan):
        inst.slave.exitInitializationMode()
    assert cat.get(["contact_z[1]"])[0] == pytest.approx(H, abs=0.1)   # a wire, not 0 m
    forces, contact = _jacobi(cat, pan, exchange)

    cat2, pan2, exchange2 = _pair(fmu_instance, built_fmus, "one_by_one")
    cat2.set(**{"pantograph_x[1]": X0})
    cat2.slave.exitInitializationMode()
    pan2.set(wire_z=cat2.get(["contact_z[1]"])[0], wire_vz=cat2.get(["contact_vz[1]"])[0])
    pan2.slave.exitInitializationMode()
    forces2, _ = _jacobi(cat2, pan2, exchange2)
    np.testing.assert_array_equal(forces, forces2)

    assert forces[0] == pytest.approx(F_S_EN50318, rel=1e-9)   # starts in static contact
    # the contact load acts on the wire from the first step, so the wire rebounds and the
    # head may lift briefly: in contact in at least 95 % of the steps, and the mean force
    # over the 0.2 s within half of F_s (no contact, the old failure, gives 0 N throughout)
    assert contact.mean() >= 0.95
    assert forces.mean() == pytest.approx(F_S_EN50318, rel=0.5)
