"""The OpenFOAM side: finding the installation, writing a case from plain templates, running it.

Plain templates, not foamlib: the case is a dozen short, fixed dictionaries whose every entry
is set here, Debian's v1912 is the one target (foamlib follows later OpenFOAM versions and
would be another dependency to pin), and a case folder written this way is an ordinary
OpenFOAM case a user can read, edit and re-run by hand (``./Allrun`` in it).

Non-dimensional: D = 1, |U∞| = 1 along +x, ν = 1/Re, kinematic pressure; time in convective
units D/U. ``pimpleFoam`` (transient, PIMPLE), laminar or k-ω SST (URANS), an adjustable time
step at ``max_courant``; the ``forceCoeffs`` function object on the ``wall`` patch (drag along
x, lift along y, moment about +z through the section's centroid: CofR 0, Aref = span × 1,
lRef = 1), ``wallShearStress`` for the first-cell y⁺. A start-up ``spin`` (laminar validation):
the wall rotates at tangential speed ``spin`` U∞ until ``spin_time`` and then stops
(``rotatingWallVelocity`` with a time table for ω), which starts the shedding within a few
periods instead of waiting for round-off to break the symmetry.

Traps of Debian's v1912 this module handles: the binaries need ``WM_PROJECT_DIR`` =
``/usr/share/openfoam`` (else "Could not find mandatory etc entry 'controlDict'"; sourcing its
bashrc is not needed and fails); ``forceCoeffs`` writes a new time folder per restart (read
them all: :mod:`.coeffs`).
"""
from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
from dataclasses import asdict, dataclass
from pathlib import Path

__all__ = ["FoamMissing", "FlowSpec", "foam_env", "foam_version", "write_case", "run_solver",
           "INSTALL_HINT", "latest_time", "pimple_dict", "fv_schemes", "fv_solution", "solver_cpu_from_log",
           "LATER_FIELDS", "write_control_dict"]

#: what to install when OpenFOAM or gmsh is missing (the message of `ocsim aero`)
INSTALL_HINT = ("`ocsim aero` needs OpenFOAM (Debian/Ubuntu: `apt-get install openfoam`, "
                "v1912; its solvers on PATH) and gmsh's Python API (`pip install gmsh`, or "
                "`pip install ocsim[aero]`)")
FOAM_DIRS = ("/usr/share/openfoam", "/usr/lib/openfoam/openfoam", "/opt/openfoam")
SOLVER = "pimpleFoam"


class FoamMissing(RuntimeError):
    """OpenFOAM or gmsh is not installed: the message says what to install."""


#: variables the solver's environment goes without: Dask's nanny starts its workers (and so
#: the cases of ``ocsim aero --workers N``) with MALLOC_TRIM_THRESHOLD_ = 65536, under which
#: pimpleFoam gives its freed memory back to the kernel at every step: 1.80× the wall time and
#: 21× the system time on a coarse AC-120 case (docs/journal/2026-12-25-worker-malloc-trim.md)
DROPPED_ENV = ("MALLOC_TRIM_THRESHOLD_",)


def foam_env() -> dict:
    """The environment the OpenFOAM binaries need (``WM_PROJECT_DIR`` set when it is not;
    without :data:`DROPPED_ENV`); :class:`FoamMissing` when ``pimpleFoam`` is not on PATH."""
    env = {k: v for k, v in os.environ.items() if k not in DROPPED_ENV}
    if shutil.which(SOLVER, path=env.get("PATH")) is None:
        raise FoamMissing(f"{SOLVER} is not on PATH. {INSTALL_HINT}")
    if not env.get("WM_PROJECT_DIR"):
        for d in FOAM_DIRS:
            if (Path(d) / "etc" / "controlDict").is_file():
                env["WM_PROJECT_DIR"] = d
                break
        else:
            raise FoamMissing("OpenFOAM's etc/controlDict was not found in "
                              f"{', '.join(FOAM_DIRS)}; set WM_PROJECT_DIR. {INSTALL_HINT}")
    return env


def require_tools() -> dict:
    """:func:`foam_env` after checking that gmsh imports (:class:`FoamMissing` otherwise)."""
    try:
        import gmsh  # noqa: F401
    except ImportError:
        raise FoamMissing(f"the Python package gmsh is not installed. {INSTALL_HINT}") from None
    return foam_env()


