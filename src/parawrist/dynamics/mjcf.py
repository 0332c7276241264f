"""MJCF export: the closed chain as a MuJoCo model, with the same bodies as :mod:`.bodies`.

Tree: the platform hangs from the world on a ball joint at P; each leg is a
cylinder body on a ball joint at A_i (its local z along the leg at home) with
the piston as a child body on a slide joint along z (``qpos = d_i - d_home``);
the loops are closed by ``equality/connect`` between each piston's end and the
platform at B_i, and a motor drives each slide (force in N, positive
extending).  Contacts are off (the collision check of the workspace module is
the project's model of interference).  MuJoCo is an optional dependency:
this module writes text and imports nothing from it.

MuJoCo's equality constraints are soft; ``solref``/``solimp`` default to a
stiff setting (time constant 2 physics steps, impedance 0.9999) so that the
closed loop is held to about 1e-4 of the constraint force.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from ..design import Design, as_design
from ..tolerances import MAX_RATE, MJCF_MAX_TIMESTEP, MJCF_MIN_TIMESTEP
from ._checks import number, vectors
from .bodies import MassModel, bodies_arg, mass_model

__all__ = ["to_mjcf", "mujoco_state", "leg_frame_rotation", "quat_wxyz", "MJCF_TIMESTEP", "MJCF_FOVY_DEG",
           "MJCF_MAX_FOVY_DEG", "mjcf_sensor_names"]

#: Default physics step of the export, s: the simulation's (``Scenario.physics_dt`` = ``control_dt`` = 1 ms), so a
#: MuJoCo run steps as the project's closed loop does.
MJCF_TIMESTEP = 1e-3
#: Default vertical field of view of the barrel camera, deg: twice the sentry's half field of view
#: (``sentry.scenario.FOV_HALF_ANGLE_DEG`` = 1.1 deg, the 30x zoom camera of the acquisition metric).
MJCF_FOVY_DEG = 2 * 1.1
#: Largest camera field of view MuJoCo can render, deg (a pinhole's field is below 180 deg).
MJCF_MAX_FOVY_DEG = 179.0


def mjcf_sensor_names() -> list[str]:
    """Names of the exported model's sensors, in ``sensordata`` order (each one number but the quaternion (4)
    and the gyro (3))."""
    names = [f"leg{i}_{k}" for k in ("length", "extension", "velocity", "force") for i in (1, 2, 3)]
    return names + ["platform_quat", "platform_gyro"]


def _fmt(v) -> str:
    return " ".join(f"{float(x):.17g}" for x in np.ravel(v))


def quat_wxyz(R: npt.ArrayLike) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix (MuJoCo's order), ``(..., 3, 3) -> (..., 4)``."""
    qx = Rotation.from_matrix(np.asarray(R)).as_quat()  # (x, y, z, w)
    return np.concatenate([qx[..., 3:], qx[..., :3]], axis=-1)


def leg_frame_rotation(s: npt.ArrayLike) -> np.ndarray:
    """The rotation that takes the z axis onto the unit vector ``s`` with no spin (shortest arc), (3,) -> (3, 3)."""
    s = np.asarray(s, dtype=np.float64)
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, s)
    c = float(z @ s)
    if np.linalg.norm(v) < 1e-15:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1.0 + c)


_INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")


def _numbers(name: str, v: object, n: int) -> tuple[float, ...]:
    """``v`` as ``n`` finite real numbers (MuJoCo reads exactly ``n``); else ``ValueError`` naming ``name``."""
    if isinstance(v, (str, bytes)) or not isinstance(v, Sequence | np.ndarray) or len(v) != n:
        raise ValueError(f"{name}: expected {n} numbers, got {v!r}")
    return tuple(number(name, x) for x in v)


