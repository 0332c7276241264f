"""Every public callable against a catalogue of bad arguments (issue 9, "What it must show").

The callables are found from the package's exports (``parawrist`` and the ``__all__`` of its
public subpackages), so a function added tomorrow makes :func:`test_registry_covers_exports`
fail with "add X to the registry" until it is described here.  Each registry entry gives, for
every parameter of the callable's signature, a kind (with the catalogue of bad values of
``tests/_bad_values.py``) and a good value; a case calls the callable with one bad argument and
the others good and applies :func:`_bad_values.judge`: a named ``ValueError``/``TypeError`` /
``ParawristError``, or a finite result, within ``TIME_LIMIT`` seconds.

The second half holds the specific cases of issue 9 (sections 1-9) with their expected answers,
and those of issue 17 ("silently wrong"): angles float64 cannot hold, booleans and masked arrays.
A bad value labelled in :data:`_bad_values.MUST_REFUSE` must raise: no finite answer to it is right.
The work limits of issue 17 ("runaways") are in ``tests/test_work_limits.py``.

Run only these: ``pytest -m bad_inputs``.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import inspect
import io
import json
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from _bad_values import (
    ANGLE_REAL_BAD,
    BOOL_BAD,
    CALLABLE_BAD,
    DESIGN_BAD,
    INT_BAD,
    MUST_REFUSE,
    OBJECT_BAD,
    POS_BAD,
    RANGE_BAD,
    REAL_BAD,
    SEED_BAD,
    STR_BAD,
    TIME_LIMIT,
    angles_bad,
    judge,
    legs_bad,
    matrix_bad,
    series_bad,
    tuple3_bad,
    vec3_bad,
)

import parawrist as pw
import parawrist.control
import parawrist.dynamics
import parawrist.kinematics
import parawrist.optimize
import parawrist.sentry
import parawrist.sim
import parawrist.workspace  # noqa: F401 - the subpackages are reached as pw.<name>

pytestmark = pytest.mark.bad_inputs

MODULES = (
    "parawrist",
    "parawrist.optimize",
    "parawrist.kinematics",
    "parawrist.workspace",
    "parawrist.dynamics",
    "parawrist.sim",
    "parawrist.control",
    "parawrist.sentry",
)

D = pw.Design.preset("paper-optimized")
Q = [0.1, -0.05, 0.2]  # away from the singular surface: |det J| / rp^3 = 0.22
QD = [0.3, -0.2, 0.1]
QDD = [1.0, -0.5, 0.2]
TAU = [5.0, -3.0, 2.0]
LEGS = [float(x) for x in pw.ik(D, Q)]
N_SERIES = 20
SERIES_Q = np.linspace(Q, [0.15, -0.02, 0.25], N_SERIES)
SERIES_LEGS = pw.ik(D, SERIES_Q)


# --------------------------------------------------------------------------------------------
# Discovery


def public_callables() -> dict[str, Any]:
    """``name -> object`` of every public callable export, each object once."""
    out: dict[str, Any] = {}
    seen: set[int] = set()
    for mname in MODULES:
        mod = importlib.import_module(mname)
        names = getattr(mod, "__all__", None)
        if names is None:
            names = [n for n in dir(mod) if not n.startswith("_")]
        for n in names:
            obj = getattr(mod, n)
            if inspect.ismodule(obj) or not callable(obj) or id(obj) in seen:
                continue
            seen.add(id(obj))
            out[n if n not in out else f"{mname}.{n}"] = obj
    return out


#: Callables that take no user input worth a catalogue, with the reason.
EXEMPT = {
    "FKResult": "result record built by the solvers",
    "AssemblyModes": "result record of fk_all_batch",
    "GeometricResult": "result record of fk_geometric",
    "Feasibility": "result record of feasible",
    "WorkspaceMap": "result record of workspace_map",
    "EulerGrid": "grid record built by workspace_map",
    "SingularCurve": "result record of singular_curve",
    "SingularSet": "result record of find_singularities",
    "LegGeometry": "result record of leg_geometry",
    "MassModel": "record built by mass_model (its inputs are Design fields, tested there)",
    "Tube": "record built by tube()",
    "DynamicsTerms": "result record of euler_lagrange",
    "LegWrenches": "result record of inverse_dynamics_wrenches",
    "TimeResponse": "result record of simulate, simulate_ivp and closed_loop",
    "WorkspaceMetrics": "result record of workspace_metrics",
    "AnnValidation": "result record of validate_ann",
    "Controller": "abstract base of the controllers (each concrete controller is in the registry)",
    "GAResult": "result record of paper_ga",
    "ParetoResult": "result record of nsga2",
    "AnnFK": "model record built by train_ann (its predict method is in the registry)",
    "Reach": "result record of reachable and nearest_feasible",
}


# --------------------------------------------------------------------------------------------
# Registry: callable -> {parameter: Arg}


@dataclasses.dataclass(frozen=True)
class Arg:
    kind: str
    good: Any  # a value, or a zero-argument callable building it (lazy: ANN model, study dicts)
    bad: tuple
    names: tuple[str, ...] = ()  # more names an error may use for this argument


def _k(kind: str, bad: list) -> Callable[..., Arg]:
    return lambda good, *names: Arg(kind, good, tuple(bad), tuple(names))


DES = Arg("design", D, tuple(DESIGN_BAD), ("design",))
DES_OPT = Arg("design|None", None, tuple(b for b in DESIGN_BAD if b[1] is not None), ("design", "base"))
POS = _k("scalar>0", POS_BAD)
REAL = _k("real", REAL_BAD)
ANGR = _k("angle", ANGLE_REAL_BAD)  # a real angle that becomes part of an orientation
INT = _k("int>=1", INT_BAD)
SEED = _k("seed", SEED_BAD)
BOOL = _k("bool", BOOL_BAD)
STR = _k("choice", STR_BAD)
OBJ = _k("options object", OBJECT_BAD)
OPT = Arg("NewtonOptions", pw.NewtonOptions(), tuple([("None", None), *OBJECT_BAD]), ("options",))
BODIES = Arg("MassModel|None", None, tuple(OBJECT_BAD), ("bodies",))
CAL = _k("callable|None", CALLABLE_BAD)
RNG = _k("range(lo,hi)", RANGE_BAD)


def ANG(good=Q, *names) -> Arg:
    return Arg("angles(...,3)", good, tuple(angles_bad(list(good))), names)


def VEC(good, *names) -> Arg:
    return Arg("array(...,3)", good, tuple(vec3_bad(list(good))), names)


def LEG(good=LEGS, *names) -> Arg:
    return Arg("legs(...,3)", good, tuple(legs_bad(list(good))), ("legs", *names))


def SER(good, *names) -> Arg:
    return Arg("array(n,3)", good, tuple(series_bad(good)), names)


def MAT(good, *names) -> Arg:
    return Arg("array(n,k)", good, tuple(matrix_bad(np.asarray(good, dtype=float))), names)


def T3(good, *names) -> Arg:
    return Arg("tuple(3)", good, tuple(tuple3_bad(tuple(good))), names)


DESIGN_MAP_BAD = [
    ("None", None),
    ("empty", {}),
    ("None-value", {"a": None, "b": D}),
    ("string-value", {"a": "x", "b": D}),
    ("string", "x"),
    ("list", [D, D]),
    ("one", {"a": D}),
]
DESIGN_SEQ_BAD = [("None-item", [None]), ("string-item", ["x"]), ("empty", []), ("None", None), ("design", D), ("mixed", [D, 3])]
SEQ_BAD = [("nan", [math.nan]), ("inf", [math.inf]), ("huge", [1e308]), ("empty", []), ("string", "x"), ("None", None),
           ("ragged", [[0.1], [0.1, 0.2]]), ("complex", [1j]), ("bool", [True])]
HIDDEN_BAD = [("empty", ()), ("zero", (0,)), ("negative", (-4,)), ("fraction", (1.5,)), ("string", "x"), ("None", None),
              ("huge", (2**62,)), ("nan", (math.nan,))]
_JSON = json.dumps(dataclasses.asdict(D))
JSON_BAD = [("None", None), ("int", 3), ("garbage", "{not json"), ("empty", ""), ("no-file", "/nonexistent/d.json"),
            ("nan-h", _JSON.replace('"h": 0.2517', '"h": NaN')), ("huge-h", _JSON.replace('"h": 0.2517', '"h": 1e308')),
            ("list", "[1, 2]")]
STUDY_BAD = [("empty", {}), ("string", "x"), ("int", 3), ("list", [1, 2]), ("deltas-string", {"deltas": "x"})]
SETS_BAD = [("nan", ((math.nan, 0.0, 1.0),)), ("inf", ((-math.inf, 0.0, math.inf),)), ("unordered", ((1.0, 0.0, -1.0),)),
            ("length-2", ((0.0, 1.0),)), ("string", "x"), ("None", None), ("empty", ()), ("complex", ((1j, 0.0, 1.0),))]
LABELS_BAD = [("wrong-count", ("a",)), ("duplicate", ("a", "a", "a")), ("int", 3), ("None-items", (None, None, None))]


@functools.cache
def _fuzzy() -> dict:
    from parawrist import control

    pd = control.fuzzy_pd_system(0.2, 4.0, 2.0)
    smc = control.fuzzy_smc_system(4.0, 2.0)
    return {"pd": pd, "smc": smc, "p2": pd.packed(), "p1": smc.packed(), "w2": pd.new_work(), "w1": smc.new_work()}


@functools.cache
def _ann():
    return pw.train_ann(D, n_per_axis=3, max_iter=50)


@functools.cache
def _wmap():
    return pw.workspace_map(D, 0.2, workers=1)


@functools.cache
def _study():
    return pw.optimize.delta_study(D, [0.0, 0.3], grid_step=0.5, line_samples=11)


@functools.cache
def _stroke_result():
    return pw.workspace.stroke_sensitivity(step=0.4, stroke_min=(0.16866,), stroke_max=(0.33,), workers=1,
                                           full_default=False)


@dataclasses.dataclass(frozen=True)
class Entry:
    func: Callable[[], Callable]  # returns the callable (lazy for methods of built objects)
    args: dict[str, Arg]
    only_bad: bool = False  # call with the bad argument alone (keyword-only field setters such as replace)
    post: Callable[[Any], Any] | None = None  # applied to the result (close a resource, call a callback)


def _e(obj, only_bad=False, post=None, **args) -> Entry:
    """An entry for ``obj`` (a ``lambda`` returning the callable is taken as a lazy getter)."""
    getter = obj if getattr(obj, "__name__", "") == "<lambda>" else (lambda o=obj: o)
    return Entry(getter, args, only_bad, post)


def _design_fields(only_bad: bool = False) -> dict[str, Arg]:
    out: dict[str, Arg] = {}
    for f in dataclasses.fields(pw.Design):
        v = getattr(D, f.name)
        if f.name == "name":
            out[f.name] = Arg("choice", v, (("None", None), ("int", 3), ("list", ["a"])), ("name",))
        elif f.name in ("stroke", "beta"):
            out[f.name] = RNG(v, f.name)
        elif f.name in ("payload_com", "gravity"):
            out[f.name] = T3(v, f.name)
        elif f.name == "delta":
            out[f.name] = REAL(v, f.name)
        else:
            out[f.name] = POS(v, f.name)
    return out


def _close(ev):
    ev.close()
    return None


FUZ = _fuzzy  # shorthand in the lazy goods below

REGISTRY: dict[str, Entry] = {
    # ---- design
    "Design": _e(pw.Design, **_design_fields()),
    "Design.replace": _e(lambda: D.replace, only_bad=True, **_design_fields()),
    "Design.preset": _e(lambda: pw.Design.preset, name=Arg("choice", "paper-optimized", tuple(STR_BAD), ("design", "preset")),
                        overrides=Arg("kwargs", None, ())),
    "AnnFK.predict": _e(lambda: _ann().predict, legs=LEG(), guess=ANG(Q, "guess")),
    # ---- rotations
    "rotation": _e(pw.rotation, q=ANG(Q, "q")),
    "euler_rate_matrix": _e(pw.euler_rate_matrix, q=ANG(Q, "q")),
    "euler_rate_matrix_dot": _e(pw.euler_rate_matrix_dot, q=ANG(Q, "q"), qd=VEC(QD, "qd")),
    "euler_from_matrix": _e(pw.euler_from_matrix, R=MAT(pw.rotation(Q), "R"), near=ANG(Q, "near")),
    # ---- kinematics
    "ik": _e(pw.ik, design=DES, q=ANG(Q, "q")),
    "jacobian": _e(pw.jacobian, design=DES, q=ANG(Q, "q")),
    "jacobian_det": _e(pw.jacobian_det, design=DES, q=ANG(Q, "q")),
    "jacobian_cond": _e(pw.jacobian_cond, design=DES, q=ANG(Q, "q")),
    "jacobian_euler": _e(pw.jacobian_euler, design=DES, q=ANG(Q, "q")),
    "inverse_condition": _e(pw.inverse_condition, design=DES, q=ANG(Q, "q")),
    "leg_geometry": _e(pw.leg_geometry, design=DES, q=ANG(Q, "q")),
    "singularity_measure": _e(pw.singularity_measure, design=DES, q=ANG(Q, "q"), kind=STR("det", "kind")),
    "fk": _e(pw.fk, design=DES, legs=LEG(), guess=ANG(Q, "guess"), options=OPT),
    "fk_all": _e(pw.fk_all, design=DES, legs=LEG(), options=OPT),
    "fk_all_batch": _e(pw.fk_all_batch, design=DES, legs=LEG(), options=OPT),
    "fk_track": _e(pw.fk_track, design=DES, legs=SER(SERIES_LEGS, "legs"), q0=ANG(Q, "q0"), q_prev=ANG(Q, "q_prev"),
                   options=OPT),
    "fk_geometric": _e(pw.fk_geometric, design=DES, legs=LEG(), step=POS(0.05, "step"), options=OPT,
                       chunk=INT(256, "chunk")),
    "fk_ann": _e(pw.fk_ann, model=Arg("AnnFK", _ann, tuple(OBJECT_BAD), ("model",)), legs=LEG(),
                 guess=ANG(Q, "guess"), options=OPT),
    "train_ann": _e(pw.train_ann, design=DES, centre=ANG((0.0, 0.0, 0.0), "centre"), step=POS(math.radians(1), "step"),
                    n_per_axis=INT(3, "n_per_axis"), sampling=STR("grid", "sampling"),
                    hidden=Arg("layers", (4, 8), tuple(HIDDEN_BAD), ("hidden",)),
                    octant_encoding=STR("scaled", "octant_encoding"), solver=STR("lbfgs", "solver"), seed=SEED(0, "seed"),
                    max_iter=INT(50, "max_iter"), tol=POS(1e-8, "tol"), alpha=POS(1e-4, "alpha")),
    "validate_ann": _e(pw.validate_ann, model=Arg("AnnFK", _ann, tuple(OBJECT_BAD), ("model",)), n=INT(5, "n"),
                       seed=SEED(1, "seed"), initial=STR("perturbed", "initial"), perturb=POS(math.radians(1), "perturb"),
                       options=OPT),
    "NewtonOptions": _e(pw.NewtonOptions, tol=POS(1e-12, "tol"), max_iter=INT(50, "max_iter"),
                        max_step=POS(0.5, "max_step"), sing_tol=POS(1e-9, "sing_tol"), mu0=POS(1e-6, "mu0"),
                        fallback=BOOL(True, "fallback")),
    "find_singularities": _e(pw.find_singularities, design=DES, roll_range=RNG((-0.3, 0.3), "roll_range"),
                             pitch_range=RNG((-0.3, 0.3), "pitch_range"), yaw_range=RNG((-0.3, 0.3), "yaw_range"),
                             step=POS(0.1, "step"), near_zero=POS(1e-12, "near_zero"), tangent=BOOL(True, "tangent"),
                             xtol=POS(1e-14, "xtol"), dedupe=POS(1e-9, "dedupe"), chunk=INT(65536, "chunk"),
                             max_grid_points=INT(20_000_000, "max_grid_points")),
    "singular_curve": _e(pw.singular_curve, design=DES, pitch=ANGR(0.1, "pitch"), radius=POS(1.2, "radius"),
                         n_directions=INT(36, "n_directions"), n_radii=INT(30, "n_radii"),
                         near_zero=POS(1e-12, "near_zero")),
    "singular_line": _e(pw.kinematics.singular_line, design=DES, pitch=ANGR(0.1, "pitch")),
    "singular_line_check": _e(pw.kinematics.singular_line_check, design=DES, pitch=ANGR(0.1, "pitch"),
                              offset=POS(1e-3, "offset"), near_zero=POS(1e-12, "near_zero")),
    "mode_polynomial": _e(pw.kinematics.mode_polynomial, design=DES, legs=LEG()),
    # ---- workspace
    "feasible": _e(pw.feasible, design=DES, q=ANG(Q, "q")),
    "joint_angles": _e(pw.workspace.joint_angles, design=DES, q=ANG(Q, "q")),
    "reachable": _e(pw.workspace.reachable, design=DES, los=VEC([1.0, 0.2, 0.3], "los"), margin=POS(0.002, "margin"),
                    roll=ANGR(0.0, "roll"), nearest=BOOL(False, "nearest"), roll_step=POS(math.radians(1), "roll_step"),
                    search_step=POS(math.radians(1), "search_step"), workers=INT(1, "workers")),
    "nearest_feasible": _e(pw.workspace.nearest_feasible, design=DES, los=VEC([1.0, 0.2, 0.3], "los"),
                           margin=POS(0.002, "margin"), roll=ANGR(0.0, "roll"),
                           roll_step=POS(math.radians(1), "roll_step"), search_step=POS(math.radians(1), "search_step"),
                           workers=INT(1, "workers")),
    "dexterity": _e(pw.workspace.dexterity, design=DES, q=ANG(Q, "q")),
    "jacobian_measures": _e(pw.workspace.jacobian_measures, design=DES, q=ANG(Q, "q")),
    "singular_values3": _e(pw.workspace.singular_values3, J=MAT(pw.jacobian(D, Q), "J")),
    "segment_distance": _e(pw.workspace.segment_distance, p=VEC([0.0, 0.0, 0.0], "p"), q=VEC([1.0, 0.0, 0.0], "q"),
                           r=VEC([0.0, 1.0, 0.5], "r"), s=VEC([1.0, 1.0, 0.5], "s")),
    "workspace_map": _e(pw.workspace_map, design=DES, step=POS(0.2, "step"),
                        grid=Arg("EulerGrid|None", None, tuple(OBJECT_BAD), ("grid",)), workers=INT(1, "workers"),
                        progress=CAL(None, "progress")),
    "workspace_metrics": _e(pw.workspace_metrics, wmap=Arg("WorkspaceMap", _wmap, tuple([("None", None), *OBJECT_BAD]),
                                                           ("wmap",)),
                            singular_tol=POS(1e-9, "singular_tol"), clear_angle=POS(math.radians(5), "clear_angle"),
                            workers=INT(1, "workers")),
    "angle_ranges": _e(pw.angle_ranges, design=DES, step=POS(0.1, "step"), refine_tol=POS(1e-3, "refine_tol")),
    "ranges_many": _e(pw.workspace.ranges_many, designs=Arg("designs", [D], tuple(DESIGN_SEQ_BAD), ("designs", "design")),
                      step=POS(0.1, "step"), refine_tol=POS(1e-3, "refine_tol"),
                      limits=T3((math.pi, math.pi / 2, math.pi), "limits")),
    "compare_designs": _e(pw.workspace.compare_designs, designs=Arg("designs", lambda: pw.workspace.paper_designs(),
                                                                     tuple(DESIGN_MAP_BAD), ("designs", "design")),
                          step=POS(0.4, "step"), workers=INT(1, "workers"), keep_maps=BOOL(False, "keep_maps"),
                          progress=CAL(None, "progress")),
    "paper_designs": _e(pw.workspace.paper_designs, only_bad=True, overrides=Arg("kwargs", None, ())),
    "stroke_sensitivity": _e(pw.workspace.stroke_sensitivity,
                             designs=Arg("designs", None, tuple(DESIGN_MAP_BAD[1:]), ("designs", "design")),
                             step=POS(0.4, "step"), stroke_min=Arg("seq", (0.16866,), tuple(SEQ_BAD), ("stroke_min",)),
                             stroke_max=Arg("seq", (0.33,), tuple(SEQ_BAD), ("stroke_max",)), workers=INT(1, "workers"),
                             full_default=BOOL(False, "full_default")),
    "finding_text": _e(pw.workspace.finding_text, result=Arg("study", _stroke_result, tuple(STUDY_BAD), ("result",))),
    # ---- dynamics
    "mass_model": _e(pw.mass_model, design=DES),
    "mass_matrix": _e(pw.mass_matrix, design=DES, q=ANG(Q, "q"), bodies=BODIES),
    "euler_lagrange": _e(pw.euler_lagrange, design=DES, q=ANG(Q, "q"), qd=VEC(QD, "qd"), bodies=BODIES),
    "inverse_dynamics": _e(pw.inverse_dynamics, design=DES, q=ANG(Q, "q"), qd=VEC(QD, "qd"), qdd=VEC(QDD, "qdd"),
                           bodies=BODIES),
    "inverse_dynamics_wrenches": _e(pw.inverse_dynamics_wrenches, design=DES, q=ANG(Q, "q"), qd=VEC(QD, "qd"),
                                    qdd=VEC(QDD, "qdd"), bodies=BODIES, check_stroke=BOOL(True, "check_stroke")),
    "forward_dynamics": _e(pw.forward_dynamics, design=DES, q=ANG(Q, "q"), qd=VEC(QD, "qd"), tau=VEC(TAU, "tau"),
                           bodies=BODIES, limits=BOOL(False, "limits")),
    "forward_dynamics_simplified": _e(pw.forward_dynamics_simplified, design=DES, q=ANG(Q, "q"), qd=VEC(QD, "qd"),
                                      tau=VEC(TAU, "tau"), bodies=BODIES),
    "coriolis_matrix": _e(pw.dynamics.coriolis_matrix, design=DES, q=ANG(Q, "q"), qd=VEC(QD, "qd"), bodies=BODIES),
    "gravity_vector": _e(pw.dynamics.gravity_vector, design=DES, q=ANG(Q, "q"), bodies=BODIES),
    "kinetic_energy": _e(pw.dynamics.kinetic_energy, design=DES, q=ANG(Q, "q"), qd=VEC(QD, "qd"), bodies=BODIES),
    "potential_energy": _e(pw.dynamics.potential_energy, design=DES, q=ANG(Q, "q"), bodies=BODIES),
    "omega_dynamics": _e(pw.dynamics.omega_dynamics, design=DES, q=ANG(Q, "q"), qd=VEC(QD, "qd"), bodies=BODIES),
    "mujoco_state": _e(pw.dynamics.mujoco_state, design=DES, q=ANG(Q, "q"), qd=VEC(QD, "qd")),
    "tube": _e(pw.dynamics.tube, inner=POS(0.01, "inner"), outer=POS(0.0125, "outer"), length=POS(0.17, "length"),
               density=POS(2700.0, "density")),
    "to_mjcf": _e(pw.to_mjcf, design=DES, bodies=BODIES, timestep=POS(1e-4, "timestep"),
                  solref=RNG((0.02, 1.0), "solref"),
                  solimp=Arg("solimp", (0.9999, 0.9999, 0.001, 0.5, 2),
                             (("nan", (math.nan, 0.9999, 0.001, 0.5, 2)), ("inf", (0.9, 0.9, math.inf, 0.5, 2)),
                              ("length-2", (0.9, 0.9)), ("string", "x"), ("None", None), ("complex", (1j, 0.9, 0.001, 0.5, 2))),
                             ("solimp",)),
                  integrator=STR("RK4", "integrator"), fovy_deg=POS(2.2, "fovy_deg")),
    # ---- sentry
    "aim_angles": _e(pw.aim_angles, x=REAL(3.0, "x"), y=REAL(1.0, "y"), mount_height=POS(3.0, "mount_height"),
                     target_height=POS(1.5, "target_height"), roll=ANGR(0.01, "roll"), vertical=STR("raise", "vertical")),
    "line_of_sight": _e(pw.line_of_sight, x=REAL(3.0, "x"), y=REAL(1.0, "y"), mount_height=POS(3.0, "mount_height"),
                        target_height=POS(1.5, "target_height")),
    "pointing_error": _e(pw.pointing_error, q=ANG(Q, "q"), los=VEC([3.0, -1.0, 1.5], "los")),
    # ---- sim
    "simulate": _e(pw.sim.simulate, design=DES, q0=ANG(Q, "q0"), qd0=VEC([0.0, 0.0, 0.0], "qd0"),
                   control=Arg("control", None, (("string", "x"), ("int", 3), ("shape-(n,2)", np.zeros((10, 2))),
                                                 ("nan", np.full((10, 3), math.nan)), ("huge", np.full((10, 3), 1e308))),
                               ("control",)),
                   t_end=POS(0.01, "t_end"), physics_dt=POS(1e-3, "physics_dt"), control_dt=POS(1e-3, "control_dt"),
                   bodies=BODIES, limits=BOOL(True, "limits"), check_stroke=BOOL(True, "check_stroke")),
    "simulate_ivp": _e(pw.sim.simulate_ivp, design=DES, q0=ANG(Q, "q0"), qd0=VEC([0.0, 0.0, 0.0], "qd0"),
                       tau_fn=Arg("callable", lambda: (lambda t, q, qd: np.zeros(3)), tuple([("None", None), *CALLABLE_BAD]),
                                  ("tau_fn",)),
                       t_end=POS(0.01, "t_end"), bodies=BODIES, rtol=POS(1e-8, "rtol"), atol=POS(1e-10, "atol"),
                       t_eval=Arg("times|None", None, (("string", "x"), ("nan", [math.nan]), ("outside", [1.0])),
                                  ("t_eval",))),
    "control_substeps": _e(pw.sim.control_substeps, control_dt=POS(1e-3, "control_dt"),
                           physics_dt=POS(1e-3, "physics_dt")),
    # ---- control
    "closed_loop": _e(pw.control.closed_loop, design=DES,
                      controller=Arg("controller", lambda: pw.control.PID(), tuple([("None", None), *OBJECT_BAD]),
                                     ("controller",)),
                      q_ref=SER(np.tile(Q, (N_SERIES, 1)), "q_ref"), qd_ref=SER(np.zeros((N_SERIES, 3)), "qd_ref"),
                      qdd_ref=SER(np.zeros((N_SERIES, 3)), "qdd_ref"), q0=ANG(Q, "q0"), qd0=VEC([0.0, 0.0, 0.0], "qd0"),
                      control_dt=POS(1e-3, "control_dt"), physics_dt=POS(1e-3, "physics_dt"),
                      plant=Arg("MassModel|None", None, tuple(OBJECT_BAD), ("plant",)),
                      realism=Arg("Realism|None", None, tuple(OBJECT_BAD), ("realism",))),
    "PID": _e(pw.control.PID, kp=T3((10.0,) * 3, "kp"), kd=T3((0.5,) * 3, "kd"), ki=T3((50.0,) * 3, "ki"),
              i_limit=T3((0.05,) * 3, "i_limit"), damping=POS(0.002, "damping")),
    "ComputedTorque": _e(pw.control.ComputedTorque, kp=T3((1600.0,) * 3, "kp"), kd=T3((80.0,) * 3, "kd"),
                         ki=T3((0.0,) * 3, "ki"), i_limit=T3((0.05,) * 3, "i_limit"),
                         model=Arg("MassModel|None", None, tuple(OBJECT_BAD), ("model",)), damping=POS(0.002, "damping")),
    "FuzzyPD": _e(pw.control.FuzzyPD, e_scale=T3((0.2,) * 3, "e_scale"), de_scale=T3((4.0,) * 3, "de_scale"),
                  out_gain=T3((2.0,) * 3, "out_gain"), n_out=INT(201, "n_out"), damping=POS(0.002, "damping")),
    "FuzzySMC": _e(pw.control.FuzzySMC, lam=T3((20.0,) * 3, "lam"), v_scale=T3((4.0,) * 3, "v_scale"),
                   out_gain=T3((2.0,) * 3, "out_gain"), n_out=INT(201, "n_out"), damping=POS(0.002, "damping")),
    "LegServo": _e(pw.control.LegServo, kp=POS(2e4, "kp"), kd=POS(300.0, "kd"), ki=POS(1e5, "ki"),
                   i_limit=POS(1e-3, "i_limit"), damping=POS(0.002, "damping"), scheduled=BOOL(False, "scheduled"),
                   model=Arg("MassModel|None", None, tuple(OBJECT_BAD), ("model",))),
    "tuned": _e(pw.control.tuned, name=STR("pid", "name"), design=DES, omega=POS(10.0, "omega"),
                q_nom=ANG((0.3, -0.07, 0.5), "q_nom"), bodies=BODIES, e_scale=POS(0.3, "e_scale")),
    "FuzzySystem": _e(pw.control.FuzzySystem,
                      inputs=Arg("inputs", lambda: FUZ()["pd"].inputs, tuple([("None", None), ("empty", ()), *OBJECT_BAD]),
                                 ("inputs",)),
                      output=Arg("FuzzyVariable", lambda: FUZ()["pd"].output, tuple([("None", None), *OBJECT_BAD]),
                                 ("output",)),
                      rules=Arg("rules", lambda: FUZ()["pd"].rules,
                                (("None", None), ("string", "x"), ("out-of-range", ((99,) * 7,) * 7), ("negative", ((-1,) * 7,) * 7),
                                 ("ragged", ((0, 1), (0,))), ("nan", ((math.nan,) * 7,) * 7)), ("rules",)),
                      n_out=INT(201, "n_out"), in_scale=Arg("tuple|None", None, (("nan", (math.nan, 1.0)), ("zero", (0.0, 1.0)),
                                                                                  ("length-1", (1.0,)), ("string", "x")),
                                                            ("in_scale",)),
                      out_gain=POS(1.0, "out_gain"), centroid=STR("sampled", "centroid"),
                      name=Arg("choice", "fis", (("None", None), ("int", 3)), ("name",))),
    "FuzzyVariable": _e(pw.control.FuzzyVariable, lo=REAL(-1.0, "lo"), hi=REAL(1.0, "hi"),
                        sets=Arg("sets", ((-1.0, -1.0, 0.0), (-1.0, 0.0, 1.0), (0.0, 1.0, 1.0)), tuple(SETS_BAD), ("sets",)),
                        labels=Arg("labels", ("N", "Z", "P"), tuple(LABELS_BAD), ("labels",))),
    "fis_eval1": _e(pw.control.fis_eval1, p=Arg("packed", lambda: FUZ()["p1"], tuple(matrix_bad(np.zeros((2, 3)))[:4]), ("p",)),
                    x=REAL(0.1, "x"), work=Arg("work", lambda: FUZ()["w1"], (("None", None), ("short", np.zeros(1))), ("work",))),
    "fis_eval2": _e(pw.control.fis_eval2, p=Arg("packed", lambda: FUZ()["p2"], tuple(matrix_bad(np.zeros((2, 3)))[:4]), ("p",)),
                    x1=REAL(0.1, "x1"), x2=REAL(-0.1, "x2"),
                    work=Arg("work", lambda: FUZ()["w2"], (("None", None), ("short", np.zeros(1))), ("work",))),
    "fuzzy_pd_system": _e(pw.control.fuzzy_pd_system, e_scale=POS(0.2, "e_scale"), de_scale=POS(4.0, "de_scale"),
                          out_gain=POS(2.0, "out_gain"), n_out=INT(201, "n_out"), centroid=STR("sampled", "centroid")),
    "fuzzy_smc_system": _e(pw.control.fuzzy_smc_system, v_scale=POS(4.0, "v_scale"), out_gain=POS(2.0, "out_gain"),
                           n_out=INT(201, "n_out"), centroid=STR("sampled", "centroid")),
    "rule_table": _e(pw.control.rule_table,
                     table=Arg("table", [["N", "Z"], ["Z", "P"]], (("None", None), ("unknown-label", [["N", "Q"], ["Z", "P"]]),
                                                                    ("ragged", [["N", "Z"], ["Z"]]), ("int", 3), ("string", "x")),
                               ("table",)),
                     inputs=Arg("inputs", lambda: (pw.control.uniform_sets(["N", "P"]),) * 2,
                                tuple([("None", None), ("empty", ()), *OBJECT_BAD]), ("inputs",)),
                     output=Arg("FuzzyVariable", lambda: pw.control.uniform_sets(["N", "Z", "P"]),
                                tuple([("None", None), *OBJECT_BAD]), ("output",))),
    "uniform_sets": _e(pw.control.uniform_sets,
                       labels=Arg("labels", ["N", "Z", "P"], (("empty", []), ("one", ["Z"]), ("None", None), ("int", 3),
                                                               ("duplicate", ["a", "a"])), ("labels",)),
                       lo=REAL(-1.0, "lo"), hi=REAL(1.0, "hi")),
    # ---- optimize
    "Bounds": _e(pw.optimize.Bounds, h=RNG((0.15, 0.35), "h"), rb=RNG((0.05, 0.25), "rb"), rp=RNG((0.05, 0.25), "rp"),
                 delta=RNG((-1.0, 1.0), "delta")),
    "Desired": _e(pw.optimize.Desired, h=POS(0.2, "h"), rb=POS(0.15, "rb"), rp=POS(0.15, "rp")),
    "Weights": _e(pw.optimize.Weights, a=REAL(2.0, "a"), b=REAL(2.0, "b"), c=REAL(0.05, "c"), d=REAL(10.0, "d"),
                  e=REAL(5.0, "e"), f=REAL(5.0, "f")),
    "Evaluator": _e(pw.optimize.Evaluator, post=_close, workers=Arg("int|None", None, tuple(INT_BAD[:-5] + INT_BAD[-4:]),
                                                                     ("workers",)),
                    scheduler=Arg("address|None", None, (("garbage", "no-such-address"), ("int", 3), ("empty", "")),
                                  ("scheduler",)),
                    min_chunk=INT(1000, "min_chunk"), tasks_per_worker=INT(4, "tasks_per_worker"),
                    connect_timeout=POS(10.0, "connect_timeout"), progress=CAL(None, "progress")),
    "StderrProgress": _e(pw.optimize.StderrProgress, post=lambda p: p(1, 2), label=Arg("label", "t", (("None", None), ("int", 3)),
                                                                                       ("label",)),
                         interval=POS(0.5, "interval"),
                         stream=Arg("stream", lambda: io.StringIO(), (("string", "x"), ("int", 3)), ("stream",))),
    "evaluate": _e(pw.optimize.evaluate, func=Arg("callable", lambda: pw.optimize.size_deviation,
                                                  tuple([("None", None), *CALLABLE_BAD]), ("func",)),
                   X=MAT([[0.25, 0.11, 0.135]], "X"), workers=Arg("int|None", None, tuple(INT_BAD[:-5] + INT_BAD[-4:]),
                                                                  ("workers",)),
                   scheduler=Arg("address|None", None, (("garbage", "no-such-address"), ("int", 3)), ("scheduler",)),
                   min_chunk=INT(1000, "min_chunk"), progress=CAL(None, "progress"), kwargs=Arg("kwargs", None, ())),
    "designs_from_array": _e(pw.optimize.designs_from_array, X=MAT([[0.25, 0.11, 0.135, 0.0]], "X"), base=DES_OPT),
    "fitness": _e(pw.optimize.fitness, design_or_list=Arg("design", D, tuple(DESIGN_BAD), ("design", "design_or_list")),
                  weights=OBJ(pw.optimize.Weights(), "weights"), desired=OBJ(pw.optimize.Desired(), "desired"),
                  step=POS(0.1, "step"), refine_tol=POS(1e-3, "refine_tol")),
    "fitness_array": _e(pw.optimize.fitness_array, X=MAT([[0.25, 0.11, 0.135]], "X"), base=DES_OPT,
                        weights=OBJ(pw.optimize.Weights(), "weights"), desired=OBJ(pw.optimize.Desired(), "desired"),
                        step=POS(0.1, "step"), refine_tol=POS(1e-3, "refine_tol")),
    "fitness_from_ranges": _e(pw.optimize.fitness_from_ranges, D=MAT([[1.0, 1.0, 1.0]], "D"),
                              geom=MAT([[0.25, 0.11, 0.135]], "geom"), weights=OBJ(pw.optimize.Weights(), "weights"),
                              desired=OBJ(pw.optimize.Desired(), "desired")),
    "ranges_array": _e(pw.optimize.ranges_array, X=MAT([[0.25, 0.11, 0.135]], "X"), base=DES_OPT, step=POS(0.1, "step"),
                       refine_tol=POS(1e-3, "refine_tol")),
    "size_deviation": _e(pw.optimize.size_deviation, geom=MAT([[0.25, 0.11, 0.135]], "geom"),
                         desired=OBJ(pw.optimize.Desired(), "desired")),
    "non_dominated": _e(pw.optimize.non_dominated, F=MAT([[1.0, 2.0], [2.0, 1.0], [3.0, 3.0]], "F")),
    "paper_ga": _e(pw.optimize.paper_ga, seed=SEED(0, "seed"), pop_size=INT(3, "pop_size"),
                   generations=INT(1, "generations"), bounds=Arg("Bounds|None", None, tuple(OBJECT_BAD), ("bounds",)),
                   delta=ANGR(0.0, "delta"), weights=OBJ(pw.optimize.Weights(), "weights"),
                   desired=OBJ(pw.optimize.Desired(), "desired"), step=POS(0.2, "step"), refine_tol=POS(1e-2, "refine_tol"),
                   base=DES_OPT, workers=Arg("int|None", None, tuple(INT_BAD[:-5] + INT_BAD[-4:]), ("workers",)),
                   scheduler=Arg("address|None", None, (("garbage", "no-such-address"), ("int", 3)), ("scheduler",)),
                   evaluator=Arg("Evaluator|None", None, tuple(OBJECT_BAD), ("evaluator",)), progress=CAL(None, "progress")),
    "nsga2": _e(pw.optimize.nsga2, seed=SEED(0, "seed"), pop_size=INT(4, "pop_size"), generations=INT(1, "generations"),
                bounds=Arg("Bounds|None", None, tuple(OBJECT_BAD), ("bounds",)), grid_step=POS(0.5, "grid_step"),
                min_yaw_range=REAL(2.6, "min_yaw_range"), desired=OBJ(pw.optimize.Desired(), "desired"),
                step=POS(0.2, "step"), refine_tol=POS(1e-2, "refine_tol"), base=DES_OPT,
                workers=Arg("int|None", None, tuple(INT_BAD[:-5] + INT_BAD[-4:]), ("workers",)),
                scheduler=Arg("address|None", None, (("garbage", "no-such-address"), ("int", 3)), ("scheduler",)),
                evaluator=Arg("Evaluator|None", None, tuple(OBJECT_BAD), ("evaluator",)), progress=CAL(None, "progress")),
    "objectives_array": _e(pw.optimize.objectives_array, X=MAT([[0.25, 0.11, 0.135, 0.0]], "X"), base=DES_OPT,
                           grid_step=POS(0.5, "grid_step"), desired=OBJ(pw.optimize.Desired(), "desired"),
                           min_yaw_range=REAL(2.6, "min_yaw_range"), step=POS(0.2, "step"),
                           refine_tol=POS(1e-2, "refine_tol")),
    "delta_study": _e(pw.optimize.delta_study, design=Arg("design|None", D, tuple(DESIGN_BAD[1:]), ("design",)),
                      deltas=Arg("seq", [0.0, 0.3], tuple(SEQ_BAD), ("deltas",)), grid_step=POS(0.5, "grid_step"),
                      line_samples=INT(11, "line_samples")),
    "delta_finding": _e(pw.optimize.delta_finding, study=Arg("study", _study, tuple(STUDY_BAD), ("study",)),
                        kwargs=Arg("kwargs", None, ())),
}


_LAZY = (_ann, _wmap, _study, _stroke_result)


if hasattr(pw.Design, "from_json"):  # API.md promises it; the registry covers it once it exists
    REGISTRY["Design.from_json"] = _e(lambda: pw.Design.from_json, path_or_text=Arg(
        "json", _JSON, tuple(JSON_BAD), ("design", "json", "file", "path", "path_or_text")))


def _resolve(v: Any) -> Any:
    """A good value; a ``lambda`` or one of the cached builders is called (built on first use)."""
    if getattr(v, "__name__", "") == "<lambda>" or any(v is f for f in _LAZY):
        return v()
    return v


def _params(name: str) -> list[inspect.Parameter]:
    fn = REGISTRY[name].func()
    try:
        return list(inspect.signature(fn).parameters.values())
    except (TypeError, ValueError):
        return []


def _call(name: str, bad_arg: str | None = None, bad_value: Any = None) -> Callable[[], Any]:
    entry = REGISTRY[name]
    fn = entry.func()
    pos: list[Any] = []
    kw: dict[str, Any] = {}
    for p in _params(name):
        if p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
            continue
        if p.name == bad_arg:
            value = bad_value
        elif entry.only_bad:
            continue
        else:
            value = _resolve(entry.args[p.name].good)
        if p.kind == p.POSITIONAL_ONLY:
            pos.append(value)
        else:
            kw[p.name] = value
    if bad_arg is not None and bad_arg not in kw and bad_arg not in [p.name for p in _params(name)]:
        kw[bad_arg] = bad_value  # **fields of replace / **overrides

    def run() -> Any:
        out = fn(*pos, **kw)
        return entry.post(out) if entry.post is not None else out

    return run


def _cases() -> list:
    out = []
    for name, entry in REGISTRY.items():
        for arg, a in entry.args.items():
            for label, value in a.bad:
                out.append(pytest.param(name, arg, label, value, id=f"{name}-{arg}-{label}"))
    return out


def test_registry_covers_exports():
    """Every public callable is described (or exempt with a reason), every parameter has a kind."""
    missing = [n for n, obj in public_callables().items()
               if n not in REGISTRY and n not in EXEMPT and not (isinstance(obj, type) and issubclass(obj, BaseException))]
    assert not missing, "add these to the registry of tests/test_bad_inputs.py: " + ", ".join(sorted(missing))
    undescribed = []
    for name in REGISTRY:
        for p in _params(name):
            if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL) and p.name not in REGISTRY[name].args:
                undescribed.append(f"{name}({p.name})")
    assert not undescribed, "add these parameters to the registry: " + ", ".join(undescribed)


@pytest.mark.parametrize("name", list(REGISTRY))
def test_good_call(name):
    """The registry's good values are good: a finite result (a generous limit: first calls compile)."""
    v = judge(_call(name), (), limit=60.0)
    assert v.ok, f"{name}(good values): {v.kind}: {v.detail}"


