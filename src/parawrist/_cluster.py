"""Where the distributed work runs: in this process, on a local Dask cluster or on a remote one (internal).

One connection of the three modes, shared by the design evaluator
(:class:`parawrist.optimize.distributed.Evaluator`, rows of a float array) and the robustness study's task
runner (:class:`parawrist.sentry.robustness.TaskRunner`, small task records); they sit on one layer and
cannot import each other, so the connection lives here, below both.

* ``Cluster()`` -- serial, in this process;
* ``Cluster(workers=K)`` -- a ``distributed.LocalCluster`` of K single-threaded worker processes for the
  cluster's lifetime;
* ``Cluster(scheduler="tcp://HOST:PORT")`` -- a running cluster, reached within ``connect_timeout`` s.

Every wait on the network is bounded:

* connecting: the address is checked first (a scheme and form Dask knows; ``ValueError`` at once), then
  the peer is asked who it is over Dask's own protocol, under one deadline of ``connect_timeout`` s for
  the whole connection (:func:`connect`): a port where nothing listens, a peer that accepts the
  connection but does not speak Dask (an HTTP server, the scheduler's dashboard), a Dask worker's port,
  all end in one ``ValueError`` naming the address and what was found there;
* running (:meth:`Cluster.map`): while no task finishes, the scheduler is asked every
  :data:`WATCH_INTERVAL_S` how many workers it has; none for :data:`WORKERS_LOST_GRACE_S` (a nanny's
  restart of a killed worker takes a few seconds, so that is not a loss), a scheduler that does not answer
  for as long, a task Dask gave up on because every worker that ran it died (``KilledWorker``: Dask's
  ``distributed.scheduler.allowed-failures``), or tasks cancelled under it (the connection to the scheduler
  lost) end the map in a :class:`ClusterError` saying how many tasks were done; the results of finished
  tasks are fetched in tries of :data:`GATHER_TIMEOUT_S`, the workers counted between them.  A worker that
  dies while others live costs only its tasks' rerun: the results are the same.  (A worker whose host
  vanishes without closing its connections stays on the scheduler's list until Dask's
  ``distributed.scheduler.worker-ttl``, 5 min by default; the grace starts after that.)
"""

from __future__ import annotations

import asyncio
import contextlib
import queue
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from ._validate import integer, real_number
from .errors import ClusterError
from .tolerances import MAX_LOCAL_WORKERS

__all__ = ["Cluster", "ClusterError", "check_address", "connect", "import_distributed",
           "WORKERS_LOST_GRACE_S", "WATCH_INTERVAL_S", "SCHEDULER_QUERY_TIMEOUT_S"]

#: How long (s) a running map waits with no worker on the cluster before it gives up.  A nanny restarts a
#: killed worker in 2-5 s on the project's 2-core machine (measured: the two workers of a LocalCluster
#: killed at 4.0 s were replaced by 7.0 s), a remote worker started by hand or by a job system needs longer;
#: 30 s is several restarts, and short next to a study that is waited for.
WORKERS_LOST_GRACE_S = 30.0
#: How often (s) a map with no task finishing asks the scheduler how many workers it has: one small
#: message a second, nothing next to the work.
WATCH_INTERVAL_S = 1.0
#: Longest wait (s) for the scheduler's answer to one such question (a scheduler busy with a large graph
#: answers in milliseconds to a second); past it the question counts as unanswered.
SCHEDULER_QUERY_TIMEOUT_S = 10.0
#: Most tries of a TCP connection while a scheduler is still starting (each try waits for a refusal or up
#: to the deadline, then backs off 0.05 s doubling to 1 s): with the deadline, a bound in count and time.
CONNECT_TRIES = 200
#: Longest wait (s) for the results of finished tasks in one go (a few MB from the workers: well under a
#: second on a LAN); a gather cut by it is retried after the workers are counted, at most
#: :data:`GATHER_TRIES` times.
GATHER_TIMEOUT_S = 60.0
GATHER_TRIES = 10
#: Time (s) past the connect deadline that the caller waits for the connecting thread's own report (the
#: probe stops at the deadline and says what it found; starting and ending a thread takes milliseconds).
CONNECT_REPORT_SLACK_S = 0.5