def to_mjcf(design: Design, *, bodies: MassModel | None = None, timestep: float = MJCF_TIMESTEP,
            solref: tuple[float, float] | None = None, solimp: tuple = (0.9999, 0.9999, 0.001, 0.5, 2),
            integrator: str = "RK4", fovy_deg: float = MJCF_FOVY_DEG) -> str:
    """MJCF XML text of the wrist, loadable by ``mujoco.MjModel.from_xml_string``.

    Parameters
    ----------
    design : Design
    bodies : MassModel, optional
        Default: :func:`mass_model` of the design (its ``gravity`` is the model's: the design's, base frame).
    timestep : float, s
        Physics step, default :data:`MJCF_TIMESTEP` (1 ms, the simulation's); in ``[1e-9, 1]`` s
        (:data:`~parawrist.tolerances.MJCF_MIN_TIMESTEP`, ``MJCF_MAX_TIMESTEP``).
    solref : (timeconst s, dampratio), optional
        Reference of the loop closures and the stroke limits, two finite numbers; default ``(2 * timestep, 1)``.
    solimp : tuple
        Impedance of the loop closures and the stroke limits (MuJoCo's five numbers, finite).
    integrator : str
        MuJoCo integrator name (``"RK4"``, ``"Euler"``, ``"implicit"``, ``"implicitfast"``).
    fovy_deg : float, deg
        Vertical field of view of the camera ``barrel`` (full angle, MuJoCo's ``fovy``), in ``(0, 179]`` deg;
        default :data:`MJCF_FOVY_DEG` (2.2 deg, twice the sentry's 1.1 deg half field).

    Returns
    -------
    xml : str
        Bodies ``platform``, ``cylinder1..3``, ``piston1..3``; joints ``center``,
        ``base1..3`` (ball), ``slide1..3`` (``qpos = d_i - d_home``, m, limited to the stroke);
        motors ``leg1..3``; tendons ``leg1..3`` (A_i to B_i); sites ``A1..3``, ``B1..3``, ``barrel``,
        ``imu``; camera ``barrel``; the sensors of :func:`mjcf_sensor_names`.
        At ``qpos0`` the wrist is at home, assembled.
    """
    design = as_design(design)
    timestep = number("timestep", timestep, positive=True, hi=MJCF_MAX_TIMESTEP, unit="s")
    if timestep < MJCF_MIN_TIMESTEP:
        raise ValueError(f"timestep: must be >= {MJCF_MIN_TIMESTEP:g} s, got {timestep:g}")
    if not isinstance(integrator, str) or integrator not in _INTEGRATORS:
        raise ValueError(f"integrator: unknown {integrator!r}; choose one of {_INTEGRATORS}")
    fovy_deg = number("fovy_deg", fovy_deg, positive=True, hi=MJCF_MAX_FOVY_DEG, unit="deg")
    bm = mass_model(design) if bodies is None else bodies_arg(bodies)
    assert bm is not None
    ref = (2.0 * timestep, 1.0) if solref is None else _numbers("solref", solref, 2)
    imp = _numbers("solimp", solimp, 5)
    d0 = design.home_leg_length
    root = ET.Element("mujoco", model=f"parawrist-{design.name}")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    opt = ET.SubElement(root, "option", timestep=f"{timestep:.17g}", gravity=_fmt(bm.gravity), integrator=integrator)
    ET.SubElement(opt, "flag", contact="disable")
    world = ET.SubElement(root, "worldbody")
    # Platform: inertia about its centre of mass (MuJoCo's convention), from the inertia about P.
    c = np.array(bm.platform_com)
    I_c = bm.platform_inertia_matrix - bm.platform_mass * (c @ c * np.eye(3) - np.outer(c, c))
    plat = ET.SubElement(world, "body", name="platform", pos=_fmt(design.p))
    ET.SubElement(plat, "joint", name="center", type="ball", damping="0", armature="0")
    ET.SubElement(plat, "inertial", pos=_fmt(c), mass=f"{bm.platform_mass:.17g}",
                  fullinertia=_fmt([I_c[0, 0], I_c[1, 1], I_c[2, 2], I_c[0, 1], I_c[0, 2], I_c[1, 2]]))
    ET.SubElement(plat, "geom", type="cylinder", size=_fmt([design.rp, design.platform_thickness / 2]),
                  rgba="0.6 0.6 0.7 1", mass="0")
    ET.SubElement(plat, "geom", type="sphere", pos=_fmt(design.payload_com), size="0.02", rgba="0.9 0.3 0.2 1",
                  mass="0")
    ET.SubElement(plat, "site", name="barrel", pos="0 0 0", zaxis="1 0 0", size="0.005 0.1", type="cylinder")
    ET.SubElement(plat, "site", name="imu", pos="0 0 0", size="0.004")
    # The barrel camera at P: MuJoCo looks along the camera's -z with image x right and y up, so x = v, y = -w
    # (image down along w) and -z = u (the barrel), CONVENTIONS "Camera".
    ET.SubElement(plat, "camera", name="barrel", mode="fixed", pos="0 0 0", xyaxes="0 1 0 0 0 -1",
                  fovy=f"{fovy_deg:.17g}")
    for i in range(3):
        ET.SubElement(plat, "site", name=f"B{i + 1}", pos=_fmt(design.b[i]), size="0.006")
    ET.SubElement(world, "geom", name="mast", type="capsule", fromto=_fmt([0, 0, 0, 0, 0, design.h]),
                  size=f"{design.mast_radius:.17g}", rgba="0.3 0.3 0.3 1", mass="0")
    eq = ET.SubElement(root, "equality")
    tendon = ET.SubElement(root, "tendon")
    act = ET.SubElement(root, "actuator")
    sens = ET.SubElement(root, "sensor")
    cyl, pis = bm.cylinder, bm.piston
    lo, hi = (float(x) - d0 for x in design.stroke)
    for i in range(3):
        L0 = design.p + design.b[i] - design.a[i]
        s0 = L0 / np.linalg.norm(L0)
        q0 = quat_wxyz(leg_frame_rotation(s0))
        cb = ET.SubElement(world, "body", name=f"cylinder{i + 1}", pos=_fmt(design.a[i]), quat=_fmt(q0))
        ET.SubElement(cb, "joint", name=f"base{i + 1}", type="ball", damping="0", armature="0")
        ET.SubElement(world, "site", name=f"A{i + 1}", pos=_fmt(design.a[i]), size="0.006")
        ET.SubElement(cb, "inertial", pos=_fmt([0, 0, bm.cylinder_com]), mass=f"{cyl.mass:.17g}",
                      diaginertia=_fmt([cyl.inertia_transverse, cyl.inertia_transverse, cyl.inertia_axial]))
        ET.SubElement(cb, "geom", type="cylinder", fromto=_fmt([0, 0, 0, 0, 0, design.cylinder_length]),
                      size=f"{design.cylinder_outer_radius:.17g}", rgba="0.7 0.7 0.75 1", mass="0")
        pb = ET.SubElement(cb, "body", name=f"piston{i + 1}")
        # qpos = d_i - d_home (the extension from home), so the stroke [d_min, d_max] is range [d_min, d_max] - d_home
        pb.append(ET.Comment(f" slide{i + 1}: qpos = leg length - home {d0:.6g} m; range = the stroke "
                             f"[{design.stroke[0]:g}, {design.stroke[1]:g}] m - home "))
        ET.SubElement(pb, "joint", name=f"slide{i + 1}", type="slide", axis="0 0 1", damping="0", armature="0",
                      limited="true", range=_fmt([lo, hi]), solreflimit=_fmt(ref), solimplimit=_fmt(imp))
        ET.SubElement(pb, "inertial", pos=_fmt([0, 0, d0 - bm.piston_com_from_b]), mass=f"{pis.mass:.17g}",
                      diaginertia=_fmt([pis.inertia_transverse, pis.inertia_transverse, pis.inertia_axial]))
        ET.SubElement(pb, "geom", type="cylinder", fromto=_fmt([0, 0, d0 - design.piston_length, 0, 0, d0]),
                      size=f"{design.piston_outer_radius:.17g}", rgba="0.85 0.6 0.2 1", mass="0")
        ET.SubElement(eq, "connect", name=f"loop{i + 1}", body1=f"piston{i + 1}", body2="platform",
                      anchor=_fmt([0, 0, d0]), solref=_fmt(ref), solimp=_fmt(imp))
        ET.SubElement(act, "motor", name=f"leg{i + 1}", joint=f"slide{i + 1}", gear="1",
                      ctrlrange=_fmt([-design.max_force, design.max_force]))
        spatial = ET.SubElement(tendon, "spatial", name=f"leg{i + 1}", width="0.002")
        ET.SubElement(spatial, "site", site=f"A{i + 1}")
        ET.SubElement(spatial, "site", site=f"B{i + 1}")
    sens.append(ET.Comment(" leg{i}_length: leg length d_i = |B_i - A_i| (m); leg{i}_extension: slide qpos "
                           "d_i - d_home (m); leg{i}_velocity: dd_i/dt (m/s); leg{i}_force: motor force (N, + extends) "))
    for i in range(1, 4):
        ET.SubElement(sens, "tendonpos", name=f"leg{i}_length", tendon=f"leg{i}")
    for i in range(1, 4):
        ET.SubElement(sens, "jointpos", name=f"leg{i}_extension", joint=f"slide{i}")
    for i in range(1, 4):
        ET.SubElement(sens, "jointvel", name=f"leg{i}_velocity", joint=f"slide{i}")
    for i in range(1, 4):
        ET.SubElement(sens, "actuatorfrc", name=f"leg{i}_force", actuator=f"leg{i}")
    sens.append(ET.Comment(" platform_quat: platform orientation in the base frame (w, x, y, z); platform_gyro: "
                           "its angular velocity in the platform frame (rad/s) "))
    ET.SubElement(sens, "framequat", name="platform_quat", objtype="xbody", objname="platform")
    ET.SubElement(sens, "gyro", name="platform_gyro", site="imu")
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def mujoco_state(design: Design, q: npt.ArrayLike, qd: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo ``qpos`` (19,) and ``qvel`` (15,) of the exported model at Euler state ``(q, qd)``.

    Leg frames take no spin (shortest arc from their home direction), consistent
    with the project's no-spin legs.
    """
    from ..kinematics.inverse import leg_geometry
    from ..rotations import euler_rate_matrix

    design = as_design(design)
    q = vectors(q, "q")
    qd = vectors(qd, "qd", MAX_RATE, "rad/s")
    for name, v in (("q", q), ("qd", qd)):
        if v.shape != (3,):
            raise ValueError(f"{name}: expected shape (3,), got {v.shape}")
    g = leg_geometry(design, q)
    w = euler_rate_matrix(q) @ qd
    qpos = np.zeros(19)
    qvel = np.zeros(15)
    R = g.R
    qpos[0:4] = quat_wxyz(R)
    qvel[0:3] = R.T @ w  # MuJoCo ball-joint velocities are in the child body's frame
    d0 = design.home_leg_length
    for i in range(3):
        L0 = design.p + design.b[i] - design.a[i]
        s0 = L0 / np.linalg.norm(L0)
        R0 = leg_frame_rotation(s0)
        Rl = leg_frame_rotation(g.s[i])  # world orientation of the leg frame
        Rj = R0.T @ Rl
        vB = np.cross(w, g.b[i])
        dd = g.s[i] @ vB
        wl = np.cross(g.s[i], vB) / g.d[i]
        k = 4 + 5 * i
        qpos[k:k + 4] = quat_wxyz(Rj)
        qpos[k + 4] = g.d[i] - d0
        kv = 3 + 4 * i
        qvel[kv:kv + 3] = Rl.T @ wl
        qvel[kv + 3] = dd
    return qpos, qvel