@pytest.mark.parametrize(("name", "arg", "label", "value"), _cases())
def test_bad_argument(name, arg, label, value):
    a = REGISTRY[name].args[arg]
    names = (arg, *a.names)
    if a.kind.startswith("design") or name in ("Design", "Design.replace"):
        # a design error may name the field whose constraint failed (h too small -> "stroke: ...")
        names = (*names, *(f.name for f in dataclasses.fields(pw.Design)))
    v = judge(_call(name, arg, value), names)
    assert v.ok, f"{name}({arg}={label}) [{a.kind}]: {v.kind}: {v.detail}"
    if label in MUST_REFUSE:  # issue 17: no finite answer is right
        assert v.detail != "finite result", f"{name}({arg}={label}) [{a.kind}]: accepted, must be refused"


# --------------------------------------------------------------------------------------------
# The specific cases of issue 9, sections 1-9


def _expect_value_error(fn: Callable[[], Any], *names: str, limit: float = TIME_LIMIT) -> None:
    v = judge(fn, names, limit=limit)
    assert v.kind == "ok" and v.detail != "finite result", f"expected a ValueError/TypeError naming {names}: {v.kind}: {v.detail}"


HANGS = [
    ("angle_ranges-step-1e-17", lambda: pw.angle_ranges(D, step=1e-17), "step"),
    ("angle_ranges-step-1e-308", lambda: pw.angle_ranges(D, step=1e-308), "step"),
    ("angle_ranges-refine_tol-1e-17", lambda: pw.angle_ranges(D, refine_tol=1e-17), "refine_tol"),
    ("angle_ranges-refine_tol-1e-308", lambda: pw.angle_ranges(D, refine_tol=1e-308), "refine_tol"),
    ("fitness-step-1e-17", lambda: pw.optimize.fitness(D, step=1e-17), "step"),
    ("fitness-refine_tol-1e-17", lambda: pw.optimize.fitness(D, refine_tol=1e-17), "refine_tol"),
    ("fitness_array-step-1e-17", lambda: pw.optimize.fitness_array([[0.25, 0.11, 0.135]], step=1e-17), "step"),
    ("fitness_array-refine_tol-1e-308", lambda: pw.optimize.fitness_array([[0.25, 0.11, 0.135]], refine_tol=1e-308),
     "refine_tol"),
    ("ranges_array-step-1e-17", lambda: pw.optimize.ranges_array([[0.25, 0.11, 0.135]], step=1e-17), "step"),
    ("ranges_array-refine_tol-1e-17", lambda: pw.optimize.ranges_array([[0.25, 0.11, 0.135]], refine_tol=1e-17),
     "refine_tol"),
    ("paper_ga-step-1e-17", lambda: pw.optimize.paper_ga(pop_size=3, generations=1, step=1e-17), "step"),
    ("paper_ga-refine_tol-1e-17", lambda: pw.optimize.paper_ga(pop_size=3, generations=1, refine_tol=1e-17), "refine_tol"),
]