def import_distributed() -> Any:
    """The ``distributed`` package (Dask), or an ``ImportError`` saying how to get it."""
    try:
        import distributed
    except ImportError as exc:  # pragma: no cover - a base dependency; missing only in a broken install
        raise ImportError("parawrist: distributed work needs Dask; pip install 'dask[distributed]'") from exc
    return distributed


_FORM = "expected an address like tcp://HOST:PORT"


def check_address(scheduler: Any) -> str:
    """``scheduler`` if it is an address Dask can connect to (``tcp://HOST:PORT``, ``tls://``, ``ws://``, ...,
    IPv6 hosts in brackets); a ``ValueError`` naming ``scheduler`` and what is wrong otherwise.  Nothing is
    sent on the network."""
    if not isinstance(scheduler, str) or "://" not in scheduler or scheduler.endswith("://"):
        raise ValueError(f"scheduler: {_FORM}, got {scheduler!r}")
    import_distributed()
    from distributed.comm import parse_address
    from distributed.comm.registry import get_backend

    scheme = scheduler.split("://", 1)[0]
    try:
        scheme, loc = parse_address(scheduler, strict=True)
        backend = get_backend(scheme)
        if scheme == "inproc":  # an address inside this process: Dask's own check of its form
            backend.get_address_host(loc)
            return scheduler
        host, port = backend.get_address_host_port(loc)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"scheduler: {scheduler!r} is not a Dask address ({_one_line(exc)}); {_FORM}") from None
    except (ImportError, NotImplementedError) as exc:
        raise ValueError(f"scheduler: the scheme {scheme!r} of {scheduler!r} is not available in this Dask "
                         f"installation ({type(exc).__name__}{': ' + _one_line(exc) if str(exc) else ''}); "
                         f"{_FORM}") from None
    if not host:
        raise ValueError(f"scheduler: {scheduler!r} names no host; {_FORM}")
    if not 1 <= int(port) <= 65535:
        raise ValueError(f"scheduler: {scheduler!r} has port {port}, expected 1 to 65535")
    return scheduler


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:200]


def _root_cause(exc: BaseException | None) -> BaseException | None:
    """The first exception of ``exc``'s chain of causes (Dask wraps a refused connection in two more)."""
    for _ in range(10):  # a chain is a few links; a cycle must not loop for ever
        if exc is None or exc.__cause__ is None:
            break
        exc = exc.__cause__
    return exc


#: A connection the peer ended (rather than refused): the peer is there, and is not a Dask server.
_HUNG_UP = (ConnectionResetError, ConnectionAbortedError, BrokenPipeError)


class _Found(Exception):
    """What the probe found at the address (the ``ValueError`` message after ``scheduler: ``)."""


