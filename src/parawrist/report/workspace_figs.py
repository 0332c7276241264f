"""Workspace figures (paper §5 / Fig. 4): 3-D Euler-angle view, pointing map, preset comparison.

The only workspace code that imports matplotlib.  It draws on
:class:`matplotlib.figure.Figure` objects with the Agg canvas directly (no
``pyplot``, no global backend switch), so importing this module never changes
how the caller's own plots behave.  Every function takes result objects
(:class:`~parawrist.workspace.maps.WorkspaceMap`, metrics dicts), writes PNG
(dpi 150; SVG too on request) atomically -- to a temporary name in the target
directory, then :func:`os.replace` -- and returns the written paths.

Angles are shown in degrees (the figures are reports); the maps hold radians.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import Any

import matplotlib as mpl
import numpy as np
import numpy.typing as npt
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the "3d" projection)

from .._io import atomic_open
from ..kinematics.jacobian import dexterity
from ..workspace.maps import WorkspaceMap

__all__ = ["workspace_3d_figure", "pointing_figure", "comparison_figure", "boundary_mask", "save_figure", "DPI"]

#: Resolution of every PNG, dots per inch.
DPI = 150
#: Salt of the SVG element ids (matplotlib draws a random one otherwise, so two runs would differ).
SVG_HASH_SALT = "parawrist"
#: Colour map of the dexterity (inverse condition number, 0 = singular).
DEX_CMAP = "viridis"
#: Colour map of the roll freedom of a pointing direction.
ROLL_CMAP = "magma"


# ---------------------------------------------------------------------------- writing
def save_figure(fig: Figure, path: str | os.PathLike, *, svg: bool = False) -> list[str]:
    """Write ``fig`` to ``path`` (PNG, dpi :data:`DPI`) and, with ``svg``, next to it as SVG; atomically.

    The same figure gives the same bytes: no date in the SVG, and its element ids from a fixed
    salt (:data:`SVG_HASH_SALT`).  Returns the written paths.
    """
    path = os.fspath(path)
    root, ext = os.path.splitext(path)
    if ext.lower() != ".png":
        path = root + ".png" if ext else path + ".png"
        root = os.path.splitext(path)[0]
    targets = [(path, "png")] + ([(root + ".svg", "svg")] if svg else [])
    FigureCanvasAgg(fig)  # make sure the figure has an Agg canvas
    written = []
    for target, fmt in targets:
        os.makedirs(os.path.dirname(os.path.abspath(target)), exist_ok=True)
        with atomic_open(target, "wb") as fh, mpl.rc_context({"svg.hashsalt": SVG_HASH_SALT}):
            fig.savefig(fh, format=fmt, dpi=DPI, bbox_inches="tight",
                        metadata={"Date": None} if fmt == "svg" else None)
        written.append(target)
    return written


# ---------------------------------------------------------------------------- data helpers
def boundary_mask(wmap: WorkspaceMap) -> npt.NDArray[np.bool_]:
    """Reachable nodes with at least one face neighbour outside the workspace (roll / yaw wrap)."""
    r = wmap.reachable
    inner = r.copy()
    wrap_r, wrap_y = wmap.grid.periodic
    for ax, wrap in ((0, wrap_r), (1, False), (2, wrap_y)):
        for shift in (1, -1):
            nb = np.roll(r, shift, axis=ax)
            if not wrap:  # nodes at the open end have no neighbour: they are boundary
                idx: list[slice | int] = [slice(None)] * 3
                idx[ax] = 0 if shift == 1 else -1
                nb[tuple(idx)] = False
            inner &= nb
    return r & ~inner


def _subsample(pts: np.ndarray, max_points: int, seed: int) -> np.ndarray:
    if pts.shape[0] <= max_points:
        return pts
    rng = np.random.default_rng(seed)
    return pts[np.sort(rng.choice(pts.shape[0], size=max_points, replace=False))]


def _roll_freedom_deg(wmap: WorkspaceMap) -> np.ndarray:
    """(pitch, yaw): total roll (deg) over which the barrel direction is reached; NaN where never."""
    n = wmap.reachable.sum(axis=0).astype(float) * math.degrees(wmap.grid.step)
    n[n == 0] = np.nan
    return n


def _edges(v: np.ndarray, step: float) -> np.ndarray:
    return np.concatenate([v - step / 2, [v[-1] + step / 2]])


def _title(wmap: WorkspaceMap, metrics: Mapping | None) -> str:
    name = wmap.design.name
    if metrics is None:
        return f"{name}: reachable {wmap.reachable_fraction:.4f} of the box"
    return (f"{name}\nreachable {metrics['reachable_fraction']:.4f}, Haar {metrics['haar_fraction']:.4f}, "
            f"pointing {metrics['pointing_coverage']:.2f} sr\n"
            f"D roll/pitch/yaw {math.degrees(metrics['D_roll']):.0f}/{math.degrees(metrics['D_pitch']):.0f}/"
            f"{math.degrees(metrics['D_yaw']):.0f} deg")


# ---------------------------------------------------------------------------- panels
def _panel_3d(fig, spec, wmap: WorkspaceMap, *, max_points: int, seed: int, limits=None, norm=(0.0, None)):
    ax = fig.add_subplot(spec, projection="3d")
    pts = _subsample(wmap.grid.points(boundary_mask(wmap)), max_points, seed)
    dex = dexterity(wmap.design, pts) if pts.size else np.zeros(0)
    deg = np.degrees(pts)
    vmax = norm[1] if norm[1] is not None else (float(dex.max()) if dex.size else 1.0)
    sc = ax.scatter(deg[:, 0], deg[:, 1], deg[:, 2], c=dex, cmap=DEX_CMAP, vmin=norm[0], vmax=vmax,
                    s=2.0, alpha=0.6, linewidths=0, depthshade=False, rasterized=True)
    home = ax.scatter([0], [0], [0], marker="*", s=120, c="red", edgecolors="k", linewidths=0.5,
                      label="home (0, 0, 0)", depthshade=False)
    ax.set_xlabel("roll (deg)")
    ax.set_ylabel("pitch (deg)")
    ax.set_zlabel("yaw (deg)")
    if limits is not None:
        ax.set_xlim(*limits[0])
        ax.set_ylim(*limits[1])
        ax.set_zlim(*limits[2])
    ax.legend(handles=[home], loc="upper left", fontsize=7, frameon=False)
    ax.view_init(elev=22, azim=-55)
    ax.tick_params(labelsize=7)
    return ax, sc


def _panel_pointing_rect(fig, spec, wmap: WorkspaceMap, *, vmax=None):
    ax = fig.add_subplot(spec)
    g = wmap.grid
    val = _roll_freedom_deg(wmap)
    # elevation = -pitch, as in the sphere of pointing_figure (u_z = -sin(pitch)): one sign everywhere
    pc = ax.pcolormesh(np.degrees(_edges(g.yaw, g.step)), -np.degrees(_edges(g.pitch, g.step)), val,
                       cmap=ROLL_CMAP, vmin=0.0, vmax=vmax, shading="flat", rasterized=True)
    ax.plot([0], [0], marker="*", ms=10, color="cyan", mec="k", mew=0.5, ls="none", label="home")
    ax.set_xlabel("azimuth = yaw (deg)")
    ax.set_ylabel("elevation = -pitch (deg)")
    ax.set_xlim(-180, 180)
    ax.set_ylim(-90, 90)
    ax.set_xticks(np.arange(-180, 181, 60))
    ax.set_yticks(np.arange(-90, 91, 30))
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.set_aspect("equal")
    ax.legend(loc="lower left", fontsize=7)
    return ax, pc


# ---------------------------------------------------------------------------- figures
def _panel_projection(ax: Any, wmap: WorkspaceMap, pair: tuple[int, int]) -> Any:
    """The reachable set projected on two Euler angles: the colour is the share of the third angle's
    grid that is reachable there (0 = none, white)."""
    g = wmap.grid
    axes = (g.roll, g.pitch, g.yaw)
    names = ("roll", "pitch", "yaw")
    other = ({0, 1, 2} - set(pair)).pop()
    share = wmap.reachable.mean(axis=other)  # the remaining two axes, in increasing order
    if pair[0] > pair[1]:
        share = share.T
    share = np.where(share > 0, share, np.nan)
    i, j = pair
    pc = ax.pcolormesh(np.degrees(_edges(axes[i], g.step)), np.degrees(_edges(axes[j], g.step)), share.T,
                       cmap=DEX_CMAP, vmin=0.0, shading="flat", rasterized=True)
    ax.plot([0], [0], marker="*", ms=11, color="red", mec="k", mew=0.5, ls="none", label="home (0, 0, 0)")
    ax.set_xlabel(f"{names[i]} (deg)")
    ax.set_ylabel(f"{names[j]} (deg)")
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.tick_params(labelsize=7)
    ax.set_title(f"{names[i]} x {names[j]}: share of {names[other]} reachable", fontsize=8.5)
    return pc


def workspace_3d_figure(wmap: WorkspaceMap, path: str | os.PathLike, *, metrics: Mapping | None = None,
                        max_points: int = 25000, seed: int = 0, svg: bool = False) -> list[str]:
    """Fig. 4's workspace in Euler angles, readable: its three projections and a 3-D view of its boundary.

    Three panels project the home-connected reachable set on (roll, pitch), (yaw, pitch) and (roll, yaw);
    each cell's colour is the share of the third angle that is reachable there, so the extent and the
    thickness of the set read directly.  A fourth panel shows the boundary nodes in 3-D (a seeded
    subsample of at most ``max_points``) coloured by the dexterity (inverse condition number of J).

    Parameters
    ----------
    wmap : WorkspaceMap
    path : path-like
        PNG file to write (``.png`` is appended when missing).
    metrics : dict, optional
        :func:`~parawrist.workspace.metrics.workspace_metrics` of the map, for the title.
    max_points : int
    seed : int
        Seed of the subsample.
    svg : bool
        Also write an SVG next to the PNG.

    Returns
    -------
    list of str
        The written paths.
    """
    fig = Figure(figsize=(13.0, 4.4))
    gs = fig.add_gridspec(1, 5, width_ratios=[1.0, 1.0, 1.0, 0.05, 1.15], wspace=0.35, left=0.05, right=0.97,
                          top=0.78, bottom=0.14)
    pc = None
    for k, pair in enumerate(((0, 1), (2, 1), (0, 2))):
        ax = fig.add_subplot(gs[0, k])
        pc = _panel_projection(ax, wmap, pair)
        if k == 0:
            ax.legend(loc="lower left", fontsize=7)
    assert pc is not None
    cb = fig.colorbar(pc, cax=fig.add_subplot(gs[0, 3]))
    cb.set_label("share of the third angle reachable (1)", fontsize=8)
    ax3, sc = _panel_3d(fig, gs[0, 4], wmap, max_points=max_points, seed=seed)
    ax3.set_title("boundary in 3-D, coloured by dexterity", fontsize=8.5)
    fig.suptitle(_title(wmap, metrics).replace("\n", "; ") + f"; {math.degrees(wmap.grid.step):.3g} deg grid",
                 fontsize=10)
    return save_figure(fig, path, svg=svg)


def pointing_figure(wmap: WorkspaceMap, path: str | os.PathLike, *, projection: str = "mollweide",
                    svg: bool = False) -> list[str]:
    """Pointing-coverage map: the barrel directions ``u = R e_x`` the wrist reaches.

    A direction depends on pitch and yaw only; its colour is the roll freedom, the
    total roll (deg) over which it is reached.  ``projection="mollweide"`` draws the
    sphere of directions (longitude = yaw, latitude = elevation = -pitch, since
    ``u_z = -sin(pitch)``, in the base frame with z towards the platform);
    ``"rect"`` draws the pitch-yaw plane.

    Returns
    -------
    list of str
        The written paths.
    """
    if projection not in ("mollweide", "rect"):
        raise ValueError(f"projection: 'mollweide' or 'rect', got {projection!r}")
    g = wmap.grid
    val = _roll_freedom_deg(wmap)
    cov = wmap.pointing_coverage
    title = (f"{wmap.design.name}: reachable barrel directions u = R e_x\n"
             f"coverage {cov:.3f} sr = {cov / (4 * math.pi):.3f} of the sphere, "
             f"{math.degrees(g.step):.3g} deg grid")
    if projection == "rect":
        fig = Figure(figsize=(8.0, 4.6))
        ax, pc = _panel_pointing_rect(fig, 111, wmap)
    else:
        fig = Figure(figsize=(8.5, 4.8))
        ax = fig.add_subplot(111, projection="mollweide")
        lon = _edges(g.yaw, g.step)
        lat = -_edges(g.pitch, g.step)  # elevation of u
        lon = np.clip(lon, -math.pi, math.pi)
        lat = np.clip(lat, -math.pi / 2, math.pi / 2)
        pc = ax.pcolormesh(lon, lat, val, cmap=ROLL_CMAP, vmin=0.0, shading="flat", rasterized=True)
        ax.plot([0], [0], marker="*", ms=10, color="cyan", mec="k", mew=0.5, ls="none", label="home (u = x)")
        ax.set_xlabel("azimuth = yaw (deg)")
        ax.set_ylabel("elevation = -pitch (deg)")
        ax.grid(True, lw=0.3, alpha=0.6)
        ax.tick_params(labelsize=7)
        ax.legend(loc="lower left", fontsize=7, bbox_to_anchor=(0.0, -0.05))
    ax.set_title(title, fontsize=9)
    cb = fig.colorbar(pc, ax=ax, shrink=0.8, pad=0.04)
    cb.set_label("roll freedom (deg)")
    return save_figure(fig, path, svg=svg)


def comparison_figure(maps: Mapping[str, WorkspaceMap], path: str | os.PathLike, *,
                      metrics: Mapping[str, Mapping] | None = None, max_points: int = 15000, seed: int = 0,
                      svg: bool = False) -> list[str]:
    """Designs side by side (the paper's §5 comparison): 3-D boundary view above, pointing map below.

    Parameters
    ----------
    maps : mapping name -> WorkspaceMap
        Usually ``compare_designs(..., keep_maps=True)["maps"]``.
    path : path-like
    metrics : mapping name -> metrics dict, optional
        ``compare_designs(...)["metrics"]``, for the panel titles.
    max_points, seed, svg : see :func:`workspace_3d_figure`.

    Both rows share their axes limits and colour scales, so the panels compare directly.

    Returns
    -------
    list of str
    """
    maps = dict(maps)
    if not maps:
        raise ValueError("maps: need at least one workspace map")
    n = len(maps)
    # Common limits (deg) of the 3-D views and a common colour scale.
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for m in maps.values():
        pts = np.degrees(m.grid.points(m.reachable))
        lo = np.minimum(lo, pts.min(axis=0))
        hi = np.maximum(hi, pts.max(axis=0))
    limits = [(float(a) - 5, float(b) + 5) for a, b in zip(lo, hi)]
    roll_max = max(float(np.nanmax(_roll_freedom_deg(m))) for m in maps.values())

    fig = Figure(figsize=(5.0 * n + 0.8, 8.6))
    gs = fig.add_gridspec(2, n + 1, width_ratios=[1.0] * n + [0.04], height_ratios=[1.3, 1.0],
                          hspace=0.12, wspace=0.22, left=0.04, right=0.93, top=0.88, bottom=0.07)
    sc = pc = None
    for j, (name, m) in enumerate(maps.items()):
        mt = None if metrics is None else metrics.get(name)
        ax, sc = _panel_3d(fig, gs[0, j], m, max_points=max_points, seed=seed, limits=limits, norm=(0.0, 1.0))
        ax.set_title(_title(m, mt), fontsize=8.5)
        ax2, pc = _panel_pointing_rect(fig, gs[1, j], m, vmax=roll_max)
        ax2.set_title(f"{name}: barrel directions (yaw, elevation = -pitch)", fontsize=8.5)
    assert sc is not None and pc is not None  # maps is not empty
    cax1 = fig.add_subplot(gs[0, n])
    cb = fig.colorbar(sc, cax=cax1)
    cb.set_label("dexterity sigma_min / sigma_max (1)")
    cax2 = fig.add_subplot(gs[1, n])
    cb2 = fig.colorbar(pc, cax=cax2)
    cb2.set_label("roll freedom (deg)")
    step_deg = math.degrees(next(iter(maps.values())).grid.step)
    fig.suptitle(f"Workspace comparison (paper §5, Fig. 4), {step_deg:.3g} deg grid; top: workspace boundary "
                 "in Euler angles, bottom: reachable barrel directions", fontsize=10)
    return save_figure(fig, path, svg=svg)