@pytest.mark.parametrize(("fn", "arg"), [pytest.param(f, a, id=i) for i, f, a in HANGS])
def test_issue9_unbounded_work_refused(fn, arg):
    _expect_value_error(fn, arg)


NAMED_ERRORS = [
    # 2. fk_track starts fk refuses
    ("fk_track-q0-1e308", lambda: pw.fk_track(D, SERIES_LEGS, [1e308] * 3), ("q0",)),
    ("fk_track-q0-1e7", lambda: pw.fk_track(D, SERIES_LEGS, [1e7] * 3), ("q0",)),
    # 4. missing arguments
    ("inverse_dynamics-qd-None", lambda: pw.inverse_dynamics(D, Q, None, QDD), ("qd",)),
    ("forward_dynamics-qd-None", lambda: pw.forward_dynamics(D, Q, None, TAU), ("qd",)),
    ("euler_lagrange-qd-None", lambda: pw.euler_lagrange(D, Q, None), ("qd",)),
    # 5. design validation
    ("Design-h-1e308", lambda: pw.Design(h=1e308, rb=D.rb, rp=D.rp), ("h",)),
    ("replace-density-1e300", lambda: D.replace(density=1e300), ("density",)),
    ("replace-payload_com-1e200", lambda: D.replace(payload_com=(1e200, 0, 0)), ("payload_com",)),
    ("replace-cylinder_length-1e308", lambda: D.replace(cylinder_length=1e308), ("cylinder_length",)),
    ("replace-platform_thickness-1e300", lambda: D.replace(platform_thickness=1e300), ("platform_thickness",)),
    ("replace-rb-1e-308", lambda: D.replace(rb=1e-308), ("rb",)),
    ("replace-name-None", lambda: D.replace(name=None), ("name",)),
    ("replace-beta-bools", lambda: D.replace(beta=(True, True)), ("beta",)),
    # 6. options
    ("workspace_map-step-None", lambda: pw.workspace_map(D, None), ("step",)),
    ("workspace_map-workers-inf", lambda: pw.workspace_map(D, 0.2, workers=math.inf), ("workers",)),
    ("workspace_map-workers-1.5", lambda: pw.workspace_map(D, 0.2, workers=1.5), ("workers",)),
    ("workspace_metrics-singular_tol-None", lambda: pw.workspace_metrics(_wmap(), singular_tol=None), ("singular_tol",)),
    ("workspace_metrics-clear_angle-None", lambda: pw.workspace_metrics(_wmap(), clear_angle=None), ("clear_angle",)),
    ("to_mjcf-timestep-None", lambda: pw.to_mjcf(D, timestep=None), ("timestep",)),
    ("fk_geometric-step-1e-308", lambda: pw.fk_geometric(D, LEGS, step=1e-308), ("step",)),
    ("fk_geometric-chunk-inf", lambda: pw.fk_geometric(D, LEGS, chunk=math.inf), ("chunk",)),
    ("fk_geometric-chunk-None", lambda: pw.fk_geometric(D, LEGS, chunk=None), ("chunk",)),
    ("fk_geometric-chunk-1.5", lambda: pw.fk_geometric(D, LEGS, chunk=1.5), ("chunk",)),
    ("find_singularities-roll_range-huge", lambda: pw.find_singularities(D, roll_range=(-1e308, 1e308)), ("roll_range",)),
    ("find_singularities-max_grid_points-None", lambda: pw.find_singularities(D, max_grid_points=None),
     ("max_grid_points",)),
    ("find_singularities-max_grid_points-nan", lambda: pw.find_singularities(D, step=1e-4, max_grid_points=math.nan),
     ("max_grid_points",)),
    ("validate_ann-seed-1.5", lambda: pw.validate_ann(_ann(), n=5, seed=1.5), ("seed",)),
    ("Scenario-control_dt-1e308", lambda: _scenario(control_dt=1e308), ("control_dt",)),
    ("Scenario-seed-abc", lambda: _scenario(seed="abc"), ("seed",)),
    # 7. wrong objects
    ("ik-design-None", lambda: pw.ik(None, Q), ("design",)),
    ("fk-options-None", lambda: pw.fk(D, LEGS, Q, options=None), ("options",)),
    ("mass_matrix-bodies-x", lambda: pw.mass_matrix(D, Q, bodies="x"), ("bodies",)),
    ("aim_angles-x-complex", lambda: pw.aim_angles(3.0 + 1j, 1.0), ("x",)),
    ("aim_angles-y-string", lambda: pw.aim_angles(3.0, "1"), ("y",)),
    ("line_of_sight-x-string", lambda: pw.line_of_sight("3", 1.0), ("x",)),
    ("line_of_sight-y-complex", lambda: pw.line_of_sight(3.0, 1j), ("y",)),
    ("ik-q-ragged", lambda: pw.ik(D, [[0.1, 0.2, 0.3], [0.1, 0.2]]), ("q",)),
    ("jacobian-q-ragged", lambda: pw.jacobian(D, [[0.1, 0.2, 0.3], [0.1]]), ("q",)),
    ("fk-legs-ragged", lambda: pw.fk(D, [LEGS, LEGS[:2]], Q), ("legs",)),
    # 8. wrong input accepted
    ("euler_from_matrix-zeros", lambda: pw.euler_from_matrix(np.zeros((3, 3))), ("R",)),
    ("euler_from_matrix-5I", lambda: pw.euler_from_matrix(5 * np.eye(3)), ("R",)),
    ("euler_from_matrix-reflection", lambda: pw.euler_from_matrix(np.diag([1.0, 1.0, -1.0])), ("R",)),
    ("euler_from_matrix-complex", lambda: pw.euler_from_matrix(pw.rotation(Q) + 1e-3j), ("R",)),
    ("to_mjcf-solref-nan", lambda: pw.to_mjcf(D, solref=(math.nan, 1)), ("solref",)),
    ("to_mjcf-solref-3", lambda: pw.to_mjcf(D, solref=(0.02, 1.0, 0.5)), ("solref",)),
    # 9. optimize helpers
    ("size_deviation-2-columns", lambda: pw.optimize.size_deviation(np.array([[0.2, 0.1]])), ("geom",)),
    ("objectives_array-5-columns", lambda: pw.optimize.objectives_array(np.ones((2, 5))), ("X",)),
]


