"""The kinematics commands: ``ik``, ``fk``, ``jacobian``, ``aim`` and ``demo`` (paper §4, §9.2).

Each command returns ``(json_object, human_lines)``; degrees only here, labelled ``_deg``.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np
import numpy.typing as npt

from ..aiming import TAB2_POINTS, aim_angles, line_of_sight
from ..design import FIG2_LEGS, Design
from ..kinematics import (
    fk,
    fk_all,
    ik,
    inverse_condition,
    jacobian,
    jacobian_cond,
    jacobian_det,
    jacobian_euler,
)
from ..tolerances import SINGULAR_INVERSE_CONDITION
from ..workspace.feasibility import feasible
from ..workspace.reach import reachable
from ._common import DEFAULT_DESIGN, add_design, add_json, finite, load_design

__all__ = ["add_parsers", "cmd_ik", "cmd_fk", "cmd_jacobian", "cmd_aim", "cmd_demo"]

#: Roll of the aiming pose when none is given: 0.01 rad, the paper's choice (§9.2).
DEFAULT_AIM_ROLL = 0.01
#: Pose of the demo's local-FK round trip, deg (a generic pose near home).
DEMO_ROUNDTRIP_DEG = (5.0, -10.0, 20.0)


def add_parsers(sub: Any) -> None:
    """Add ``ik``, ``fk``, ``jacobian``, ``aim`` and ``demo`` to ``sub`` (from ``add_subparsers``)."""
    p = sub.add_parser("ik", help="inverse kinematics: leg lengths (m) of an orientation")
    add_design(p)
    p.add_argument("--angles-deg", nargs=3, type=finite, required=True, metavar=("ROLL", "PITCH", "YAW"),
                   help="orientation [roll, pitch, yaw], deg")
    add_json(p)
    p.set_defaults(func=cmd_ik)

    p = sub.add_parser("fk", help="forward kinematics: orientation of leg lengths (local, or all modes)")
    add_design(p)
    p.add_argument("--legs", nargs=3, type=finite, required=True, metavar=("D1", "D2", "D3"),
                   help="leg lengths, m")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--guess-deg", nargs=3, type=finite, default=None, metavar=("ROLL", "PITCH", "YAW"),
                   help="starting orientation of the local solve, deg (default 0 0 0)")
    g.add_argument("--all", action="store_true", help="every real assembly mode instead of a local solve")
    add_json(p)
    p.set_defaults(func=cmd_fk)

    p = sub.add_parser("jacobian", help="velocity Jacobian d_dot = J w at an orientation")
    add_design(p)
    p.add_argument("--angles-deg", nargs=3, type=finite, required=True, metavar=("ROLL", "PITCH", "YAW"),
                   help="orientation [roll, pitch, yaw], deg")
    add_json(p)
    p.set_defaults(func=cmd_jacobian)

    p = sub.add_parser("aim", help="Euler angles that aim the barrel at a ground target (paper §9.2)")
    p.add_argument("--x", type=finite, required=True, help="target X on the ground map (forward), m")
    p.add_argument("--y", type=finite, required=True, help="target Y on the ground map (left), m")
    p.add_argument("--mount-height", type=finite, default=3.0, help="height of the rotation centre P, m (default 3.0)")
    p.add_argument("--target-height", type=finite, default=1.5, help="height of the aim point, m (default 1.5)")
    p.add_argument("--roll-deg", type=finite, default=None,
                   help=f"free roll about the barrel, deg (default {math.degrees(DEFAULT_AIM_ROLL):.4f} = 0.01 rad)")
    add_design(p, default=None,
               help="also say whether this design (a preset or a design file) can point at the target (any roll, "
                    "2 mm stroke margin), with a feasible orientation and its legs, or the nearest feasible aim "
                    "and its error")
    add_json(p)
    p.set_defaults(func=cmd_aim)

    p = sub.add_parser("demo", help="kinematics demonstration: Fig. 2 modes, Tab. 2 aim angles, FK round trip")
    add_design(p, help=f"design of the FK round trip (default {DEFAULT_DESIGN})")
    add_json(p)
    p.set_defaults(func=cmd_demo)


# ---------------------------------------------------------------------------- output helpers


def _deg(q: npt.ArrayLike) -> list:
    return np.degrees(np.asarray(q, dtype=np.float64)).tolist()


def _fmt(v: npt.ArrayLike, spec: str = ".6f") -> str:
    return " ".join(format(float(x), spec) for x in np.ravel(v))


def _matrix_lines(name: str, M: npt.ArrayLike, unit: str) -> list[str]:
    rows = [f"  [{_fmt(r, '+.6f')}]" for r in np.asarray(M)]
    return [f"{name} ({unit}):", *rows]


# ---------------------------------------------------------------------------- commands
# Each command returns (json_object, human_lines).


def cmd_ik(args: argparse.Namespace) -> tuple[dict, list[str]]:
    """``parawrist ik``: ``(json_object, human_lines)``."""
    design = load_design(args.design)
    q = np.radians(args.angles_deg)
    legs = ik(design, q)
    f = feasible(design, q)
    lo, hi = design.stroke
    failing = [k for k in ("stroke", "joint_angle", "collision") if not bool(getattr(f, k))]
    out = {"design": design.name, "angles_deg": list(args.angles_deg), "legs": legs, "feasible": bool(f.ok),
           "within_stroke": bool(f.stroke), "failing": failing}
    lines = [f"legs (m): {_fmt(legs)}"]
    if not f.ok:
        lines.append(f"warning: not a feasible pose of {design.name} ({', '.join(k.replace('_', ' ') for k in failing)}"
                     f" fail{'s' if len(failing) == 1 else ''}; stroke [{lo:g}, {hi:g}] m); see parawrist feasible")
    return out, lines


def cmd_fk(args: argparse.Namespace) -> tuple[dict, list[str]]:
    """``parawrist fk``: ``(json_object, human_lines)``."""
    design = load_design(args.design)
    legs = np.asarray(args.legs, dtype=np.float64)
    if args.all:
        modes = fk_all(design, legs)
        out = {"design": design.name, "legs": legs, "modes_deg": _deg(modes), "count": len(modes)}
        lines = [f"{len(modes)} assembly mode(s), [roll, pitch, yaw] deg:"]
        lines += [f"  {k + 1}: {_fmt(m, '+.4f')}" for k, m in enumerate(np.degrees(modes))]
        return out, lines
    guess_deg = [0.0, 0.0, 0.0] if args.guess_deg is None else list(args.guess_deg)
    res = fk(design, legs, np.radians(guess_deg))
    out = {
        "design": design.name,
        "legs": legs,
        "guess_deg": guess_deg,
        "angles_deg": _deg(res.q),
        "converged": bool(res.converged),
        "iterations": int(res.iterations),
        "residual": float(res.residual),
        "fallback": bool(res.fallback),
        "reason": res.reason,
    }
    lines = [
        f"angles (deg, roll pitch yaw): {_fmt(np.degrees(res.q), '+.6f')}",
        f"{'converged' if res.converged else 'NOT converged'} in {int(res.iterations)} iterations, "
        f"residual {float(res.residual):.3g} m" + (" (all-modes fallback)" if res.fallback else ""),
    ]
    return out, lines


def cmd_jacobian(args: argparse.Namespace) -> tuple[dict, list[str]]:
    """``parawrist jacobian``: ``(json_object, human_lines)``."""
    design = load_design(args.design)
    q = np.radians(args.angles_deg)
    J = jacobian(design, q)
    Je = jacobian_euler(design, q)
    det = float(jacobian_det(design, q))
    inv_cond = float(inverse_condition(design, q))
    singular = not inv_cond >= SINGULAR_INVERSE_CONDITION
    cond = None if singular else float(jacobian_cond(design, q))
    out = {
        "design": design.name,
        "angles_deg": list(args.angles_deg),
        "jacobian": J,
        "jacobian_euler": Je,
        "det": det,
        "cond": cond,
        "inverse_condition": inv_cond,
        "singular": singular,
    }
    lines = _matrix_lines("J, d_dot = J w", J, "m") + _matrix_lines("J E, d_dot = J E q_dot", Je, "m/rad")
    lines.append(f"det J = {det:.6g} m^3, cond J = {'inf (singular)' if singular else format(cond, '.6g')}")
    return out, lines


def cmd_aim(args: argparse.Namespace) -> tuple[dict, list[str]]:
    """``parawrist aim``: ``(json_object, human_lines)``."""
    roll = DEFAULT_AIM_ROLL if args.roll_deg is None else math.radians(args.roll_deg)
    kw = {"mount_height": args.mount_height, "target_height": args.target_height}
    q = aim_angles(args.x, args.y, roll=roll, **kw)
    los = line_of_sight(args.x, args.y, **kw)
    r, p, y = np.degrees(q)
    out = {
        "x": args.x,
        "y": args.y,
        "mount_height": args.mount_height,
        "target_height": args.target_height,
        "roll_deg": r,
        "pitch_deg": p,
        "yaw_deg": y,
        "angles_deg": [r, p, y],
        "line_of_sight": los,
    }
    lines = [f"roll {r:.4f} deg, pitch {p:.4f} deg, yaw {y:.4f} deg"]
    if args.design is not None:
        d = load_design(args.design)
        res = reachable(d, los, roll=roll, nearest=True)
        qf = np.degrees(res.q)
        out.update(design=d.name, reachable=bool(res.ok), reach_angles_deg=list(qf),
                   reach_legs=list(ik(d, res.q)), out_of_reach_deg=float(np.degrees(res.error)))
        lines.append(f"{d.name}: reachable, e.g. at roll {qf[0]:.4f} deg (legs "
                     + ", ".join(f"{v:.4f}" for v in out["reach_legs"]) + " m)" if res.ok else
                     f"{d.name}: out of reach; the nearest feasible aim [" + ", ".join(f"{v:.4f}" for v in qf)
                     + f"] deg misses by {out['out_of_reach_deg']:.3f} deg")
    return out, lines


def cmd_demo(args: argparse.Namespace) -> tuple[dict, list[str]]:
    """``parawrist demo``: ``(json_object, human_lines)``."""
    lines: list[str] = []

    # 1. Fig. 2 (§4.1): all assembly modes of the example legs, each checked by IK.
    fig2 = Design.preset("paper-fk-example")
    legs2 = np.asarray(FIG2_LEGS, dtype=np.float64)
    modes = fk_all(fig2, legs2)
    mode_legs = ik(fig2, modes)
    mode_err = np.max(np.abs(mode_legs - legs2), axis=-1)
    lines.append(f"Fig. 2 example ({fig2.name}, legs {_fmt(legs2, '.2f')} m): {len(modes)} assembly modes")
    for k, (m, e) in enumerate(zip(np.degrees(modes), mode_err)):
        lines.append(f"  mode {k + 1}: [roll, pitch, yaw] = [{_fmt(m, '+8.4f')}] deg, IK leg error {e:.1e} m")

    # 2. Tab. 2 (§9.2): aim angles of the 12 path points, computed vs printed.
    q_tab = aim_angles(TAB2_POINTS[:, 0], TAB2_POINTS[:, 1], roll=DEFAULT_AIM_ROLL)
    q_tab_deg = np.degrees(q_tab) + 0.0  # + 0.0 turns -0.0 (yaw of point 4) into 0.0
    tab2 = []
    lines.append("Tab. 2 aim angles (deg), computed vs printed by the paper:")
    lines.append("   pt      X      Y    pitch  (paper)      yaw  (paper)")
    for k, ((x, y, pp, yp), qd) in enumerate(zip(TAB2_POINTS, q_tab_deg)):
        row = {
            "point": k + 1, "x": x, "y": y,
            "pitch_deg": qd[1], "yaw_deg": qd[2],
            "paper_pitch_deg": pp, "paper_yaw_deg": yp,
            "pitch_diff_deg": qd[1] - pp, "yaw_diff_deg": qd[2] - yp,
        }
        tab2.append(row)
        lines.append(f"  {k + 1:3d} {x:6.1f} {y:6.1f} {qd[1]:8.3f} {pp:8.2f} {qd[2]:8.3f} {yp:8.2f}")
    tab2_diff = float(np.max(np.abs(q_tab_deg[:, 1:] - TAB2_POINTS[:, 2:])))
    lines.append(f"  largest difference {tab2_diff:.4f} deg (the paper prints two decimals)")

    # 3. Local FK round trip: ik then fk from home.
    design = load_design(args.design)
    q0 = np.radians(DEMO_ROUNDTRIP_DEG)
    legs0 = ik(design, q0)
    res = fk(design, legs0, np.zeros(3))
    err_deg = float(np.degrees(np.max(np.abs(res.q - q0))))
    roundtrip = {
        "design": design.name,
        "angles_deg": list(DEMO_ROUNDTRIP_DEG),
        "legs": legs0,
        "guess_deg": [0.0, 0.0, 0.0],
        "fk_angles_deg": _deg(res.q),
        "error_deg": err_deg,
        "converged": bool(res.converged),
        "iterations": int(res.iterations),
        "residual": float(res.residual),
    }
    lines.append(
        f"FK round trip ({design.name}): {_fmt(DEMO_ROUNDTRIP_DEG, '+.1f')} deg -> legs {_fmt(legs0, '.5f')} m "
        f"-> fk from home: {_fmt(np.degrees(res.q), '+.6f')} deg"
    )
    lines.append(
        f"  {'converged' if res.converged else 'NOT converged'} in {int(res.iterations)} iterations, "
        f"angle error {err_deg:.1e} deg, leg residual {float(res.residual):.1e} m"
    )

    out = {
        "fig2_design": fig2.name,
        "fig2_legs": legs2,
        "fig2_modes_deg": _deg(modes),
        "fig2_mode_legs": mode_legs,
        "fig2_ik_error": mode_err,
        "tab2": tab2,
        "tab2_max_diff_deg": tab2_diff,
        "roundtrip": roundtrip,
    }
    return out, lines
