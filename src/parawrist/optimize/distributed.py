"""Evaluate many designs serially or on a Dask distributed cluster.

The optimisers' fitness and objective evaluations, and design sweeps, go through
an :class:`Evaluator`.  The work is a row-wise function of a float array (rows
``(h, rb, rp, delta)``, m / rad -- plain arrays, not ``Design`` objects, so a
task pickles to a few kilobytes); the evaluator splits the rows into chunks,
runs one task per chunk and concatenates the results in row order.  Every row
is computed on its own by the same compiled code, so the result is **identical**
(bit for bit) whether it ran serially, on a local cluster or on a remote one,
and whatever the chunking.

Three ways to run
-----------------
* ``Evaluator()`` -- serial, in this process (the default; right for this
  2-core machine and small populations).
* ``Evaluator(workers=K)`` -- starts a ``distributed.LocalCluster(n_workers=K,
  threads_per_worker=1, processes=True)`` for the evaluator's lifetime (a few
  seconds of start-up: each worker process imports parawrist and loads the
  compiled kernels).
* ``Evaluator(scheduler="tcp://HOST:PORT")`` -- connects to a running cluster.
  Start one with, on the scheduler machine::

      dask scheduler --port 8786                 # prints tcp://HOST:8786

  and on every worker machine (each needs parawrist installed, same version)::

      dask worker tcp://HOST:8786 --nworkers 4 --nthreads 1

  then ``parawrist optimize --method ga --scheduler tcp://HOST:8786 ...``.
  The connection is bounded by ``connect_timeout`` in all (a port that is not a Dask scheduler, such as
  the dashboard's, is refused in that time), and a map whose cluster has no worker left for
  :data:`parawrist._cluster.WORKERS_LOST_GRACE_S` ends in a
  :class:`~parawrist.errors.ClusterError` (:mod:`parawrist._cluster`).
  The compiled kernels hold the GIL only briefly, but one thread per worker
  process keeps the numbers of tasks and cores equal.

Chunking: ``max(min_chunk, ceil(n / (tasks_per_worker * workers)))`` rows per
task (defaults 1000 and 4), so a worker gets a few tasks (load balance) and
each task runs long enough (0.2 ms per D-range design, i.e. >= 0.2 s a task)
that the per-task overhead of ~1 ms does not dominate.  Costly objectives (the
multi-objective workspace maps, ~20 ms per design) pass a smaller
``min_chunk``.
"""

from __future__ import annotations

import functools
import math
import sys
import time

import numpy as np

from .._cluster import Cluster
from .._validate import callable_or_none, integer, real_array, real_number

__all__ = ["Evaluator", "evaluate", "StderrProgress"]


class StderrProgress:
    """A progress callback ``(done, total, *info)`` that rewrites one line on stderr.

    At most one line every ``interval`` seconds (and always the last); a newline ends it.
    """

    def __init__(self, label: str, *, interval: float = 0.5, stream=None):
        if not isinstance(label, str):
            raise TypeError(f"label: expected a string, got {type(label).__name__}")
        if stream is not None and not callable(getattr(stream, "write", None)):
            raise TypeError(f"stream: expected a writable text stream, got {type(stream).__name__}")
        self.label = label
        self.interval = real_number("interval", interval, nonnegative=True)
        self.stream = sys.stderr if stream is None else stream
        self._last = -math.inf

    def __call__(self, done: int, total: int, *info) -> None:
        now = time.monotonic()
        if done < total and now - self._last < self.interval:
            return
        self._last = now
        extra = "".join(f" {x:.6g}" if isinstance(x, float) else f" {x}" for x in info)
        end = "\n" if done >= total else ""
        print(f"\r{self.label}: {done}/{total}{extra}", end=end, file=self.stream, flush=True)