def _scenario(**kw):
    from parawrist.sentry.scenario import Scenario

    return Scenario(**kw)


@pytest.mark.parametrize(("fn", "names"), [pytest.param(f, n, id=i) for i, f, n in NAMED_ERRORS])
def test_issue9_named_error(fn, names):
    _expect_value_error(fn, *names)


FINITE_VALUES = [
    ("pointing_error-1e200", lambda: pw.pointing_error([0.0, 0.0, 0.0], [1e200, 1e200, 0.0]), math.pi / 4),
    ("pointing_error-1e300-z", lambda: pw.pointing_error([0.0, 0.0, 0.0], [1e300, 0.0, 1e300]), math.pi / 4),
]


@pytest.mark.parametrize(("fn", "expected"), [pytest.param(f, e, id=i) for i, f, e in FINITE_VALUES])
def test_issue9_correct_value(fn, expected):
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        got = float(fn())
    assert got == pytest.approx(expected, abs=1e-12)


JUDGED = [
    # a named error or a finite answer (an "invalid" fitness, a one-objective front) are both fine
    ("non_dominated-1-D", lambda: pw.optimize.non_dominated(np.array([1.0, 2, 3])), ("F",)),
    ("objectives_array-(N,3)", lambda: pw.optimize.objectives_array(np.array([[0.25, 0.11, 0.135]] * 2)), ("X",)),
    ("fitness_array-1e308", lambda: pw.optimize.fitness_array([[1e308, 0.1, 0.1]]), ("X",)),
    ("inverse_dynamics-qd-1e160", lambda: pw.inverse_dynamics(D, Q, [1e160] * 3, QDD), ("qd",)),
    ("forward_dynamics-tau-1e308", lambda: pw.forward_dynamics(D, Q, QD, [1e308] * 3), ("tau",)),
    ("AnnFK.predict-1e308", lambda: _ann().predict([1e308] * 3), ("legs",)),
    ("mass_matrix-density-1e300", lambda: pw.mass_matrix(D.replace(density=1e300), Q), ("density",)),
    ("forward_dynamics-payload_com-1e200", lambda: pw.forward_dynamics(D.replace(payload_com=(1e200, 0, 0)), Q, QD, TAU),
     ("payload_com",)),
    ("to_mjcf-density-1e300", lambda: pw.to_mjcf(D.replace(density=1e300)), ("density",)),
    ("fk_all-rb-1e-308", lambda: pw.fk_all(D.replace(rb=1e-308), LEGS), ("rb",)),
    ("mass_matrix-cylinder_length-1e308", lambda: pw.mass_matrix(D.replace(cylinder_length=1e308), Q),
     ("cylinder_length",)),
]