def foam_version(env: dict | None = None) -> str:
    """The OpenFOAM version the installation reports (e.g. ``v1912``), or ``unknown``."""
    env = env or foam_env()
    try:
        out = subprocess.run(["foamVersion"], capture_output=True, text=True, env=env,
                             timeout=30).stdout
        if out.strip():
            return out.strip().split()[-1]
    except (OSError, subprocess.TimeoutExpired):
        pass
    ctl = Path(env["WM_PROJECT_DIR"]) / "etc" / "controlDict"
    m = re.search(r"Version:\s*(\S+)", ctl.read_text(errors="replace")[:2000])
    return m.group(1) if m else "unknown"


@dataclass(frozen=True)
class FlowSpec:
    """The flow of one case (non-dimensional; the module docstring).

    reynolds     : Re = U D / ν [1]
    turbulence   : "laminar", "kOmegaSST", or "kOmegaSSTLM" (k-ω SST with Langtry and
                   Menter's γ-Re_θt transition model; its inflow Re_θt from the intensity by
                   :func:`transition_onset_re_theta`)
    intensity    : inflow turbulence intensity [1] (k = 1.5 (I U)²)
    viscosity_ratio : inflow ν_t/ν [1] (ω = k / (ν · ratio))
    end_time     : [D/U] simulated time
    max_courant  : [1] the adjustable time step's Courant limit
    max_dt       : [D/U] the time step's upper bound
    write_interval : [D/U] fields written (the restart points) every this much
    spin, spin_time : start-up wall rotation: tangential speed [U] and its duration [D/U]
    outer_correctors : [1] PIMPLE outer iterations per time step (1: the plain PISO-like
                   step; > 1: the cost cut of a longer step, :func:`pimple_dict`)
    """

    reynolds: float
    turbulence: str = "kOmegaSST"
    intensity: float = 0.01
    viscosity_ratio: float = 10.0
    end_time: float = 80.0
    max_courant: float = 0.9
    max_dt: float = 0.05
    write_interval: float = 5.0
    spin: float = 0.0
    spin_time: float = 0.0
    outer_correctors: int = 1

    def as_dict(self) -> dict:
        return asdict(self)


#: FlowSpec fields added after case records existed, with the default that reproduces the
#: older cases: a field at this value is left out of a case's digest (:mod:`.case`), so a case
#: recorded before the field existed keeps its identity and resumes
LATER_FIELDS = {"outer_correctors": 1}


def _header(cls: str, obj: str, location: str = "") -> str:
    loc = f'    location    "{location}";\n' if location else ""
    return ("FoamFile\n{\n    version     2.0;\n    format      ascii;\n"
            f"    class       {cls};\n{loc}    object      {obj};\n}}\n\n")


def _field(name, cls, dims, internal, patches: dict) -> str:
    body = ""
    for p, lines in patches.items():
        body += f"    {p}\n    {{\n" + "".join("        " + line + "\n" for line in lines) + "    }\n"
    return (_header(cls, name, "0") + f"dimensions      {dims};\n\ninternalField   {internal};\n\n"
            f"boundaryField\n{{\n{body}}}\n")


def _wall_velocity(flow: FlowSpec) -> list:
    if flow.spin <= 0:
        return ["type            noSlip;"]
    omega = 2.0 * flow.spin            # ω = v_t / r with r = 1/2 (a unit-width section)
    t1 = flow.spin_time
    return ["type            rotatingWallVelocity;", "origin          (0 0 0);",
            "axis            (0 0 1);",
            f"omega           table ((0 {omega:g}) ({t1:g} {omega:g}) ({t1 * 1.05:g} 0) (1e9 0));"]