class Evaluator:
    """Runs a row-wise function of an ``(n, k)`` float array, serially or on Dask.

    Parameters
    ----------
    workers : int, optional
        Start a local cluster of this many single-threaded worker processes.
        Default (None): serial.
    scheduler : str, optional
        Address ``tcp://HOST:PORT`` of a running Dask scheduler (exclusive with ``workers``).
    min_chunk : int
        Fewest rows per task (default 1000).
    tasks_per_worker : int
        Tasks per worker a call aims at (default 4).
    connect_timeout : float, s
        The whole connection to ``scheduler``, Dask's handshake included (default 10 s).
    progress : callable(done_rows, total_rows), optional
        Called after each finished chunk.

    Raises
    ------
    ValueError
        Bad options, a scheduler address Dask does not accept, one that cannot be reached within
        ``connect_timeout``, or a peer there that is not a Dask scheduler (:func:`parawrist._cluster.connect`).

    :meth:`map` raises :class:`parawrist.errors.ClusterError` when the cluster fails under it (every
    worker lost, the scheduler gone, a task every worker running it died of); losing some workers only
    reruns their tasks, with the same results.

    Use as a context manager (or call :meth:`close`) so that a local cluster is shut down.
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None, *, min_chunk: int = 1000,
                 tasks_per_worker: int = 4, connect_timeout: float = 10.0, progress=None):
        integer("min_chunk", min_chunk, 1)
        integer("tasks_per_worker", tasks_per_worker, 1)
        callable_or_none("progress", progress)
        self.min_chunk = int(min_chunk)
        self.tasks_per_worker = int(tasks_per_worker)
        self.progress = progress
        self._where = Cluster(workers, scheduler, connect_timeout=connect_timeout)

    @property
    def mode(self) -> str:
        """``"serial"``, ``"local"`` or ``"remote"``."""
        return self._where.mode

    @property
    def address(self) -> str | None:
        """The scheduler's address (None when serial)."""
        return self._where.address

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Disconnect; shut down a local cluster this evaluator started."""
        self._where.close()

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Evaluator(mode={self.mode!r}, workers={self.n_workers}, address={self.address!r})"

    @property
    def n_workers(self) -> int:
        """Workers available (1 when serial)."""
        return self._where.n_workers

    def chunk_size(self, n: int, min_chunk: int | None = None) -> int:
        """Rows per task for a call on ``n`` rows."""
        mc = self.min_chunk if min_chunk is None else int(min_chunk)
        return max(1, mc, math.ceil(n / (self.tasks_per_worker * self.n_workers)))

    # ------------------------------------------------------------------ work
    def map(self, func, X, *, min_chunk: int | None = None, **kwargs) -> np.ndarray:
        """``func(X[a:b], **kwargs)`` over chunks of rows, concatenated along axis 0.

        ``func`` must be importable by the workers (a module-level function) and
        return an array with one leading entry per row.
        """
        X = np.ascontiguousarray(real_array("X", X))
        if X.ndim != 2:
            raise ValueError(f"X: expected a 2-D array of rows, got shape {X.shape}")
        if not np.all(np.isfinite(X)):
            raise ValueError("X: contains a non-finite value")
        n = X.shape[0]
        fn = functools.partial(func, **kwargs) if kwargs else func
        if n == 0:
            return np.asarray(fn(X))
        c = self.chunk_size(n, min_chunk)
        bounds = list(range(0, n, c)) + [n]
        chunks = [X[a:b] for a, b in zip(bounds[:-1], bounds[1:])]
        sizes = [len(ch) for ch in chunks]
        finished = 0

        def done(k: int) -> None:
            nonlocal finished
            finished += sizes[k]
            if self.progress is not None:
                self.progress(finished, n)

        parts = self._where.map(fn, chunks, done)
        return np.concatenate([np.asarray(p) for p in parts], axis=0)


def evaluate(func, X, *, workers: int | None = None, scheduler: str | None = None, min_chunk: int = 1000,
             progress=None, **kwargs) -> np.ndarray:
    """One-shot :meth:`Evaluator.map` (starts and stops a local cluster when ``workers`` is given)."""
    if not callable(func):
        raise TypeError(f"func: expected a module-level function of rows, got {type(func).__name__}")
    X = real_array("X", X)
    if X.ndim != 2:
        raise ValueError(f"X: expected a 2-D array of rows, got shape {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError("X: contains a non-finite value")
    with Evaluator(workers, scheduler, min_chunk=min_chunk, progress=progress) as ev:
        try:
            return ev.map(func, X, **kwargs)
        except (TypeError, ValueError) as exc:  # func refused the rows it was given
            name = getattr(func, "__name__", type(func).__name__)
            cls = TypeError if isinstance(exc, TypeError) else ValueError
            raise cls(f"X: {name} refused the rows: {exc}") from exc