@pytest.mark.parametrize(("fn", "names"), [pytest.param(f, n, id=i) for i, f, n in JUDGED])
def test_issue9_no_silent_nonfinite(fn, names):
    """A named error (at the call or when the design is built) or a finite result, never NaN/inf."""
    v = judge(fn, names)
    assert v.ok, f"{v.kind}: {v.detail}"


# --------------------------------------------------------------------------------------------
# Issue 17, "silently wrong": angles float64 cannot hold, booleans, masked arrays

BOUND = pw.tolerances.MAX_POSE_ANGLE
_ANGLE_FUNCS = [
    ("ik", lambda q: pw.ik(D, q)), ("jacobian", lambda q: pw.jacobian(D, q)),
    ("jacobian_det", lambda q: pw.jacobian_det(D, q)), ("feasible", lambda q: pw.feasible(D, q).clearance),
    ("mass_matrix", lambda q: pw.mass_matrix(D, q)), ("rotation", lambda q: pw.rotation(q)),
    ("euler_rate_matrix", lambda q: pw.euler_rate_matrix(q)), ("pointing_error", lambda q: pw.pointing_error(q, [1.0, 0, 0])),
    ("leg_geometry", lambda q: pw.leg_geometry(D, q).d), ("jacobian_measures", lambda q: pw.workspace.jacobian_measures(D, q)[0]),
]