def case_files(flow: FlowSpec, span: float) -> dict:
    """{relative path: text} of every dictionary of the case (not the mesh)."""
    nu = 1.0 / flow.reynolds
    transition = flow.turbulence == "kOmegaSSTLM"
    far_u = ["type            fixedValue;", "value           uniform (1 0 0);"]
    files = {
        "0/U": _field("U", "volVectorField", "[0 1 -1 0 0 0 0]", "uniform (1 0 0)", {
            "inlet": far_u, "outlet": ["type            inletOutlet;",
                                       "inletValue      uniform (0 0 0);",
                                       "value           uniform (1 0 0);"],
            "sides": ["type            slip;"], "wall": _wall_velocity(flow),
            "frontAndBack": ["type            empty;"]}),
        "0/p": _field("p", "volScalarField", "[0 2 -2 0 0 0 0]", "uniform 0", {
            "inlet": ["type            zeroGradient;"],
            "outlet": ["type            fixedValue;", "value           uniform 0;"],
            "sides": ["type            slip;"], "wall": ["type            zeroGradient;"],
            "frontAndBack": ["type            empty;"]}),
        "constant/transportProperties": _header("dictionary", "transportProperties", "constant")
        + f"transportModel  Newtonian;\n\nnu              {nu:.10g};\n",
        "constant/turbulenceProperties": _header("dictionary", "turbulenceProperties", "constant")
        + ("simulationType  laminar;\n" if flow.turbulence == "laminar" else
           "simulationType  RAS;\n\nRAS\n{\n    RASModel        "
           f"{flow.turbulence};\n    turbulence      on;\n    printCoeffs     on;\n}}\n"),
        "system/controlDict": _control_dict(flow, span),
        "system/fvSchemes": fv_schemes(transition),
        "system/fvSolution": fv_solution(flow.outer_correctors, transition),
    }
    if transition:
        for name, val in (("ReThetat", transition_onset_re_theta(flow.intensity)),
                          ("gammaInt", 1.0)):   # γ = 1 in the free stream (Langtry, Menter)
            files[f"0/{name}"] = _field(name, "volScalarField", "[0 0 0 0 0 0 0]",
                                        f"uniform {val:.6g}", {
                "inlet": ["type            fixedValue;", f"value           uniform {val:.6g};"],
                "outlet": ["type            inletOutlet;", f"inletValue      uniform {val:.6g};",
                           f"value           uniform {val:.6g};"],
                "sides": ["type            slip;"], "wall": ["type            zeroGradient;"],
                "frontAndBack": ["type            empty;"]})
    if flow.turbulence != "laminar":
        k = 1.5 * (flow.intensity * 1.0) ** 2
        omega = k / (nu * flow.viscosity_ratio)
        nut_wall = ["type            nutLowReWallFunction;", "value           uniform 0;"]
        for name, val, wall, dims in (
                ("k", k, ["type            fixedValue;", "value           uniform 1e-12;"],
                 "[0 2 -2 0 0 0 0]"),
                ("omega", omega, ["type            omegaWallFunction;",
                                  f"value           uniform {omega:.6g};"], "[0 0 -1 0 0 0 0]"),
                ("nut", 0.0, nut_wall, "[0 2 -1 0 0 0 0]")):
            inlet = ["type            calculated;", "value           uniform 0;"] if name == "nut" \
                else ["type            fixedValue;", f"value           uniform {val:.6g};"]
            outlet = ["type            calculated;", "value           uniform 0;"] if name == "nut" \
                else ["type            inletOutlet;", f"inletValue      uniform {val:.6g};",
                      f"value           uniform {val:.6g};"]
            files[f"0/{name}"] = _field(name, "volScalarField", dims, f"uniform {val:.6g}", {
                "inlet": inlet, "outlet": outlet, "sides": ["type            slip;"],
                "wall": wall, "frontAndBack": ["type            empty;"]})
    return files


