"""The device commands: ``feasible``, ``fk-track`` and ``mjcf``.

* ``parawrist feasible --design NAME|FILE --angles-deg R P Y [--margin-mm M]``: which conditions
  of §5 hold at a pose (stroke, joint angles, collisions) and by how much (the margins).
* ``parawrist fk-track --design NAME|FILE --legs-csv FILE --guess-deg R P Y [--out FILE.csv]``:
  follow a leg-sensor recording (CSV with a header ``d1,d2,d3`` and optionally a first column
  ``t``; metres) by forward-kinematics tracking (:func:`parawrist.fk_track`), flagging the steps
  where another assembly mode was within reach.
* ``parawrist mjcf --design NAME|FILE --out FILE.xml [--check] [--timestep S] [--fov-deg F]``: the MJCF model
  of the closed chain (:func:`parawrist.to_mjcf`: the stroke as slide limits, leg and platform sensors, a camera
  on the barrel, the design's gravity, the simulation's step), and with ``--check`` loaded by MuJoCo (the
  ``mujoco`` extra).

Each command returns ``(json_object, human_lines)``; files are written atomically.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import os
from typing import Any

import numpy as np

from .._io import atomic_open, read_number_csv
from ..dynamics.mjcf import MJCF_FOVY_DEG, MJCF_MAX_FOVY_DEG, MJCF_TIMESTEP, mjcf_sensor_names, to_mjcf
from ..kinematics import fk_track, ik
from ..tolerances import MJCF_MAX_TIMESTEP, MJCF_MIN_TIMESTEP
from ..workspace.feasibility import feasible, joint_angles
from ._common import add_design, add_json, finite, load_design

__all__ = ["add_parsers", "cmd_feasible", "cmd_fk_track", "cmd_mjcf", "read_legs_csv", "MUJOCO_HINT"]

#: What ``mjcf --check`` says when MuJoCo is not installed.
MUJOCO_HINT = "MuJoCo is not installed; get it with: pip install 'parawrist[mujoco]'"
#: Rows of a leg-sensor CSV at most (a 1 kHz recording of about 28 hours).
MAX_LEG_ROWS = 100_000_000


def add_parsers(sub: Any) -> None:
    """Add ``feasible``, ``fk-track`` and ``mjcf`` to ``sub`` (from ``add_subparsers``)."""
    p = sub.add_parser("feasible", help="feasibility of an orientation (stroke, joint angles, collisions) and margins")
    add_design(p)
    p.add_argument("--angles-deg", nargs=3, type=finite, required=True, metavar=("ROLL", "PITCH", "YAW"),
                   help="orientation [roll, pitch, yaw], deg")
    p.add_argument("--margin-mm", type=finite, default=0.0, metavar="M",
                   help="stroke margin at both ends, mm (the sentry's safe set uses 2; default 0)")
    add_json(p)
    p.set_defaults(func=cmd_feasible)

    p = sub.add_parser("fk-track", help="follow a leg-sensor CSV (d1,d2,d3 per row, m) by forward kinematics")
    add_design(p)
    p.add_argument("--legs-csv", required=True, metavar="FILE",
                   help="CSV with a header: d1,d2,d3 (m), optionally t (s) first; one row per sample")
    p.add_argument("--guess-deg", nargs=3, type=finite, default=(0.0, 0.0, 0.0), metavar=("ROLL", "PITCH", "YAW"),
                   help="orientation at the first sample (or near it), deg (default 0 0 0)")
    p.add_argument("--prev-deg", nargs=3, type=finite, default=None, metavar=("ROLL", "PITCH", "YAW"),
                   help="orientation one sample before the first, deg: the motion into the track picks the branch "
                        "where the start is (near) singular (default: none)")
    p.add_argument("--out", default=None, metavar="FILE.csv",
                   help="write the track (t or sample, roll, pitch, yaw in rad, converged, ambiguous) here")
    add_json(p)
    p.set_defaults(func=cmd_fk_track)

    p = sub.add_parser("mjcf", help="export the MuJoCo model (MJCF XML) of a design")
    add_design(p)
    p.add_argument("--out", required=True, metavar="FILE.xml", help="the XML file to write")
    p.add_argument("--check", action="store_true", help="also load it with MuJoCo (needs the mujoco extra)")
    p.add_argument("--timestep", type=finite, default=MJCF_TIMESTEP, metavar="S",
                   help=f"physics step, s (default {MJCF_TIMESTEP:g}, the simulation's)")
    p.add_argument("--fov-deg", type=finite, default=MJCF_FOVY_DEG, metavar="F",
                   help=f"vertical field of view of the barrel camera, deg (full angle; default {MJCF_FOVY_DEG:g}, "
                        "twice the sentry's 1.1 deg half field)")
    add_json(p)
    p.set_defaults(func=cmd_mjcf)


def _deg(v: Any) -> list:
    return [float(x) for x in np.degrees(np.asarray(v, dtype=np.float64)).ravel()]


def cmd_feasible(args: argparse.Namespace) -> tuple[dict, list[str]]:
    """``parawrist feasible``: ``(json_object, human_lines)``."""
    design = load_design(args.design)
    margin = args.margin_mm * 1e-3
    q = np.radians(np.asarray(args.angles_deg, dtype=np.float64))
    half = 0.5 * (design.stroke[1] - design.stroke[0])
    if not 0.0 <= margin < half:
        raise ValueError(f"--margin-mm: must lie in [0, {1e3 * half:g}) mm (half the stroke), got {args.margin_mm:g}")
    lo, hi = design.stroke[0] + margin, design.stroke[1] - margin  # shrunk at both ends, as in the safe set
    f = feasible(design, q)
    legs = ik(design, q)
    stroke_ok = bool(np.all((legs >= lo) & (legs <= hi)))
    ok = stroke_ok and bool(f.joint_angle) and bool(f.collision)
    alpha = joint_angles(design, q)  # (3, 2): base, platform
    beta = np.asarray(design.beta)
    stroke_margin = np.minimum(legs - lo, hi - legs)
    angle_margin = beta[None, :] - alpha
    holds = {"stroke": stroke_ok, "joint_angle": bool(f.joint_angle), "collision": bool(f.collision)}
    failing = [k for k, v in holds.items() if not v]
    out = {
        "design": design.name,
        "angles_deg": list(args.angles_deg),
        "ok": ok,
        **holds,
        "margin_m": margin,
        "failing": failing,
        "legs": legs,
        "stroke_limits": [lo, hi],
        "stroke_margin_m": stroke_margin,
        "joint_angles_deg": {"base": _deg(alpha[:, 0]), "platform": _deg(alpha[:, 1])},
        "joint_angle_limits_deg": {"base": math.degrees(beta[0]), "platform": math.degrees(beta[1])},
        "joint_angle_margin_deg": float(np.degrees(angle_margin.min())),
        "clearance_m": float(f.clearance),
    }
    word = "feasible" if ok else "NOT feasible: " + ", ".join(k.replace("_", " ") for k in failing) + " fail"
    lines = [
        f"{design.name} at [{', '.join(f'{v:g}' for v in args.angles_deg)}] deg: {word}",
        "  legs (m): " + " ".join(f"{v:.6f}" for v in legs) + f"; stroke [{lo:.4f}, {hi:.4f}] m, "
        f"margin {1e3 * stroke_margin.min():+.3f} mm",
        f"  joint angles: largest {np.degrees(alpha.max()):.2f} deg, margin {out['joint_angle_margin_deg']:+.2f} deg",
        f"  clearance between tubes and mast: {1e3 * out['clearance_m']:+.3f} mm",
    ]
    return out, lines


def read_legs_csv(path: str) -> tuple[np.ndarray | None, np.ndarray]:
    """A leg-sensor CSV: ``(t (n,) s or None, legs (n, 3) m)``.

    The header names the columns: ``d1, d2, d3`` and optionally ``t`` (any order); every value finite,
    ``t`` strictly increasing, at least one row (:func:`parawrist._io.read_number_csv`, as track files).
    ``ValueError`` naming the file and the row.
    """
    col, _ = read_number_csv(path, f"--legs-csv {path!r}", columns=("t", "d1", "d2", "d3"),
                             required=("d1", "d2", "d3"), min_rows=1,
                             columns_hint="the columns are d1, d2, d3 (m) and optionally t (s)",
                             empty_hint="a header row d1,d2,d3 (optionally t) and at least one row",
                             rows_hint="a recording needs at least one")
    if col["d1"].size > MAX_LEG_ROWS:
        raise ValueError(f"--legs-csv: {path!r} has more than {MAX_LEG_ROWS} rows")
    legs = np.ascontiguousarray(np.stack([col["d1"], col["d2"], col["d3"]], axis=-1))
    return (col["t"].copy() if "t" in col else None), legs


def cmd_fk_track(args: argparse.Namespace) -> tuple[dict, list[str]]:
    """``parawrist fk-track``: ``(json_object, human_lines)``."""
    design = load_design(args.design)
    t, legs = read_legs_csv(args.legs_csv)
    prev = None if args.prev_deg is None else np.radians(np.asarray(args.prev_deg, dtype=np.float64))
    res = fk_track(design, legs, np.radians(np.asarray(args.guess_deg, dtype=np.float64)), q_prev=prev)
    q = np.asarray(res.q)
    conv = np.asarray(res.converged, dtype=bool)
    amb = np.asarray(res.ambiguous, dtype=bool)
    files = []
    if args.out is not None:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["t" if t is not None else "sample", "roll", "pitch", "yaw", "converged", "ambiguous"])
        for k in range(q.shape[0]):
            w.writerow([repr(float(t[k])) if t is not None else k, *(repr(float(v)) for v in q[k]),
                        int(conv[k]), int(amb[k])])
        with atomic_open(args.out, "w", encoding="utf-8") as fh:
            fh.write(buf.getvalue())
        files.append(os.path.abspath(args.out))
    first_bad = int(np.argmin(conv)) if not conv.all() else None
    start, end = _deg(q[0]), _deg(q[-1])
    out: dict[str, Any] = {
        "design": design.name,
        "samples": int(q.shape[0]),
        "converged": bool(conv.all()),
        "first_unconverged": first_bad,
        "ambiguous_steps": int(amb.sum()),
        "ambiguous_first": [int(i) for i in np.flatnonzero(amb)[:20]],
        "start_deg": start,
        "end_deg": end,
        "files": files,
    }
    lines = [f"{design.name}: tracked {q.shape[0]} samples; "
             + ("all converged" if conv.all() else f"NOT converged from sample {first_bad}")
             + f"; {out['ambiguous_steps']} ambiguous step(s) (another assembly mode within reach)",
             "  start [" + ", ".join(f"{v:+.4f}" for v in start) + "] deg, end ["
             + ", ".join(f"{v:+.4f}" for v in end) + "] deg"]
    if files:
        lines.append(f"  wrote {files[0]}")
    return out, lines


def cmd_mjcf(args: argparse.Namespace) -> tuple[dict, list[str]]:
    """``parawrist mjcf``: ``(json_object, human_lines)``; the JSON's ``model`` says what the model holds."""
    design = load_design(args.design)
    timestep, fov = float(args.timestep), float(args.fov_deg)
    if not MJCF_MIN_TIMESTEP <= timestep <= MJCF_MAX_TIMESTEP:
        raise ValueError(f"--timestep: must be in [{MJCF_MIN_TIMESTEP:g}, {MJCF_MAX_TIMESTEP:g}] s, got {timestep:g}")
    if not 0.0 < fov <= MJCF_MAX_FOVY_DEG:
        raise ValueError(f"--fov-deg: must be in (0, {MJCF_MAX_FOVY_DEG:g}] deg (a camera's full field), got {fov:g}")
    xml = to_mjcf(design, timestep=timestep, fovy_deg=fov)
    d0 = design.home_leg_length
    model = {
        "timestep_s": timestep,
        "gravity_m_s2": [float(g) for g in design.gravity],
        "gravity_frame": "base",
        "stroke_limits": {"leg_length_m": [float(x) for x in design.stroke],
                          "slide_range_m": [float(x) - d0 for x in design.stroke],
                          "slide_qpos": "leg length - home leg length (m)",
                          "home_leg_length_m": d0},
        "sensors": mjcf_sensor_names(),
        "camera": {"name": "barrel", "body": "platform", "axis": "platform u (the barrel), through P",
                   "fovy_deg": fov},
    }
    if args.check:
        try:
            import mujoco
        except ImportError:
            raise ValueError(f"--check: {MUJOCO_HINT}") from None
        m = mujoco.MjModel.from_xml_string(xml)
        check: dict | None = {"mujoco": mujoco.__version__, "nq": int(m.nq), "nv": int(m.nv),
                              "nbody": int(m.nbody), "nu": int(m.nu), "nsensor": int(m.nsensor),
                              "ncam": int(m.ncam), "timestep_s": float(m.opt.timestep),
                              "gravity_m_s2": [float(g) for g in m.opt.gravity],
                              "limited_slides": int(sum(int(m.jnt_limited[j]) for j in range(m.njnt)
                                                        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE))}
    else:
        check = None
    with atomic_open(args.out, "w", encoding="utf-8") as fh:
        fh.write(xml)
    path = os.path.abspath(args.out)
    out = {"design": design.name, "file": path, "bytes": len(xml.encode()), "model": model, "check": check,
           "files": [path]}
    lo, hi = design.stroke
    lines = [f"{design.name}: wrote {path} ({out['bytes']} bytes)",
             f"  step {timestep:g} s; gravity ({', '.join(f'{g:g}' for g in design.gravity)}) m/s^2 in the base frame; "
             f"legs limited to the stroke [{lo:g}, {hi:g}] m",
             f"  sensors: {', '.join(mjcf_sensor_names())}",
             f"  camera 'barrel' on the platform along u, vertical field {fov:g} deg"]
    if check is not None:
        lines.append(f"  loaded by MuJoCo {check['mujoco']}: {check['nbody']} bodies, nq {check['nq']}, "
                     f"nu {check['nu']}, {check['nsensor']} sensors, {check['ncam']} camera")
    else:
        lines.append("  open it with MuJoCo (pip install 'parawrist[mujoco]'; python -m mujoco.viewer --mjcf FILE)")
    return out, lines
