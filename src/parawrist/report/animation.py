"""An animation of one sentry run: the wrist and the intruder, in real time (an animated GIF).

Two panels per frame, both in the ground map frame (X forward, Y left, Z up; ``docs/conventions.md``):

* left, the wrist hanging under its mount, in 3-D: the base triangle ``A_i``, the mast to the
  rotation centre P, the three legs to the platform joints ``B_i``, the platform, the barrel (the
  platform ``u`` axis, blue) and the line of sight to the target (red, dashed);
* right, the ground map: the track, the intruder (red) with its recent trail, the point where the
  barrel meets the aim-height plane (blue cross), the mount (black triangle) and the camera's field
  of view around the barrel's aim point (blue circle, approximate: a cone of the half field of view
  cut by that plane).

The frames cover a chosen window of the run (``window``, ``--animate-window T0 T1``), or by default the
run's first seconds (the first slew, ``slew_s``) and a window (``turn_s``) around its worst moment: the
largest pointing error after the slew (:func:`animation_frames`); sampled every ``1 / fps`` s of simulated time and played at ``fps`` frames a
second, i.e. in real time.  Drawn with matplotlib (Agg, blitting: the static axes once, the moving
parts per frame) and written as a GIF by Pillow (which ships with matplotlib), atomically.  Drawing only: nothing here computes the run.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable

import numpy as np

from .._io import atomic_open
from ..design import Design
from ..rotations import rotation
from ..sentry.scenario import ScenarioRun

__all__ = ["MAX_FRAMES", "animate_run", "animation_frames"]

#: Colours of the GIF's one palette (anti-aliased lines need a few dozen; fewer colours, a smaller file).
_COLORS = 96
#: The drawing colours (matplotlib's tab10 blue, orange, green, red and greys).
_SWATCHES = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (51, 51, 51), (102, 102, 102),
             (191, 191, 191))
#: Half width of the close-up panel around the intruder, m.
_ZOOM = 1.5


#: At most this many frames in one animation (``--animate-window``): 60 s of run time at 20 frames a second,
#: ~25 MB of GIF and ~90 s of drawing at 96 dpi (the default animation, 6 s, is ~0.5 MB and ~3 s).
MAX_FRAMES = 1200


def animation_frames(run: ScenarioRun, *, fps: float = 20.0, slew_s: float = 3.0, turn_s: float = 3.0,
                     turn_angle_deg: float = 20.0,
                     window: tuple[float, float] | None = None) -> tuple[np.ndarray, list[str]]:
    """Sample indices of the animation and a label per frame.

    With ``window = (t0, t1)`` (s, on the track's clock, i.e. the run's ``t``): every frame from ``t0``
    to ``t1``.  Without it, the worst moment: ``slew_s`` s from the start (the first slew), then
    ``turn_s`` s centred on the instant of the largest pointing error after that (the run's worst
    moment once it has acquired; when it never errs more after the slew, the first turn of the track,
    a heading change of more than ``turn_angle_deg``).  One frame every ``1 / fps`` s of run time.
    Returns ``(idx (m,) int, labels)``.  Raises ValueError when the window is not inside the run,
    ``t0 >= t1`` or it holds more than :data:`MAX_FRAMES` frames.
    """
    if not (fps > 0 and slew_s > 0 and turn_s >= 0):
        raise ValueError("fps, slew_s: must be positive; turn_s: >= 0")
    t = run.t
    if t.size < 2:
        raise ValueError("run: needs at least two samples to animate")
    dt = float(t[1] - t[0])
    step = max(1, int(round(1.0 / (fps * dt))))
    n = t.size
    if window is not None:
        t0, t1 = (float(w) for w in window)
        if not (math.isfinite(t0) and math.isfinite(t1)):
            raise ValueError(f"window: {t0:g} {t1:g} must be finite numbers of seconds")
        if not t0 < t1:
            raise ValueError(f"window: T0 {t0:g} s must be before T1 {t1:g} s")
        if t0 < t[0] - 1e-9 or t1 > t[-1] + 1e-9:
            raise ValueError(f"window: {t0:g} to {t1:g} s is not inside the run, {t[0]:g} to {t[-1]:g} s")
        k0 = int(np.searchsorted(t, t0 - 1e-9))
        k1 = min(n, int(np.searchsorted(t, t1 + 1e-9)))
        seg = np.arange(k0, k1, step)
        if seg.size > MAX_FRAMES:
            raise ValueError(f"window: {t0:g} to {t1:g} s is {seg.size} frames at {fps:g} per second, more than "
                             f"{MAX_FRAMES}; choose at most {MAX_FRAMES / fps:g} s")
        if seg.size < 2:
            raise ValueError(f"window: {t0:g} to {t1:g} s holds fewer than two frames at {fps:g} per second")
        return seg, [f"window {t0:g} to {t1:g} s"] * seg.size
    first = np.arange(0, min(n, int(round(slew_s / dt)) + 1), step)
    labels = ["first slew"] * first.size
    idx = [first]
    after = int(first[-1]) + 1 + int(round(0.5 * turn_s / dt))  # a centred window that starts after the slew
    err = np.asarray(run.pointing_error, dtype=np.float64)
    centre: float | None = None
    label = ""
    if turn_s > 0 and after < n:
        tail = np.where(np.isfinite(err[after:]), err[after:], -np.inf)
        if tail.size and np.isfinite(tail.max()):
            centre = float(t[after + int(np.argmax(tail))])
            label = f"worst moment, {1e3 * float(tail.max()):.1f} mrad at {centre - t[0]:.1f} s"
    if centre is None:
        turns = run.track.turns(turn_angle_deg) if run.track is not None else np.zeros(0)
        later = [tt for tt in turns if tt - 0.5 * turn_s > t[0] + slew_s]
        if later and turn_s > 0:
            centre = float(later[0])
            label = f"turn at {later[0] - t[0]:.1f} s"
    if centre is not None:
        k0 = max(int(first[-1]) + 1, int(np.searchsorted(t, centre - 0.5 * turn_s)))
        k1 = min(n, int(np.searchsorted(t, centre + 0.5 * turn_s)) + 1)
        seg = np.arange(k0, k1, step)
        idx.append(seg)
        labels += [label] * seg.size
    return np.concatenate(idx), labels


def _ground(v: np.ndarray, z0: float) -> np.ndarray:
    """Base-frame points (..., 3) m to the ground map frame: ``(x, -y, z0 - z)``."""
    return np.stack([v[..., 0], -v[..., 1], z0 - v[..., 2]], axis=-1)


def animate_run(design: Design, run: ScenarioRun, path: str | os.PathLike, *, mount_height: float = 3.0,
                target_height: float | np.ndarray = 1.5, fov_deg: float = 1.1, fps: float = 20.0,
                slew_s: float = 3.0, turn_s: float = 3.0, dpi: int = 72,
                window: tuple[float, float] | None = None,
                progress: Callable[[int, int], None] | None = None) -> str:
    """Write the animated GIF of one run (module docstring) to ``path``; return the path.

    Parameters
    ----------
    design : Design
        The wrist of the run (its geometry is drawn).
    run : ScenarioRun
        The run (its ``t``, ``q``, ``reference.target_xy``, ``pointing_error``, ``track``).
    mount_height : m, P above the ground ; target_height : m, the aim height (a number, or (n,)
        per sample as a track's ``z``) ; fov_deg : deg, the camera's half field of view.
    fps : frames per second of the GIF, and of run time (real time) ; slew_s, turn_s : s, the two
        windows (:func:`animation_frames`) ; window : (t0, t1) s on the
        run's clock, instead of the two windows ; dpi : of the frames (the figure is 9.6 x 4.2 in).
    progress : callable(done, total), optional, after each frame.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from PIL import Image

    idx, labels = animation_frames(run, fps=fps, slew_s=slew_s, turn_s=turn_s, window=window)
    t = run.t
    q = run.q
    R = rotation(q[idx])  # (m, 3, 3)
    a, b, p = design.a, design.b, design.p
    z0 = mount_height + design.h  # the base centre O, above the ground
    heights = np.broadcast_to(np.asarray(target_height, dtype=np.float64), t.shape)
    xy = run.reference.target_xy

    A = _ground(a, z0)  # (3, 3)
    P = _ground(p, z0)  # (3,)
    Bs = _ground(p[None, None, :] + np.einsum("mij,kj->mki", R, b), z0)  # (m, 3, 3)
    U = _ground(R[:, :, 0], 0.0)  # the barrel's direction in the ground frame: (ux, -uy, -uz)
    los = np.stack([xy[idx, 0], xy[idx, 1], heights[idx] - mount_height], axis=-1)
    los /= np.linalg.norm(los, axis=-1, keepdims=True)
    # where the barrel meets the aim-height plane (None above the horizon)
    drop = mount_height - heights[idx]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(U[:, 2] < -1e-9, drop / -U[:, 2], np.nan)
    hit = U[:, :2] * s[:, None]

    fig = Figure(figsize=(12.0, 4.2), dpi=dpi)
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    ax2 = fig.add_subplot(1, 3, 2)
    axz = fig.add_subplot(1, 3, 3)
    fig.subplots_adjust(left=0.0, right=0.98, bottom=0.13, top=0.86, wspace=0.25)

    # ---- the wrist panel (static parts and limits)
    ext = 1.3 * max(design.rb, design.rp)
    scale = 0.9 * ext
    ax3.set_xlim(-ext, ext)
    ax3.set_ylim(-ext, ext)
    ax3.set_zlim(mount_height - ext, mount_height + design.h + 0.2 * ext)
    ax3.set_box_aspect((1, 1, (2 * ext * 0.6 + design.h) / (2 * ext)))
    ax3.set_xlabel("X (m)", labelpad=-8)
    ax3.set_ylabel("Y (m)", labelpad=-8)
    # matplotlib turns a 3-D axis label along its axis' projection; from this view the z axis projects
    # downwards and the label came out upside down ("(m) Z"): fixed upright, read bottom to top
    ax3.zaxis.set_rotate_label(False)
    ax3.set_zlabel("Z (m)", labelpad=2, rotation=90)
    ax3.tick_params(labelsize=6, pad=-2)
    ax3.view_init(elev=18, azim=-125)
    tri = np.vstack([A, A[:1]])
    ax3.plot(tri[:, 0], tri[:, 1], tri[:, 2], color="0.2", lw=2)
    ax3.plot([0, 0], [0, 0], [z0, mount_height], color="0.4", lw=3)  # the mast, O to P
    ax3.plot([-ext, ext], [0, 0], [z0 + 0.05 * ext] * 2, color="0.75", lw=6, solid_capstyle="butt")  # the eave
    legs = [ax3.plot([], [], [], color="tab:orange", lw=2.5)[0] for _ in range(3)]
    plat = ax3.plot([], [], [], color="tab:green", lw=2)[0]
    barrel = ax3.plot([], [], [], color="tab:blue", lw=2.5)[0]
    sight = ax3.plot([], [], [], color="tab:red", lw=1.2, ls="--")[0]
    ax3.set_title("the wrist (ground frame, Z up)", fontsize=9)

    # ---- the ground map
    track = run.track
    if track is not None:
        tt = np.linspace(track.start, track.end, 2000)
        pxy = track.position(tt)
    else:
        pxy = xy
    ax2.plot(pxy[:, 0], pxy[:, 1], color="0.75", lw=1, zorder=1)
    ax2.plot([0], [0], marker="^", color="k", ms=9, zorder=4)
    ax2.annotate("mount", (0, 0), textcoords="offset points", xytext=(6, -10), fontsize=7)
    allx = np.concatenate([pxy[:, 0], [0.0]])
    ally = np.concatenate([pxy[:, 1], [0.0]])
    pad = 0.08 * max(np.ptp(allx), np.ptp(ally), 1.0)
    ax2.set_xlim(allx.min() - pad, allx.max() + pad)
    ax2.set_ylim(ally.min() - pad, ally.max() + pad)
    ax2.set_aspect("equal", adjustable="box")
    ax2.set_xlabel("X (m), forward")
    ax2.set_ylabel("Y (m), left")
    ax2.tick_params(labelsize=7)
    ax2.grid(alpha=0.3)
    trail = ax2.plot([], [], color="tab:red", lw=2, alpha=0.5, zorder=2)[0]
    target = ax2.plot([], [], "o", color="tab:red", ms=7, zorder=5, label="intruder")[0]
    aim = ax2.plot([], [], "x", color="tab:blue", ms=9, mew=2, zorder=6, label="barrel's aim point")[0]
    fov = ax2.plot([], [], color="tab:blue", lw=1, zorder=3)[0]
    ax2.set_title("ground map", fontsize=9)
    # ---- the close-up around the intruder: where the barrel points, and the field of view
    axz.set_aspect("equal")
    axz.set_xlabel("X - X_intruder (m)")
    axz.set_ylabel("Y - Y_intruder (m)")
    axz.set_xlim(-_ZOOM, _ZOOM)
    axz.set_ylim(-_ZOOM, _ZOOM)
    axz.tick_params(labelsize=7)
    axz.grid(alpha=0.3)
    axz.plot([0], [0], "o", color="tab:red", ms=9, zorder=5, label="intruder")
    zaim = axz.plot([], [], "x", color="tab:blue", ms=10, mew=2, zorder=6, label="barrel's aim point")[0]
    zfov = axz.plot([], [], color="tab:blue", lw=1.2, zorder=3, label=f"field of view (±{fov_deg:g}°)")[0]
    zpath = axz.plot([], [], color="0.7", lw=1, zorder=1)[0]
    axz.legend(loc="upper right", fontsize=7, framealpha=0.85)
    axz.set_title(f"close-up, ±{_ZOOM:g} m around the intruder", fontsize=9)
    title = fig.suptitle("", fontsize=10)
    circle = np.linspace(0, 2 * math.pi, 48)
    trail_n = max(1, int(round(2.0 / float(t[1] - t[0]))))

    def draw(j: int) -> list:
        k = int(idx[j])
        for i in range(3):
            legs[i].set_data_3d([A[i, 0], Bs[j, i, 0]], [A[i, 1], Bs[j, i, 1]], [A[i, 2], Bs[j, i, 2]])
        pt = np.vstack([Bs[j], Bs[j, :1]])
        plat.set_data_3d(pt[:, 0], pt[:, 1], pt[:, 2])
        e = P + scale * U[j]
        barrel.set_data_3d([P[0], e[0]], [P[1], e[1]], [P[2], e[2]])
        ls = P + 1.25 * scale * los[j]
        sight.set_data_3d([P[0], ls[0]], [P[1], ls[1]], [P[2], ls[2]])
        k0 = max(0, k - trail_n)
        trail.set_data(xy[k0:k + 1, 0], xy[k0:k + 1, 1])
        target.set_data([xy[k, 0]], [xy[k, 1]])
        zpath.set_data(pxy[:, 0] - xy[k, 0], pxy[:, 1] - xy[k, 1])
        if np.isfinite(s[j]):
            aim.set_data([hit[j, 0]], [hit[j, 1]])
            r = s[j] * math.tan(math.radians(fov_deg))
            cx, cy = hit[j, 0] + r * np.cos(circle), hit[j, 1] + r * np.sin(circle)
            fov.set_data(cx, cy)
            dx, dy = hit[j, 0] - xy[k, 0], hit[j, 1] - xy[k, 1]
            zaim.set_data([np.clip(dx, -_ZOOM, _ZOOM)], [np.clip(dy, -_ZOOM, _ZOOM)])
            zfov.set_data(cx - xy[k, 0], cy - xy[k, 1])
        else:
            for line in (aim, fov, zaim, zfov):
                line.set_data([], [])
        err = float(run.pointing_error[k])
        title.set_text(f"{run.controller}: t = {t[k] - t[0]:5.2f} s ({labels[j]}), pointing error "
                       f"{1e3 * err:.2f} mrad ({math.degrees(err):.3f} deg)")
        if progress is not None:
            progress(j + 1, idx.size)
        return [*legs, plat, barrel, sight, trail, target, aim, fov, zaim, zfov, zpath, title]

    # Blitting: the axes, ticks and labels are drawn once; each frame restores that background and draws
    # only the moving artists (a full redraw per frame costs ~10x more, most of it in the tick labels).
    moving = [*legs, plat, sight, barrel, trail, target, aim, fov, zaim, zfov, zpath, title]
    for art in moving:
        art.set_animated(True)
    canvas = FigureCanvasAgg(fig)  # typed as Agg: the blitting and buffer methods
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    size = canvas.get_width_height()
    frames = []
    for j in range(idx.size):
        canvas.restore_region(background)
        for art in draw(j):
            fig.draw_artist(art)
        frames.append(Image.frombuffer("RGBA", size, bytes(canvas.buffer_rgba()), "raw", "RGBA", 0, 1)
                      .convert("RGB"))
    # one palette for every frame (from the first, middle and last frames side by side): the static parts
    # keep their indices from frame to frame, so the GIF stores little more than what moves
    probe = [frames[0], frames[len(frames) // 2], frames[-1]]
    strip = Image.new("RGB", (size[0] * (len(probe) + 1), size[1]), "white")
    for k, f in enumerate(probe):
        strip.paste(f, (k * size[0], 0))
    # and swatches of the drawing colours, so that small saturated marks keep their own colour
    sw = max(8, size[1] // len(_SWATCHES))
    for k, c in enumerate(_SWATCHES):
        strip.paste(c, (len(probe) * size[0], k * sw, len(probe) * size[0] + size[0] // 2, (k + 1) * sw))
    palette = strip.quantize(colors=_COLORS, method=Image.Quantize.MEDIANCUT)
    frames = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    path = os.fspath(path)
    with atomic_open(path, "wb") as fh:  # a failure leaves no partial file (and names the file)
        frames[0].save(fh, format="GIF", save_all=True, append_images=frames[1:], duration=int(round(1000 / fps)),
                       loop=0)
    return path
