"""The robustness study of the sentry (issue 10, part 6): a battery of tracks beyond Tab. 2, every
controller on each, with and without the realism options, serially or on Dask.

The battery (:func:`battery`) is made by the project, each track a
:class:`~parawrist.sentry.track.Track` of 10-40 s in the ground map frame (X forward, Y left, the
mount's foot at the origin):

* ``zigzag_sprint`` -- a zigzag across the field at 7 m/s (six legs of 14.4 m, 12.4 s);
* ``close_pass`` -- a walk (1.4 m/s) that passes 2.7 m (ground distance) from the point under the mount;
* ``far_walk`` -- a walk from 12.6 m out to 60 m away (34.4 s);
* ``beside`` -- a walk past the mount's left side, from in front to slightly behind it;
* ``behind`` -- a walk round the back of the mount and out again on the other side (leaves the reach
  and returns);
* ``stop_and_go`` -- walk 8 s, stand still 6 s, walk 8 s (timestamped rows);
* ``random_walk_<k>`` -- seeded random walks (:func:`random_walk`) in the reachable region in front
  of and beside the mount.

A *task* is one track with one realism option set and the controllers (a small batch: the aim
reference is built once per task); it pickles to the track's arrays and a few names
(:class:`RobustnessTask`) and returns only the metrics (:func:`run_task`).  Tasks run serially
or on a Dask cluster (:class:`TaskRunner`: ``workers=K`` a local cluster, ``scheduler=ADDR`` a remote
one); every task is computed on its own by the same compiled code, so the results are identical
whichever way they ran.  :func:`robustness_summary` condenses the runs (aborted runs, limit
violations, chatter, the best controller per track, time out of reach); judging them against the
issue's targets is :mod:`parawrist.assessment.robustness`'s job.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from .._cluster import Cluster
from .._validate import callable_or_none, flag, integer, real_number, seed_value
from ..control.controllers import CONTROLLERS
from ..design import Design, as_design
from ..sim.realism import Realism
from ..tolerances import (
    RANDOM_WALK_BEARING_DEG,
    RANDOM_WALK_DURATION,
    RANDOM_WALK_LEG_TIME,
    RANDOM_WALK_RHO,
    RANDOM_WALK_SPEED,
    RANDOM_WALK_TURN_DEG,
    ROBUSTNESS_MAX_RANDOM_WALKS,
    ROBUSTNESS_QUICK_DURATION,
    ROBUSTNESS_RANDOM_WALKS,
    ROBUSTNESS_SPRINT_SPEED,
)
from .scenario import Scenario, build_reference, run_scenario, sentry_design
from .track import Track

__all__ = ["IDEAL", "REALISMS", "FIXED_TRACKS", "battery", "random_walk", "clip_track", "track_pace", "RobustnessTask",
           "run_task", "TaskRunner", "RobustnessStudy", "run_robustness", "robustness_summary"]

#: The realism label of the ideal loop (true state, command applied at once).
IDEAL = "ideal"
#: The realism option sets of the study: the ideal loop and every option on (``CONVENTIONS.md``).
REALISMS = (IDEAL, "encoders+friction+latency")
#: The battery's fixed tracks, in report order (the random walks follow).
FIXED_TRACKS = ("zigzag_sprint", "close_pass", "far_walk", "beside", "behind", "stop_and_go")

_WALK = 1.4  # m/s, the walking pace of Tab. 2 (CONVENTIONS.md)
_SPRINT = 7.0  # m/s, the zigzag sprint of the issue


# ---------------------------------------------------------------------------- the battery
def _fixed_tracks() -> dict[str, Track]:
    w = Track.from_waypoints
    zig = [(32.0 if k % 2 == 0 else 20.0, -24.0 + 8.0 * k) for k in range(7)]
    return {
        "zigzag_sprint": w(zig, _SPRINT, name="zigzag_sprint"),
        "close_pass": w([(16.0, 10.0), (2.4, -1.2), (14.0, -12.0)], _WALK, name="close_pass"),
        "far_walk": w([(12.0, 4.0), (60.0, 0.0)], _WALK, name="far_walk"),
        "beside": w([(10.0, 10.0), (-6.0, 12.0)], _WALK, name="beside"),
        "behind": w([(6.0, -10.0), (-10.0, -8.0), (-10.0, 8.0), (6.0, 10.0)], _WALK, name="behind"),
        "stop_and_go": Track(np.array([0.0, 8.0, 14.0, 22.0]),
                             np.array([(20.0, 8.0), (15.0, -2.0), (15.0, -2.0), (20.0, -12.0)]), name="stop_and_go"),
    }


def random_walk(seed: int = 0, index: int = 0) -> Track:
    """A seeded random walk at walking pace, 20-30 s, in the reachable region in front of the mount.

    The walk starts at a random point of the region (ground distance ``RANDOM_WALK_RHO`` m, bearing
    within ``RANDOM_WALK_BEARING_DEG`` of the X axis; :mod:`parawrist.tolerances`) and walks straight
    legs of 2-5 s at one speed of 1.0-1.8 m/s, turning by a normal angle (45 deg RMS) between legs; a
    leg that would leave the region turns towards (20, 0) m instead.  The same ``(seed, index)`` gives
    the same track (``numpy.random.default_rng([seed, index])``).

    Parameters
    ----------
    seed : int in [0, 2^32)
    index : int >= 0, which walk of the seed

    Returns
    -------
    Track named ``random_walk_<index>``; rows (m + 1,) s and (m + 1, 2) m.
    """
    seed = seed_value(seed)
    index = integer("index", index, 0, ROBUSTNESS_MAX_RANDOM_WALKS)
    rng = np.random.default_rng([seed, index])
    speed = rng.uniform(*RANDOM_WALK_SPEED)
    duration = rng.uniform(*RANDOM_WALK_DURATION)
    lim = math.radians(RANDOM_WALK_BEARING_DEG)

    def inside(p: np.ndarray) -> bool:
        rho = math.hypot(p[0], p[1])
        return RANDOM_WALK_RHO[0] <= rho <= RANDOM_WALK_RHO[1] and abs(math.atan2(p[1], p[0])) <= lim

    rho0 = rng.uniform(RANDOM_WALK_RHO[0] + 4.0, RANDOM_WALK_RHO[1] - 8.0)
    b0 = rng.uniform(-0.7 * lim, 0.7 * lim)
    pts = [np.array([rho0 * math.cos(b0), rho0 * math.sin(b0)])]
    heading = rng.uniform(-math.pi, math.pi)
    t = 0.0
    centre = np.array([20.0, 0.0])
    while t < duration - 1e-9:
        dt = min(rng.uniform(*RANDOM_WALK_LEG_TIME), duration - t)
        heading += math.radians(RANDOM_WALK_TURN_DEG) * rng.standard_normal()
        step = speed * dt * np.array([math.cos(heading), math.sin(heading)])
        if not inside(pts[-1] + step):  # turn back into the region, towards its middle
            d = centre - pts[-1]
            heading = math.atan2(d[1], d[0])
            step = speed * dt * np.array([math.cos(heading), math.sin(heading)])
        pts.append(pts[-1] + step)
        t += dt
    return Track.from_waypoints(np.array(pts), speed, name=f"random_walk_{index}")


def clip_track(track: Track, duration: float) -> Track:
    """The first ``duration`` s of ``track`` (its rows before, and the interpolated position at the cut).

    ``duration`` > 0 s; a track already that short comes back unchanged.
    """
    if not isinstance(track, Track):
        raise ValueError(f"track: expected a Track, got {type(track).__name__}")
    duration = real_number("duration", duration, positive=True)
    end = track.start + duration
    if end >= track.end:
        return track
    keep = track.t < end
    t = np.append(track.t[keep], end)
    xy = np.vstack([track.xy[keep], track.position(end)[None, :]])
    z = None if track.z is None else np.append(track.z[keep], track.aim_height(end))
    return Track(t, xy, z, track.name)


def battery(*, seed: int = 0, n_random: int = ROBUSTNESS_RANDOM_WALKS, quick: bool = False) -> dict[str, Track]:
    """The robustness battery: name -> Track (the fixed tracks of :data:`FIXED_TRACKS`, then ``n_random``
    seeded random walks ``random_walk_0`` ... of :func:`random_walk`).

    ``quick`` (a smoke run): one random walk at most and every track cut to its first
    ``ROBUSTNESS_QUICK_DURATION`` s (:func:`clip_track`); the tracks then no longer are what their
    names claim (the far walk does not get far).
    """
    seed = seed_value(seed)
    n_random = integer("n_random", n_random, 0, ROBUSTNESS_MAX_RANDOM_WALKS)
    quick = flag("quick", quick)
    out = _fixed_tracks()
    for k in range(min(n_random, 1) if quick else n_random):
        out[f"random_walk_{k}"] = random_walk(seed, k)
    if quick:
        out = {n: clip_track(tr, ROBUSTNESS_QUICK_DURATION) for n, tr in out.items()}
    return out


def track_pace(track: Track) -> str:
    """``"sprint"`` when the track's fastest row-to-row segment is faster than ``ROBUSTNESS_SPRINT_SPEED``
    (3 m/s), else ``"walking"`` (the two RMS targets of the issue: 0.5 deg at 5-7 m/s, 0.1 deg walking)."""
    if not isinstance(track, Track):
        raise ValueError(f"track: expected a Track, got {type(track).__name__}")
    v = track.segment_lengths / np.diff(track.t)
    return "sprint" if float(v.max()) > ROBUSTNESS_SPRINT_SPEED else "walking"


# ---------------------------------------------------------------------------- one task
class RobustnessTask(NamedTuple):
    """One task: a track (its arrays, so that it pickles small), one realism, the controllers.

    ``realism`` is :data:`IDEAL` or options joined by ``+``; ``seed`` seeds the encoder noise; ``design``
    the wrist as design-file text (``Design.to_json``; None: :func:`~parawrist.sentry.scenario.sentry_design`).
    """

    track: str
    t: np.ndarray
    xy: np.ndarray
    z: np.ndarray | None
    realism: str
    controllers: tuple[str, ...]
    seed: int
    design: str | None = None


def run_task(task: RobustnessTask) -> tuple[dict[str, dict | None], dict[str, str], dict[str, float]]:
    """Run every controller of ``task`` on its track and realism: ``(metrics, status, wall)`` per controller.

    ``metrics[c]`` is the run's :class:`~parawrist.sentry.scenario.ScenarioMetrics` as a plain dict;
    ``status[c]`` ``"ok"`` or why the run failed; ``wall[c]`` its wall time, s.
    """
    track = Track(task.t, task.xy, task.z, task.track)
    realism = "" if task.realism == IDEAL else task.realism
    sc = Scenario(track=track, realism=realism, seed=task.seed)
    design = sentry_design() if task.design is None else Design.from_json(task.design)
    ref = build_reference(design, sc)
    metrics: dict[str, dict | None] = {}
    status: dict[str, str] = {}
    wall: dict[str, float] = {}
    for c in task.controllers:
        t0 = time.perf_counter()
        run = run_scenario(c, sc, design=design, reference=ref)
        assert run.metrics is not None
        metrics[c], status[c] = run.metrics.to_dict(), run.status
        wall[c] = time.perf_counter() - t0
    return metrics, status, wall


# ---------------------------------------------------------------------------- serial or Dask
class TaskRunner:
    """Map a module-level function over tasks, serially or on Dask, results in task order.

    The three modes of :class:`parawrist._cluster.Cluster` (shared with the design evaluator): serial
    (default), ``workers=K`` (a ``distributed.LocalCluster`` of K single-threaded processes for the
    runner's lifetime) or ``scheduler="tcp://HOST:PORT"`` (a running cluster, reached within
    ``connect_timeout`` s in all, Dask's handshake included).  Use it as a context manager so that a local
    cluster is shut down.

    Raises
    ------
    ValueError
        Both ``workers`` and ``scheduler``, a bad count or address, a scheduler that cannot be reached or a
        peer that is not a Dask scheduler.

    :meth:`map` raises :class:`parawrist.errors.ClusterError` when the cluster fails under it (every
    worker lost, the scheduler gone, a task every worker running it died of).
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None, *, connect_timeout: float = 10.0):
        self._where = Cluster(workers, scheduler, connect_timeout=connect_timeout)
        self.mode, self.address = self._where.mode, self._where.address

    @property
    def n_workers(self) -> int:
        """Workers available (1 when serial)."""
        return self._where.n_workers

    def close(self) -> None:
        """Disconnect; shut down a local cluster this runner started."""
        self._where.close()

    def __enter__(self) -> TaskRunner:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def map(self, fn: Callable[[Any], Any], tasks: Sequence[Any], *, labels: Sequence[str] | None = None,
            progress: Callable[..., None] | None = None) -> list[Any]:
        """``[fn(task) for task in tasks]``, on the cluster when there is one; ``progress(done, total, label)``
        after each finished task (in the order they finish)."""
        callable_or_none("progress", progress)
        names = [str(k) for k in range(len(tasks))] if labels is None else list(labels)
        n = len(tasks)
        finished = 0

        def done(k: int) -> None:
            nonlocal finished
            finished += 1
            if progress is not None:
                progress(finished, n, names[k])

        return self._where.map(fn, tasks, done)