def _control_dict(flow: FlowSpec, span: float) -> str:
    return _header("dictionary", "controlDict", "system") + f"""application     {SOLVER};
startFrom       latestTime;
startTime       0;
stopAt          endTime;
endTime         {flow.end_time:g};
deltaT          {min(flow.max_dt, 1e-3):g};
writeControl    adjustable;
writeInterval   {flow.write_interval:g};
purgeWrite      2;
writeFormat     binary;
writePrecision  8;
writeCompression off;
timeFormat      general;
timePrecision   8;
runTimeModifiable false;
adjustTimeStep  yes;
maxCo           {flow.max_courant:g};
maxDeltaT       {flow.max_dt:g};

functions
{{
    forceCoeffs
    {{
        type            forceCoeffs;
        libs            ("libforces.so");
        writeControl    timeStep;
        writeInterval   1;
        log             false;
        patches         (wall);
        rho             rhoInf;
        rhoInf          1;
        CofR            (0 0 0);
        liftDir         (0 1 0);
        dragDir         (1 0 0);
        pitchAxis       (0 0 1);
        magUInf         1;
        lRef            1;
        Aref            {span:g};
    }}
    wallShearStress
    {{
        type            wallShearStress;
        libs            ("libfieldFunctionObjects.so");
        patches         (wall);
        writeControl    writeTime;
        log             false;
    }}
}}
"""


#: the turbulence fields transported (convected, diffused) by each RAS model, in the order
#: their schemes and solvers are written
_RAS_FIELDS = ("k", "omega")
_TRANSITION_FIELDS = ("ReThetat", "gammaInt")


def _ras_fields(transition: bool) -> tuple:
    return _RAS_FIELDS + (_TRANSITION_FIELDS if transition else ())


def fv_schemes(transition: bool = False) -> str:
    """``system/fvSchemes``: second-order backward time, linear-upwind momentum, bounded
    (``limitedLinear``) turbulence transport; ``transition``: the transition model's two fields
    convected as k and ω are."""
    turb = "".join(f"    {f'div(phi,{name})':<15} Gauss limitedLinear 1;\n"
                   for name in _ras_fields(transition))
    return _header("dictionary", "fvSchemes", "system") + f"""ddtSchemes {{ default backward; }}
gradSchemes {{ default Gauss linear; grad(U) cellLimited Gauss linear 1; }}
divSchemes
{{
    default         none;
    div(phi,U)      Gauss linearUpwind grad(U);
{turb}    div((nuEff*dev2(T(grad(U))))) Gauss linear;
}}
laplacianSchemes {{ default Gauss linear limited 0.5; }}
interpolationSchemes {{ default linear; }}
snGradSchemes {{ default limited 0.5; }}
wallDist {{ method meshWave; }}
"""


def _solvers(transition: bool) -> str:
    """The ``solvers`` entry: GAMG pressure, smooth solvers for U and the turbulence fields."""
    group = "|".join(("U",) + _ras_fields(transition))
    return f"""solvers
{{
    p {{ solver GAMG; smoother GaussSeidel; tolerance 1e-7; relTol 0.01; }}
    pFinal {{ $p; relTol 0; }}
    "({group})" {{ solver smoothSolver; smoother symGaussSeidel; tolerance 1e-8; relTol 0.1; }}
    "({group})Final" {{ $U; relTol 0; }}
}}
"""


#: [1] implicit under-relaxation of the momentum equation in the outer iterations before the
#: last (the last is never relaxed; :func:`pimple_dict`)
MOMENTUM_RELAXATION = 0.9


def pimple_dict(outer_correctors: int) -> str:
    """The ``PIMPLE`` and ``relaxationFactors`` entries of ``fvSolution``.

    ``outer_correctors`` = 1 is the plain run: one momentum predictor and two pressure
    correctors per step (PISO), at Courant ≤ 0.9, no relaxation. N > 1 (the cost cut, with a
    larger ``max_courant``) repeats that whole step N times on the same time level, so that the
    momentum equation's non-linearity and the pressure-velocity splitting, which a step at
    Courant 3-6 no longer keeps small, are iterated out within the step. Chosen here (ocsim's
    choice, measured against the plain run: docs/journal/2026-12-25-aero-cost-cuts.md):

    - a fixed N, no outer residual control: every step costs the same and the measurement is
      reproducible; an early exit on a loose residual would hide an unconverged step, and a
      tight one is not reached in 3-4 iterations at these Courant numbers;
    - the momentum equation relaxed implicitly by ``MOMENTUM_RELAXATION`` = 0.9 in the
      iterations before the last (it restores the diagonal dominance a Courant number above 1
      takes from the convection term) and not at all in the last (``UFinal`` 1), so the step
      ends on an unrelaxed, time-accurate solve; the pressure is not relaxed (two PISO
      correctors per iteration correct it fully, as in the plain step);
    - k and ω solved once per step, in the last iteration (v1912's default
      ``turbOnFinalIterOnly``; written out here), unrelaxed; the solver tolerances are those of
      the plain run (the non-final iterations use the looser ``p``/``U`` relTol, the last one
      ``pFinal``/``UFinal``).
    """
    if not (isinstance(outer_correctors, int) and outer_correctors >= 1):
        raise ValueError(f"`outer_correctors` = {outer_correctors!r} must be an integer ≥ 1")
    head = f"""PIMPLE
{{
    momentumPredictor yes;
    nOuterCorrectors {outer_correctors};
    nCorrectors     2;
    nNonOrthogonalCorrectors 1;
"""
    if outer_correctors == 1:
        return head + "}\n"
    return head + f"""    turbOnFinalIterOnly true;
}}
relaxationFactors
{{
    equations
    {{
        U               {MOMENTUM_RELAXATION:g};
        ".*Final"       1;
    }}
}}
"""