@pytest.mark.parametrize(("name", "fn"), _ANGLE_FUNCS, ids=[n for n, _ in _ANGLE_FUNCS])
def test_issue17_angle_bound_is_one_bound(name, fn):
    """Every path (one pose as an array or a list, a batch) accepts |angle| = MAX_POSE_ANGLE and refuses
    the next float, naming the argument, the value and the bound."""
    edge = [0.1, -0.05, BOUND]
    one = np.asarray(fn(np.array(edge)))
    assert np.all(np.isfinite(one))
    # bit-identical, but for the mass matrix, whose single-state kernel agrees with the batch to rounding
    rtol = 1e-12 if name == "mass_matrix" else 0.0
    np.testing.assert_allclose(np.asarray(fn(edge)), one, rtol=rtol, atol=0.0)
    np.testing.assert_allclose(np.asarray(fn(np.array([edge, edge])))[0], one, rtol=rtol, atol=0.0)
    past = [0.1, -0.05, float(np.nextafter(BOUND, np.inf))]
    for q in (np.array(past), past, np.array([Q, past]), np.array([-1e15, 0.0, 0.0])):
        with pytest.raises(ValueError, match=r"^q: angle -?1\.?0*e\+(06|15) rad at index .* beyond the \+-1e\+06 rad"):
            fn(q)