# ---------------------------------------------------------------------------- the study
@dataclass(frozen=True)
class RobustnessStudy:
    """The runs of a robustness study (metrics only, no arrays).

    ``tracks`` name -> Track ; ``realisms`` and ``controllers`` in order ;
    ``metrics[track][realism][controller]`` -> the metrics dict ;
    ``status[track][realism][controller]`` -> ``"ok"`` or why the run failed ;
    ``wall[track][realism][controller]`` -> s ; ``seed`` ; ``quick`` ; ``evaluation`` {mode, workers}.
    """

    tracks: dict[str, Track]
    realisms: tuple[str, ...]
    controllers: tuple[str, ...]
    metrics: dict[str, dict[str, dict[str, dict | None]]]
    status: dict[str, dict[str, dict[str, str]]]
    wall: dict[str, dict[str, dict[str, float]]]
    seed: int = 0
    quick: bool = False
    evaluation: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """:func:`robustness_summary` of this study."""
        return robustness_summary(self)

    def table(self) -> list[dict[str, Any]]:
        """One row per run: track, pace, realism, controller, status and the metrics the report shows."""
        rows = []
        for tn, tr in self.tracks.items():
            pace = track_pace(tr)
            for r in self.realisms:
                for c in self.controllers:
                    m = self.metrics[tn][r][c] or {}
                    rows.append({
                        "track": tn, "pace": pace, "realism": r, "controller": c, "status": self.status[tn][r][c],
                        "rms_pointing_error_deg": m.get("rms_pointing_error_deg"),
                        "max_pointing_error_deg": m.get("max_pointing_error_deg"),
                        "acquisition_time_s": m.get("acquisition_time_s"),
                        "chatter_fraction": m.get("chatter_fraction"),
                        "chatter_fraction_run": m.get("chatter_fraction_run"),
                        "out_of_reach_s": m.get("out_of_reach_s"),
                        "stroke_respected": m.get("stroke_respected"),
                        "force_limit_respected": m.get("force_limit_respected"),
                        "speed_limit_respected": m.get("speed_limit_respected"),
                        "peak_leg_force_N": m.get("peak_leg_force_N"),
                        "peak_leg_speed_m_s": m.get("peak_leg_speed_m_s"),
                    })
        return rows