def fv_solution(outer_correctors: int = 1, transition: bool = False) -> str:
    """``system/fvSolution`` (the plain run's for ``outer_correctors`` = 1); ``transition``:
    the transition model's two fields solved as k and ω are."""
    return (_header("dictionary", "fvSolution", "system") + _solvers(transition)
            + pimple_dict(outer_correctors))


#: the ``--turbulence`` choices: laminar, URANS k-ω SST, and k-ω SST with the γ-Re_θt
#: transition model (OpenFOAM v1912's ``kOmegaSSTLM``)
TURBULENCE_MODELS = ("kOmegaSST", "kOmegaSSTLM", "laminar")


def transition_onset_re_theta(intensity: float) -> float:
    """[1] the free stream's transition-onset momentum-thickness Reynolds number Re_θt from the
    turbulence intensity ``intensity`` [1], in zero pressure gradient: Langtry and Menter's
    correlation (R. B. Langtry, F. R. Menter, "Correlation-based transition modeling for
    unstructured parallelized computational fluid dynamics codes", AIAA Journal 47(12),
    2894-2906, 2009, eq. 33 with λ_θ = 0), Tu = 100·intensity [%]:
    Re_θt = 1173.51 − 589.428 Tu + 0.2196/Tu² for Tu ≤ 1.3, 331.5 (Tu − 0.5658)^−0.671 above;
    Tu is bounded below by 0.027 % as in that paper."""
    tu = max(100.0 * float(intensity), 0.027)
    if tu <= 1.3:
        return 1173.51 - 589.428 * tu + 0.2196 / (tu * tu)
    return 331.5 * (tu - 0.5658) ** -0.671


def write_case(case: Path, flow: FlowSpec, span: float) -> None:
    """Write the case dictionaries into ``case`` (the mesh comes from :func:`convert_mesh`)."""
    for rel, text in case_files(flow, span).items():
        path = case / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    (case / "Allrun").write_text(
        "#!/bin/sh\n# re-run this case by hand (resumes from its latest time folder)\n"
        "cd \"$(dirname \"$0\")\"\n: \"${WM_PROJECT_DIR:=/usr/share/openfoam}\"\n"
        f"export WM_PROJECT_DIR\n{SOLVER} > log.{SOLVER} 2>&1\n", encoding="utf-8")
    (case / "Allrun").chmod(0o755)


def write_control_dict(case: Path, flow: FlowSpec, span: float) -> None:
    """Rewrite only ``system/controlDict`` (its end time), leaving the fields alone."""
    (case / "system" / "controlDict").write_text(_control_dict(flow, span), encoding="utf-8")


def convert_mesh(case: Path, msh: Path, env: dict) -> None:
    """``gmshToFoam`` the mesh into ``case`` and set the patch types (``wall``, ``empty``)."""
    _run(["gmshToFoam", str(Path(msh).resolve()), "-case", str(case.resolve())],
         case / "log.gmshToFoam", env)
    boundary = case / "constant" / "polyMesh" / "boundary"
    text = boundary.read_text()
    for patch, kind in (("wall", "wall"), ("frontAndBack", "empty")):
        text, n = re.subn(r"(\n\s*" + patch + r"\s*\{[^}]*?type\s+)\w+;", r"\g<1>" + kind + ";",
                          text)
        if n != 1:
            raise RuntimeError(f"patch `{patch}` not found in {boundary}")
    text = re.sub(r"\n\s*inGroups\s+[^;]*;", "", text)
    boundary.write_text(text)