def test_issue17_angle_bound_keeps_what_fk_returns():
    """FK unwraps towards its guess, accepted up to the same bound: what it returns is accepted back."""
    q_true = np.array([0.1, -0.05, 0.2])
    guess = q_true + np.array([0.0, 0.0, 2 * np.pi * round((BOUND - 10.0) / (2 * np.pi))])
    r = pw.fk(D, pw.ik(D, q_true), guess)
    assert r.converged and abs(r.q[2]) <= BOUND
    np.testing.assert_allclose(pw.ik(D, r.q), pw.ik(D, q_true), atol=1e-9)


@pytest.mark.parametrize("value", [np.array([True, False, True]), [True, False, True], [True, -0.05, 0.2],
                                   [[0.1, -0.05, 0.2], [False, 0.0, 0.0]], np.True_],
                         ids=["bool-array", "bool-list", "bool-in-list", "bool-in-rows", "numpy-bool"])
def test_issue17_booleans_are_not_numbers(value):
    for fn in (lambda v: pw.ik(D, v), lambda v: pw.feasible(D, v), lambda v: pw.fk(D, v, Q)):
        with pytest.raises(ValueError, match=r"^(q|legs): expected numbers, got booleans"):
            fn(value)


def test_issue17_masked_arrays():
    """A masked element would be ignored: refused (TypeError); nothing masked: read as its numbers."""
    masked = np.ma.masked_array(Q, mask=[False, True, False])
    for fn, name in ((lambda v: pw.ik(D, v), "q"), (lambda v: pw.jacobian(D, v), "q"),
                     (lambda v: pw.feasible(D, v), "q"), (lambda v: pw.fk(D, LEGS, v), "guess"),
                     (lambda v: pw.inverse_dynamics(D, v, QD, QDD), "q")):
        with pytest.raises(TypeError, match=rf"^{name}: masked arrays are not supported .* fill or drop"):
            fn(masked)
    with pytest.raises(TypeError, match="^legs: masked"):
        pw.fk(D, np.ma.masked_array(LEGS, mask=[True, False, False]), Q)
    clean = np.ma.masked_array(Q, mask=[False, False, False])
    np.testing.assert_array_equal(pw.ik(D, clean), pw.ik(D, np.array(Q)))
    assert type(pw.ik(D, clean)) is np.ndarray


@pytest.mark.filterwarnings("ignore::PendingDeprecationWarning")  # np.matrix itself warns
def test_issue17_matrix_and_subclasses_are_plain_arrays():
    """np.matrix (always 2-D) is read as the plain (1, 3) array of its numbers: same answer, a plain ndarray."""
    m = np.matrix(Q)
    for fn in (lambda v: pw.ik(D, v), lambda v: pw.jacobian(D, v), lambda v: pw.rotation(v)):
        out = fn(m)
        assert type(out) is np.ndarray
        np.testing.assert_array_equal(out, fn(np.array([Q])))

    class Sub(np.ndarray):
        pass

    s = np.array(Q).view(Sub)
    np.testing.assert_array_equal(pw.ik(D, s), pw.ik(D, np.array(Q)))