def _realism_label(r: Any) -> str:
    if not isinstance(r, str):
        raise ValueError(f"realisms: expected option names joined by '+', got {r!r}")
    if r in (IDEAL, ""):
        return IDEAL
    try:
        Realism.parse(r)
    except ValueError as e:
        raise ValueError(f"realisms: {e}") from None
    return Realism.canonical(r)


def run_robustness(tracks: Mapping[str, Track] | None = None, controllers: Sequence[str] = CONTROLLERS, *,
                   realisms: Sequence[str] = REALISMS, seed: int = 0, n_random: int = ROBUSTNESS_RANDOM_WALKS,
                   quick: bool = False, workers: int | None = None, scheduler: str | None = None,
                   connect_timeout: float = 10.0, progress: Callable[..., None] | None = None,
                   runner: TaskRunner | None = None, design: Design | None = None) -> RobustnessStudy:
    """Run every controller on every track with every realism option set.

    Parameters
    ----------
    tracks : name -> Track, optional
        Default :func:`battery` (``seed``, ``n_random``, ``quick``).
    controllers : names of :data:`~parawrist.control.controllers.CONTROLLERS`
    realisms : option sets, :data:`IDEAL` or options joined by ``+`` (default :data:`REALISMS`)
    seed : int in [0, 2^32), of the random walks and the encoder noise
    n_random : int, random walks of the default battery
    quick : bool, the default battery's smoke size
    workers, scheduler, connect_timeout : where the tasks run (:class:`TaskRunner`; default serial)
    progress : callable ``(done, total, label)`` after each task (one track x one realism), optional
    runner : TaskRunner, optional
        An open runner to use (and leave open: e.g. a warmed-up cluster); then ``workers`` and
        ``scheduler`` must be None.
    design : Design, optional
        The wrist (default :func:`~parawrist.sentry.scenario.sentry_design`); sent to the tasks as its
        design file.

    Returns
    -------
    RobustnessStudy
        The same metrics whichever way the tasks ran.

    Raises
    ------
    ValueError
        An unknown controller or realism option, an empty battery, a bad seed or runner option.
    """
    seed = seed_value(seed)
    callable_or_none("progress", progress)
    if isinstance(controllers, str):
        controllers = [controllers]
    controllers = tuple(dict.fromkeys(controllers))
    bad = [c for c in controllers if c not in CONTROLLERS]
    if bad or not controllers:
        raise ValueError(f"controllers: unknown {', '.join(map(repr, bad))}; choose from {', '.join(CONTROLLERS)}"
                         if bad else "controllers: name at least one controller")
    if isinstance(realisms, str):
        realisms = [realisms]
    labels = tuple(dict.fromkeys(_realism_label(r) for r in realisms))
    if not labels:
        raise ValueError("realisms: name at least one option set (ideal for none)")
    tracks = battery(seed=seed, n_random=n_random, quick=quick) if tracks is None else dict(tracks)
    if not tracks:
        raise ValueError("tracks: the battery is empty")
    for n, tr in tracks.items():
        if not isinstance(tr, Track):
            raise ValueError(f"tracks: {n!r} is not a Track ({type(tr).__name__})")
        Scenario(track=tr)  # a track too long for a run is refused here, not in a worker
    design_text = None if design is None else as_design(design).to_json()
    tasks = [RobustnessTask(n, np.asarray(tr.t), np.asarray(tr.xy), None if tr.z is None else np.asarray(tr.z), r,
                            controllers, seed, design_text)
             for n, tr in tracks.items() for r in labels]
    # longest tracks first: the cluster's last tasks are short ones (load balance); results are keyed by name
    tasks.sort(key=lambda t: -(t.t[-1] - t.t[0]))
    task_labels = [f"{t.track}/{t.realism}" for t in tasks]
    if runner is not None:
        if not isinstance(runner, TaskRunner):
            raise ValueError(f"runner: expected a TaskRunner, got {type(runner).__name__}")
        if workers is not None or scheduler is not None:
            raise ValueError("runner: give a runner or workers / scheduler, not both")
        evaluation = {"mode": runner.mode, "workers": runner.n_workers}
        results = runner.map(run_task, tasks, labels=task_labels, progress=progress)
    else:
        with TaskRunner(workers, scheduler, connect_timeout=connect_timeout) as own:
            evaluation = {"mode": own.mode, "workers": own.n_workers}
            results = own.map(run_task, tasks, labels=task_labels, progress=progress)
    got = {(task.track, task.realism): res for task, res in zip(tasks, results)}
    metrics: dict = {n: {} for n in tracks}
    status: dict = {n: {} for n in tracks}
    wall: dict = {n: {} for n in tracks}
    for n in tracks:  # in battery and realism order
        for r in labels:
            metrics[n][r], status[n][r], wall[n][r] = got[(n, r)]
    return RobustnessStudy(tracks, labels, controllers, metrics, status, wall, seed, bool(quick), evaluation)