def _die_with_parent() -> None:
    """In the child, before exec: SIGTERM when the parent (a Dask worker) dies, so that a
    stopped study leaves no orphaned solver (Linux prctl PR_SET_PDEATHSIG; elsewhere nothing)."""
    try:
        import ctypes
        import signal

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGTERM))
    except (OSError, AttributeError):
        pass


def _run(cmd, log: Path, env: dict, nice: int = 0, timeout=None) -> int:
    full = (["nice", "-n", str(nice)] if nice else []) + cmd
    cwd = log.parent.resolve()
    with open(log, "a", encoding="utf-8") as fh:
        proc = subprocess.Popen(full, stdout=fh, stderr=subprocess.STDOUT,
                                env={**env, "PWD": str(cwd)}, cwd=cwd,
                                preexec_fn=_die_with_parent)
        try:
            proc.wait(timeout=timeout)
        except BaseException:             # Ctrl-C, SIGTERM taken as an exception, a timeout
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
            raise
    if proc.returncode != 0 and cmd[0] != SOLVER:
        tail = log.read_text(errors="replace")[-1500:]
        raise RuntimeError(f"{cmd[0]} failed (exit {proc.returncode}); the end of {log.name}:\n{tail}")
    return proc.returncode


def run_solver(case: Path, env: dict, nice: int = 0) -> int:
    """Run (or resume, from the latest time folder) ``pimpleFoam`` in ``case``; its exit code."""
    return _run([SOLVER, "-case", str(case.resolve())], case / f"log.{SOLVER}", env, nice)


def mesh_cells(case: Path) -> int | None:
    """The cell count of ``case``'s mesh, from the note in its ``polyMesh/owner`` header
    (``nCells:N``, written by every OpenFOAM mesh converter), or None when it has none."""
    try:
        with open(Path(case) / "constant" / "polyMesh" / "owner", "rb") as fh:
            head = fh.read(4096).decode("latin-1")
    except OSError:
        return None
    m = re.search(r"nCells:\s*(\d+)", head)
    return int(m.group(1)) if m else None


def latest_time(case: Path) -> float:
    """[D/U] the latest time folder of ``case`` (0 when none but 0)."""
    times = []
    for d in case.iterdir():
        if d.is_dir():
            try:
                times.append(float(d.name))
            except ValueError:
                pass
    return max(times, default=0.0)


def courant_and_dt(case: Path) -> dict:
    """The last ``Courant Number mean/max`` and ``deltaT`` of the solver log (statistics for the
    table's header), and the number of time steps."""
    log = case / f"log.{SOLVER}"
    out = {"courant_max": math.nan, "courant_mean": math.nan, "dt": math.nan, "steps": 0}
    if not log.is_file():
        return out
    text = log.read_text(errors="replace")
    co = re.findall(r"Courant Number mean: (\S+) max: (\S+)", text)
    dt = re.findall(r"\ndeltaT = (\S+)", text)
    out["steps"] = len(re.findall(r"\nTime = ", text))
    if co:
        out["courant_mean"], out["courant_max"] = float(co[-1][0]), float(co[-1][1])
    if dt:
        out["dt"] = float(dt[-1])
    return out


def solver_cpu_from_log(case: Path) -> float:
    """[s] the solver's CPU time over all its runs in ``log.pimpleFoam`` (each run appends to
    it): the last ``ExecutionTime`` of each run, summed; 0 without a log."""
    log = Path(case) / f"log.{SOLVER}"
    if not log.is_file():
        return 0.0
    total, last = 0.0, 0.0
    with open(log, errors="replace") as fh:
        for line in fh:
            if line.startswith("Exec "):          # the banner of a new run
                total, last = total + last, 0.0
            elif line.startswith("ExecutionTime = "):
                try:
                    last = float(line.split()[2])
                except (IndexError, ValueError):
                    pass
    return round(total + last, 2)