async def _probe(address: str, timeout: float, deadline: float, connection_args: dict) -> None:
    """Ask the peer at ``address`` who it is, over Dask's protocol, by ``deadline`` (``time.monotonic``);
    return if it is a Dask scheduler, raise :class:`_Found` saying what is there otherwise."""
    from distributed.comm import CommClosedError, parse_address
    from distributed.comm import connect as dask_connect
    from distributed.comm.registry import get_backend
    from distributed.core import send_recv

    def left() -> float:
        return deadline - time.monotonic()

    # 1. a connection (TCP, and TLS when asked): retried while refused, as a starting scheduler refuses
    scheme, loc = parse_address(address)
    connector = get_backend(scheme).get_connector()
    comm: Any = None
    last: BaseException | None = None
    for attempt in range(CONNECT_TRIES):
        if left() <= 0:
            break
        try:
            comm = await asyncio.wait_for(connector.connect(loc, deserialize=True, **connection_args), left())
            break
        except TimeoutError as exc:  # (an OSError too: first)
            last = exc
        except OSError as exc:
            last, root = exc, _root_cause(exc)
            if root is exc and isinstance(exc, CommClosedError) or isinstance(root, _HUNG_UP):
                # connected, then closed by the peer before a byte was sent: no Dask server does that
                raise _Found(f"{address!r} is not a Dask scheduler: it accepted the connection, then closed it "
                             "before Dask's handshake") from None
            await asyncio.sleep(max(0.0, min(0.05 * 2.0 ** min(attempt, 5), 1.0, left())))
    if comm is None:
        root = _root_cause(last)
        why = f"{type(root).__name__}: {_one_line(root)}" if root is not None and str(root) else "timed out"
        raise _Found(f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s ({why})")
    comm.abort()
    # 2. Dask's handshake and the question "who are you"
    stage = "did not answer Dask's handshake"
    try:
        dask_comm = await asyncio.wait_for(
            dask_connect(address, timeout=max(left(), 1e-3), **connection_args), max(left(), 1e-3))
        stage = "did not answer Dask's identity question"
        try:
            ident = await asyncio.wait_for(send_recv(dask_comm, op="identity", reply=True), max(left(), 1e-3))
        finally:
            dask_comm.abort()
    except TimeoutError:
        raise _Found(f"{address!r} is not a Dask scheduler: it accepted the connection but {stage} "
                     f"(timed out after {timeout:g} s)") from None
    except OSError as exc:  # Dask's CommClosedError among them
        root = _root_cause(exc) or exc
        raise _Found(f"{address!r} is not a Dask scheduler: it accepted the connection, then closed it during "
                     f"Dask's handshake ({type(root).__name__}{': ' + _one_line(root) if str(root) else ''})") \
            from None
    except Exception as exc:  # noqa: BLE001 - bytes that are not Dask's framing fail in many ways
        raise _Found(f"{address!r} is not a Dask scheduler: its answer is not Dask's protocol "
                     f"({type(exc).__name__}{': ' + _one_line(exc) if str(exc) else ''})") from None
    kind = ident.get("type") if isinstance(ident, dict) else None
    if kind != "Scheduler":
        what = f"a Dask {kind}" if isinstance(kind, str) and kind else "a Dask server of an unknown kind"
        raise _Found(f"{address!r} is {what}, not a scheduler (give the address `dask scheduler` prints)")


def connect(address: str, timeout: float) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address``, connected within ``timeout`` s in all
    (the address checked by :func:`check_address`, the peer asked who it is, then the client's own
    connection, all under the one deadline); a ``ValueError`` naming ``address`` and what was found there
    otherwise.  The connection runs in a helper thread, so that even a stage Dask does not bound (its
    handshake waits for an answer for ever) cannot hold the caller past the deadline; a client the thread
    makes after the caller gave up is closed there."""
    distributed = import_distributed()
    check_address(address)
    from distributed.security import Security

    args = Security().get_connection_args("client")
    if address.startswith("tls://") and args.get("ssl_context") is None:
        raise ValueError(f"scheduler: {address!r} is a TLS address and Dask has no TLS configuration here "
                         "(set distributed.comm.tls.ca-file and distributed.comm.tls.client.cert / key)")
    deadline = time.monotonic() + timeout
    lock = threading.Lock()
    box: dict[str, Any] = {}

    def work() -> None:
        try:
            asyncio.run(_probe(address, timeout, deadline, args))
            client = distributed.Client(address, timeout=max(deadline - time.monotonic(), 1e-3),
                                        set_as_default=False)
        except BaseException as exc:  # noqa: BLE001 - handed to the caller
            with lock:
                box["error"] = exc
            return
        with lock:
            keep = "abandoned" not in box
            if keep:
                box["client"] = client
        if not keep:
            with contextlib.suppress(Exception):
                client.close()

    thread = threading.Thread(target=work, name="parawrist-dask-connect", daemon=True)
    thread.start()
    try:
        thread.join(timeout + CONNECT_REPORT_SLACK_S)
    finally:
        with lock:
            if "client" not in box:
                box["abandoned"] = True
            got = dict(box)
    if "client" in got:
        return got["client"]
    exc = got.get("error")
    if isinstance(exc, _Found):
        raise ValueError(f"scheduler: {exc}") from None
    if exc is None:
        raise ValueError(f"scheduler: the Dask scheduler at {address!r} did not complete the connection "
                         f"(timed out after {timeout:g} s)")
    if isinstance(exc, (KeyboardInterrupt, SystemExit)):
        raise exc
    raise ValueError(f"scheduler: cannot reach the Dask scheduler at {address!r} within {timeout:g} s "
                     f"({type(exc).__name__}: {_one_line(exc)})") from None


class Cluster:
    """A serial, local or remote place to run work (module docstring); a context manager.

    Attributes: ``mode`` (``"serial"``, ``"local"``, ``"remote"``), ``address`` (the scheduler's, or None),
    ``client`` (the ``distributed.Client``, None when serial).

    Parameters
    ----------
    workers : int, optional
        Start a local cluster of this many worker processes.
    scheduler : str, optional
        Connect to the running scheduler at this address (exclusive with ``workers``).
    connect_timeout : float, s
        The whole connection to ``scheduler`` (default 10 s).
    workers_lost_grace : float, s
        How long a map waits with no worker on the cluster (default :data:`WORKERS_LOST_GRACE_S`).

    Raises
    ------
    ValueError
        Both ``workers`` and ``scheduler``, a bad count or address, a scheduler that cannot be reached or
        that is not a Dask scheduler.
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None, *, connect_timeout: float = 10.0,
                 workers_lost_grace: float = WORKERS_LOST_GRACE_S):
        if workers is not None and scheduler is not None:
            raise ValueError("workers, scheduler: give one or the other (a scheduler brings its own workers)")
        if workers is not None:
            workers = integer("workers", workers, 1, MAX_LOCAL_WORKERS)
        connect_timeout = real_number("connect_timeout", connect_timeout, positive=True)
        self.workers_lost_grace = real_number("workers_lost_grace", workers_lost_grace, positive=True)
        self._cluster: Any = None
        self._had_workers = False  # the scheduler has reported a worker (so none now means they were lost)
        self._close_timeout = max(2.0 * float(connect_timeout), 5.0)
        self.client: Any = None
        self.address: str | None = None
        if scheduler is not None:
            self.client = connect(scheduler, float(connect_timeout))
            self.address, self.mode = scheduler, "remote"
        elif workers is not None:
            distributed = import_distributed()
            import logging

            # CRITICAL: a worker's death is the map's to report (one ClusterError), not a log line per death
            self._cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                     dashboard_address=None, silence_logs=logging.CRITICAL)
            self.client = distributed.Client(self._cluster, set_as_default=False)
            self.address, self.mode = self._cluster.scheduler_address, "local"
        else:
            self.mode = "serial"

    @property
    def n_workers(self) -> int:
        """Workers available (1 when serial, and when the scheduler does not answer at once)."""
        if self.client is None:
            return 1
        n = self._count_workers()
        return 1 if n is None else max(1, n)

    def _count_workers(self) -> int | None:
        """The scheduler's count of workers, or None when it does not answer within
        :data:`SCHEDULER_QUERY_TIMEOUT_S`."""
        client = self.client
        try:
            info = client.sync(client.scheduler.identity, callback_timeout=SCHEDULER_QUERY_TIMEOUT_S)
            n = int(info.get("n_workers", len(info.get("workers", {}))))
        except Exception:  # noqa: BLE001 - any failure to answer is "no answer"
            return None
        self._had_workers = self._had_workers or n > 0
        return n

    def _where(self) -> str:
        return "the local cluster" if self.mode == "local" else f"the scheduler at {self.address!r}"

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any],
            done: Callable[[int], None] | None = None) -> list[Any]:
        """``[fn(item) for item in items]``, on the cluster when there is one, in item order;
        ``done(index)`` after each item finishes (in the order they finish).

        Raises
        ------
        ClusterError
            The cluster failed under the map (module docstring): no worker for ``workers_lost_grace`` s,
            the scheduler silent as long, or a task that every worker running it died of.
        """
        if self.client is None:
            out = []
            for k, item in enumerate(items):
                out.append(fn(item))
                if done is not None:
                    done(k)
            return out
        futures = self.client.map(fn, list(items), pure=False)
        watch = _Watch(self, len(futures))
        try:
            self._wait(futures, done, watch)
            return self._gather(futures, watch)
        except ClusterError:
            if watch.scheduler_answers:
                with contextlib.suppress(Exception):  # the scheduler is there: leave it no work of ours
                    self.client.cancel(futures, reason="parawrist: the map gave up")
            raise

    def _wait(self, futures: list[Any], done: Callable[[int], None] | None, watch: _Watch) -> None:
        """Until every future is finished: ``done(index)`` as they finish; the workers watched meanwhile."""
        from distributed.scheduler import KilledWorker

        finished: queue.Queue[Any] = queue.Queue()
        index = {f.key: k for k, f in enumerate(futures)}
        for f in futures:
            f.add_done_callback(finished.put)
        seen: set[int] = set()
        # bounded: each pass takes a finished future (len(futures) of them) or waits WATCH_INTERVAL_S and
        # counts the workers, which ends it after workers_lost_grace s with none (or with no answer)
        while len(seen) < len(futures):
            try:
                f = finished.get(timeout=WATCH_INTERVAL_S)
            except queue.Empty:
                watch.check(sum(1 for g in futures if g.status == "finished"))
                continue
            k = index.get(f.key)
            if k is None or k in seen:
                continue
            seen.add(k)
            if f.status == "error":
                exc = f.exception()
                if isinstance(exc, KilledWorker):
                    raise ClusterError(
                        f"Dask workers of {self._where()} kept dying: task {k + 1} of {len(futures)} was tried on "
                        f"{exc.allowed_failures + 1} workers and each died running it (Dask's "
                        f"distributed.scheduler.allowed-failures); {watch.n_done(futures)} of {len(futures)} "
                        "tasks done") from None
            elif f.status == "cancelled":
                raise ClusterError(f"the tasks were cancelled on {self._where()} (the scheduler restarted or the "
                                   f"connection to it was lost); {watch.n_done(futures)} of {len(futures)} "
                                   "tasks done")
            if done is not None:
                done(k)

    def _gather(self, futures: list[Any], watch: _Watch) -> list[Any]:
        """The results of the finished ``futures``, fetched within :data:`GATHER_TIMEOUT_S` a try (the
        workers counted between tries: a worker that held results may die, and Dask then reruns them)."""
        client = self.client
        for _ in range(GATHER_TRIES):
            try:
                return list(client.sync(lambda: client.gather(futures, asynchronous=True),
                                        callback_timeout=GATHER_TIMEOUT_S))
            except TimeoutError:
                watch.check(watch.n_done(futures))
        raise ClusterError(f"the results of {len(futures)} finished tasks could not be fetched from "
                           f"{self._where()} in {GATHER_TRIES} tries of {GATHER_TIMEOUT_S:g} s")

    def close(self) -> None:
        """Disconnect (within twice the connect timeout, at least 5 s: a scheduler that is gone has nothing
        to be told); shut down a local cluster this one started."""
        if self.client is not None:
            client, self.client = self.client, None
            with contextlib.suppress(OSError, RuntimeError):  # TimeoutError is an OSError
                client.close(timeout=self._close_timeout)
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def __enter__(self) -> Cluster:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class _Watch:
    """The workers of a cluster under one map: :meth:`check` raises :class:`ClusterError` once there has
    been no worker, or no answer from the scheduler, for the cluster's ``workers_lost_grace`` s."""

    def __init__(self, cluster: Cluster, n_tasks: int):
        self.cluster, self.n_tasks = cluster, n_tasks
        self.none_since: float | None = None
        self.silent_since: float | None = None
        self.scheduler_answers = True

    @staticmethod
    def n_done(futures: list[Any]) -> int:
        return sum(1 for f in futures if f.status == "finished")

    def check(self, n_done: int) -> None:
        c, now, grace = self.cluster, time.monotonic(), self.cluster.workers_lost_grace
        count = c._count_workers()
        self.scheduler_answers = count is not None
        if count is None:
            self.silent_since = now if self.silent_since is None else self.silent_since
            if now - self.silent_since >= grace:
                raise ClusterError(f"the Dask scheduler at {c.address!r} stopped answering (for {grace:g} s); "
                                   f"{n_done} of {self.n_tasks} tasks done")
            return
        self.silent_since = None
        if count > 0:
            self.none_since = None
            return
        self.none_since = now if self.none_since is None else self.none_since
        if now - self.none_since >= grace:
            if c._had_workers or n_done:
                raise ClusterError(f"all Dask workers of {c._where()} were lost (none for {grace:g} s); "
                                   f"{n_done} of {self.n_tasks} tasks done")
            raise ClusterError(f"{c._where()} has no Dask workers (none for {grace:g} s); "
                               f"{n_done} of {self.n_tasks} tasks done")