def robustness_summary(study: RobustnessStudy) -> dict[str, Any]:
    """The study condensed (measured values only; :mod:`parawrist.assessment.robustness` judges them).

    Keys: ``runs`` (count), ``aborted`` ("track/realism/controller" of the runs whose status is not
    ``"ok"``, with the status), ``not_run`` (runs that could not be made), ``limit_violations`` (runs
    with ``stroke_respected``, ``force_limit_respected`` or ``speed_limit_respected`` False: the
    labels and which), ``max_chatter_fraction`` {controller: the largest ``chatter_fraction`` over its
    runs} and ``max_chatter_fraction_run`` (the same over whole runs), ``best`` {track: {realism:
    {controller, rms_pointing_error_deg, pace, runs_made}}} (the run of least RMS pointing error among
    those that ran to the end; controller None when none did; ``runs_made`` the runs that could be made), ``out_of_reach_s`` {track: {realism: the largest
    over the controllers, None when the metric is absent}}.
    """
    aborted, not_run, violations = {}, [], {}
    chatter: dict[str, float | None] = {c: None for c in study.controllers}
    chatter_run: dict[str, float | None] = {c: None for c in study.controllers}
    best: dict[str, dict[str, dict]] = {}
    reach: dict[str, dict[str, float | None]] = {}
    n = 0
    for tn, tr in study.tracks.items():
        pace = track_pace(tr)
        best[tn], reach[tn] = {}, {}
        for r in study.realisms:
            cand: dict[str, float] = {}
            oor: float | None = None
            made = 0
            for c in study.controllers:
                n += 1
                label = f"{tn}/{r}/{c}"
                st = study.status[tn][r][c]
                m = study.metrics[tn][r][c]
                if m is None:
                    not_run.append(label)
                    continue
                made += 1
                if st != "ok":
                    aborted[label] = st
                bad = [k for k in ("stroke_respected", "force_limit_respected", "speed_limit_respected")
                       if m.get(k) is False]
                if bad:
                    violations[label] = bad
                for key, acc in (("chatter_fraction", chatter), ("chatter_fraction_run", chatter_run)):
                    v = m.get(key)
                    if v is not None:
                        acc[c] = v if acc[c] is None else max(acc[c], v)
                if st == "ok" and m.get("rms_pointing_error_deg") is not None:
                    cand[c] = m["rms_pointing_error_deg"]
                v = m.get("out_of_reach_s")
                if v is not None:
                    oor = v if oor is None else max(oor, v)
            c_best = min(cand, key=lambda k: cand[k]) if cand else None
            best[tn][r] = {"controller": c_best, "rms_pointing_error_deg": cand.get(c_best) if c_best else None,
                           "pace": pace, "runs_made": made}
            reach[tn][r] = oor
    return {"runs": n, "aborted": aborted, "not_run": not_run, "limit_violations": violations,
            "max_chatter_fraction": chatter, "max_chatter_fraction_run": chatter_run, "best": best,
            "out_of_reach_s": reach}
