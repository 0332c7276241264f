"""Where the distributed work runs: in this process, on a local Dask cluster or on a remote one (internal).

One connection of the three modes, shared by the design evaluator
(:class:`parawrist.optimize.distributed.Evaluator`, rows of a float array) and the robustness study's task
runner (:class:`parawrist.sentry.robustness.TaskRunner`, small task records); they sit on one layer and
cannot import each other, so the connection lives here, below both.

* ``Cluster()`` -- serial, in this process;
* ``Cluster(workers=K)`` -- a ``distributed.LocalCluster`` of K single-threaded worker processes for the
  cluster's lifetime;
* ``Cluster(scheduler="tcp://HOST:PORT")`` -- a running cluster, reached within ``connect_timeout`` s.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from ._validate import integer, real_number
from .tolerances import MAX_LOCAL_WORKERS

__all__ = ["Cluster", "import_distributed"]


def import_distributed() -> Any:
    """The ``distributed`` package (Dask), or an ``ImportError`` saying how to get it."""
    try:
        import distributed
    except ImportError as exc:  # pragma: no cover - a base dependency; missing only in a broken install
        raise ImportError("parawrist: distributed work needs Dask; pip install 'dask[distributed]'") from exc
    return distributed


class Cluster:
    """A serial, local or remote place to run work (module docstring); a context manager.

    Attributes: ``mode`` (``"serial"``, ``"local"``, ``"remote"``), ``address`` (the scheduler's, or None),
    ``client`` (the ``distributed.Client``, None when serial).

    Raises
    ------
    ValueError
        Both ``workers`` and ``scheduler``, a bad count or address, an unreachable scheduler.
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None, *, connect_timeout: float = 10.0):
        if workers is not None and scheduler is not None:
            raise ValueError("workers, scheduler: give one or the other (a scheduler brings its own workers)")
        if workers is not None:
            workers = integer("workers", workers, 1, MAX_LOCAL_WORKERS)
        connect_timeout = real_number("connect_timeout", connect_timeout, positive=True)
        self._cluster: Any = None
        self.client: Any = None
        self.address: str | None = None
        if scheduler is not None:
            if not isinstance(scheduler, str) or "://" not in scheduler or scheduler.endswith("://"):
                raise ValueError(f"scheduler: expected an address like tcp://HOST:PORT, got {scheduler!r}")
            distributed = import_distributed()
            try:
                self.client = distributed.Client(scheduler, timeout=float(connect_timeout), set_as_default=False)
            except (OSError, TimeoutError, ValueError) as exc:
                raise ValueError(f"scheduler: cannot reach the Dask scheduler at {scheduler!r} within "
                                 f"{connect_timeout:g} s ({type(exc).__name__}: "
                                 f"{' '.join(str(exc).split())[:200]})") from None
            self.address, self.mode = scheduler, "remote"
        elif workers is not None:
            distributed = import_distributed()
            import logging

            self._cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                     dashboard_address=None, silence_logs=logging.ERROR)
            self.client = distributed.Client(self._cluster, set_as_default=False)
            self.address, self.mode = self._cluster.scheduler_address, "local"
        else:
            self.mode = "serial"

    @property
    def n_workers(self) -> int:
        """Workers available (1 when serial)."""
        if self.client is None:
            return 1
        try:
            return max(1, len(self.client.scheduler_info().get("workers", {})))
        except Exception:  # noqa: BLE001 - an unreachable cluster still "has" one slot
            return 1

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any],
            done: Callable[[int], None] | None = None) -> list[Any]:
        """``[fn(item) for item in items]``, on the cluster when there is one, in item order;
        ``done(index)`` after each item finishes (in the order they finish)."""
        if self.client is None:
            out = []
            for k, item in enumerate(items):
                out.append(fn(item))
                if done is not None:
                    done(k)
            return out
        distributed = import_distributed()
        futures = self.client.map(fn, list(items), pure=False)
        if done is not None:
            index = {f.key: k for k, f in enumerate(futures)}
            # the client is not the default one (set_as_default=False): as_completed needs its loop
            for f in distributed.as_completed(futures, loop=self.client.loop):
                done(index[f.key])
        return list(self.client.gather(futures))

    def close(self) -> None:
        """Disconnect; shut down a local cluster this one started."""
        if self.client is not None:
            self.client.close()
            self.client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def __enter__(self) -> Cluster:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
