"""Faults of the Dask cluster (issue 17): every wait on the network ends, with one clear line.

* connecting (:func:`parawrist._cluster.connect`): a bad address is refused at once; a peer that accepts the
  connection but is not a Dask scheduler (an HTTP server, a silent socket, a chatty one, one that hangs up,
  the scheduler's dashboard, a worker's port) is refused within ``--connect-timeout``;
* running (:meth:`parawrist._cluster.Cluster.map`): one worker of two lost -> the same results; every worker
  lost (remote workers without a nanny), none at all, workers that keep dying (a local cluster's, restarted
  by their nannies), the scheduler gone -> a :class:`~parawrist._cluster.ClusterError` within a bounded time.

Everything listens on 127.0.0.1 only.  Every process a test starts is stopped by its PID and checked gone;
every child run has a hard timeout (``subprocess`` ``timeout``), generous for a busy 2-core machine.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import subprocess
import sys
import textwrap
import threading
import time

import psutil
import pytest

import parawrist
from parawrist._cluster import Cluster

SRC = os.path.dirname(os.path.dirname(os.path.abspath(parawrist.__file__)))
#: The grace of the maps in the scenarios (s): short, so that a lost cluster is given up in seconds.
GRACE = 3.0
#: When the scenarios kill workers (s after the map started): the first tasks (1 s each) are running.
KILL_AFTER = 1.5
#: Connect timeout of the connection tests (s), and the slack allowed on top of it (thread start, the
#: report; the import of Dask is done before the clock starts).
CONNECT_TIMEOUT = 2.0
CONNECT_SLACK = 2.0
#: Hard limit of one child run (s): a hang shows as a TimeoutExpired, never as a stuck suite.
CHILD_TIMEOUT = 240


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _gone(pid: int, within: float = 30.0) -> bool:
    """Whether the process ``pid`` has ended (a zombie counts as ended), waiting up to ``within`` s."""
    end = time.monotonic() + within
    while time.monotonic() < end:
        try:
            if psutil.Process(pid).status() == psutil.STATUS_ZOMBIE:
                return True
        except psutil.NoSuchProcess:
            return True
        time.sleep(0.1)
    return False


def _stop(proc: subprocess.Popen) -> None:
    """Stop ``proc`` by its PID (terminate, then kill) and check that it is gone."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=20)
    assert proc.poll() is not None and _gone(proc.pid), f"process {proc.pid} is still there"


def _wait_listening(port: int, proc: subprocess.Popen, within: float = 60.0) -> None:
    end = time.monotonic() + within
    while time.monotonic() < end:
        assert proc.poll() is None, f"the server on port {port} ended ({proc.returncode})"
        with socket.socket() as s:
            s.settimeout(1.0)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise AssertionError(f"nothing listens on port {port} after {within:g} s")


# a peer that accepts and then: says nothing / speaks first, not Dask / hangs up at once
_SERVER = textwrap.dedent("""
    import socket, sys
    s = socket.socket()
    s.bind(("127.0.0.1", int(sys.argv[1])))
    s.listen(16)
    held = []
    for _ in range(1000):  # bounded: far more connections than the tests make
        c, _ = s.accept()
        if sys.argv[2] == "banner":
            c.sendall(b"SSH-2.0-OpenSSH_9.6\\r\\n")
        if sys.argv[2] == "hangup":
            c.close()
        else:
            held.append(c)
""")


@pytest.fixture(scope="module")
def peers():
    """Addresses of servers that are not Dask schedulers: name -> ``tcp://127.0.0.1:PORT``."""
    procs, addresses = [], {}
    try:
        for name in ("http", "silent", "banner", "hangup"):
            port = _free_port()
            cmd = ([sys.executable, "-m", "http.server", str(port), "--bind", "127.0.0.1"] if name == "http"
                   else [sys.executable, "-c", _SERVER, str(port), name])
            proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            procs.append(proc)
            _wait_listening(port, proc)
            addresses[name] = f"tcp://127.0.0.1:{port}"
        yield addresses
    finally:
        for proc in procs:
            _stop(proc)


@contextlib.contextmanager
def _scheduler():
    """A ``dask scheduler`` on 127.0.0.1 (with its dashboard, an HTTP server): yields (address, dashboard
    address, process)."""
    port, dash = _free_port(), _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                             "--port", str(port), "--dashboard-address", f"127.0.0.1:{dash}", "--no-show"],
                            env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_listening(port, proc)
        yield f"tcp://127.0.0.1:{port}", f"tcp://127.0.0.1:{dash}", proc
    finally:
        _stop(proc)


@pytest.fixture(scope="module")
def scheduler():
    with _scheduler() as s:
        yield s


@contextlib.contextmanager
def _workers(address: str, n: int):
    """``n`` Dask workers without a nanny (a killed one stays dead), one thread each: yields the processes."""
    procs = []
    try:
        for k in range(n):
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--no-nanny", "--nthreads", "1",
                 "--host", "127.0.0.1", "--no-dashboard", "--name", f"faults-{k}", "--death-timeout", "60"],
                env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        yield procs
    finally:
        for proc in procs:
            _stop(proc)


# ---------------------------------------------------------------------------- connecting
def _refused_in_time(address: str, timeout: float) -> tuple[str, float]:
    """The ValueError of ``Cluster(scheduler=address)`` and how long it took; the attempt runs in a thread
    given ``timeout`` + 30 s, so that a hang fails the test instead of stopping the suite."""
    import distributed  # noqa: F401 - imported before the clock starts

    box: dict = {}

    def attempt() -> None:
        t0 = time.monotonic()
        try:
            Cluster(scheduler=address, connect_timeout=timeout).close()
            box["result"] = "connected"
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            box["result"] = exc
        box["elapsed"] = time.monotonic() - t0

    thread = threading.Thread(target=attempt, daemon=True)
    thread.start()
    thread.join(timeout + 30.0)
    assert not thread.is_alive(), f"Cluster(scheduler={address!r}) still waits after {timeout + 30:g} s"
    assert isinstance(box["result"], ValueError), box["result"]
    return str(box["result"]), box["elapsed"]


@pytest.mark.parametrize("address, says", [
    ("foo://x", "unknown address scheme 'foo'"),
    ("tcp://[::1:8786", "ipv6 needs brackets"),
    ("tcp://127.0.0.1", "missing port"),
    ("tcp://127.0.0.1:0", "port 0"),
    ("tcp://:8786", "names no host"),
    ("localhost:8786", "tcp://HOST:PORT"),
], ids=["scheme", "ipv6", "no-port", "port-0", "no-host", "no-scheme"])
def test_a_bad_address_is_refused_at_once(address, says):
    # nothing is sent: the time is Dask's look-up of its schemes (once), not a connection (was 6 s and more)
    msg, elapsed = _refused_in_time(address, 30.0)
    assert msg.startswith("scheduler: ") and says in msg and repr(address) in msg, msg
    assert elapsed < 2.0, f"{elapsed:.2f} s to refuse {address!r}"


@pytest.mark.parametrize("name, says", [
    ("http", f"did not answer Dask's handshake (timed out after {CONNECT_TIMEOUT:g} s)"),
    ("silent", f"did not answer Dask's handshake (timed out after {CONNECT_TIMEOUT:g} s)"),
    ("banner", "its answer is not Dask's protocol"),
    ("hangup", "it accepted the connection, then closed it"),
], ids=["http", "silent", "banner", "hangup"])
def test_a_peer_that_is_not_a_scheduler_is_refused_within_the_timeout(peers, name, says):
    msg, elapsed = _refused_in_time(peers[name], CONNECT_TIMEOUT)
    assert f"scheduler: {peers[name]!r} is not a Dask scheduler: " in msg and says in msg, msg
    assert elapsed < CONNECT_TIMEOUT + CONNECT_SLACK, f"{elapsed:.2f} s for {name}"


def test_the_dashboard_and_a_worker_are_not_the_scheduler(scheduler):
    address, dashboard, _ = scheduler
    msg, elapsed = _refused_in_time(dashboard, CONNECT_TIMEOUT)
    assert f"{dashboard!r} is not a Dask scheduler" in msg and "timed out" in msg, msg
    assert elapsed < CONNECT_TIMEOUT + CONNECT_SLACK
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--no-nanny",
                             "--nthreads", "1", "--host", "127.0.0.1", "--worker-port", str(port),
                             "--no-dashboard"], env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_listening(port, proc)
        msg, elapsed = _refused_in_time(f"tcp://127.0.0.1:{port}", CONNECT_TIMEOUT)
        assert "is a Dask Worker, not a scheduler" in msg, msg
        assert elapsed < CONNECT_TIMEOUT + CONNECT_SLACK
    finally:
        _stop(proc)
    with Cluster(scheduler=address, connect_timeout=30.0) as c:  # the scheduler itself is fine
        assert c.mode == "remote" and c.address == address


def _cli(*args: str, timeout: float = CHILD_TIMEOUT) -> tuple[int, str, str, float]:
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "parawrist", *args], env=_env(), capture_output=True, text=True,
                       timeout=timeout)
    return p.returncode, p.stdout, p.stderr, time.monotonic() - t0


@pytest.mark.parametrize("address, says", [
    ("foo://x", "--scheduler: 'foo://x' is not a Dask address (unknown address scheme 'foo'"),
    ("tcp://[::1:8786", "--scheduler: 'tcp://[::1:8786' is not a Dask address (invalid address"),
], ids=["scheme", "ipv6"])
def test_cli_bad_address_one_line_exit_2(tmp_path, address, says):
    code, out, err, _ = _cli("optimize", "--method", "ga", "--seed", "1", "--scheduler", address,
                             "--out", str(tmp_path / "never"))
    assert code == 2 and out == "" and len(err.splitlines()) == 1, err
    assert err.startswith("parawrist optimize: error: ") and says in err, err
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize("name", ["http", "silent"])
def test_cli_not_a_scheduler_one_line_exit_2(tmp_path, peers, name):
    address = peers[name]
    code, out, err, _ = _cli("optimize", "--method", "ga", "--seed", "1", "--scheduler", address,
                             "--connect-timeout", f"{CONNECT_TIMEOUT:g}", "--out", str(tmp_path / "never"))
    assert code == 2 and out == "" and len(err.splitlines()) == 1, err
    assert f"--scheduler: {address!r} is not a Dask scheduler" in err, err
    assert f"timed out after {CONNECT_TIMEOUT:g} s" in err, err
    assert not (tmp_path / "never").exists()


def test_cli_study_not_a_scheduler_json(tmp_path, peers):
    address = peers["silent"]
    code, out, err, _ = _cli("--json", "sentry", "--study", "robustness", "--quick", "--scheduler", address,
                             "--connect-timeout", f"{CONNECT_TIMEOUT:g}", "--out", str(tmp_path / "never"))
    assert code == 2 and out == "" and len(err.splitlines()) == 1, err
    assert f"--scheduler: {address!r} is not a Dask scheduler" in json.loads(err)["error"]
    assert not (tmp_path / "never").exists()


# ---------------------------------------------------------------------------- running
# A map of 1 s tasks on a cluster whose workers the scenario kills by PID (workers defined in __main__ go to
# the workers by value).  Prints one JSON line: the worker PIDs it saw or killed, ok / error, the map's time.
_SCENARIO = textwrap.dedent("""
    import json, math, os, signal, sys, threading, time

    def value(x):
        return math.sin(0.7 * x) * x + math.sqrt(x)

    def work(x):
        time.sleep(1.0)
        return value(x)

    def local_pids(c):
        return [p for p in (getattr(n, "pid", None) for n in list(c._cluster.workers.values())) if p]

    def main():
        cfg = json.loads(sys.argv[1])
        import dask
        if cfg.get("allowed_failures") is not None:
            dask.config.set({"distributed.scheduler.allowed-failures": cfg["allowed_failures"]})
        from parawrist._cluster import Cluster, ClusterError
        if cfg["mode"] == "local":
            c = Cluster(workers=2, workers_lost_grace=cfg["grace"])
        else:
            c = Cluster(scheduler=cfg["scheduler"], connect_timeout=30, workers_lost_grace=cfg["grace"])
        killed, seen, stop = [], [], threading.Event()
        try:
            if cfg["mode"] == "local":
                seen += local_pids(c)
            elif cfg.get("wait_workers"):
                c.client.wait_for_workers(cfg["wait_workers"], timeout=120)

            def kill(pids):
                for p in pids:
                    if p not in killed:
                        os.kill(p, signal.SIGKILL)
                        killed.append(p)

            def killer():
                if stop.wait(cfg["kill_after"]):
                    return
                targets = cfg.get("pids") or local_pids(c)
                kill(targets[:1] if cfg["kill"] == "one" else targets)
                for _ in range(600 if cfg["kill"] == "repeat" else 0):  # bounded: 600 x 0.2 s
                    if stop.wait(0.2):
                        return
                    # every restarted worker, as soon as it runs a task
                    busy = {a for a, keys in c.client.processing().items() if keys}
                    nannies = list(c._cluster.workers.values())
                    seen.extend(n.pid for n in nannies if n.pid and n.pid not in seen)
                    kill([n.pid for n in nannies if n.pid and n.worker_address in busy])

            if cfg["kill"]:
                threading.Thread(target=killer, daemon=True).start()
            items = list(range(cfg["n"]))
            t0 = time.monotonic()
            try:
                res = c.map(work, items)
                out = {"ok": True, "same": res == [value(x) for x in items]}
            except ClusterError as e:
                out = {"ok": False, "error": str(e)}
            out["t"] = time.monotonic() - t0
        finally:
            stop.set()
            c.close()
        out["killed"], out["seen"] = killed, seen
        print(json.dumps(out), flush=True)

    if __name__ == "__main__":
        main()
""")


def _scenario(tmp_path, **cfg) -> dict:
    """Run the scenario (a hard timeout); its JSON line.  Worker processes it saw are checked gone."""
    script = tmp_path / "scenario.py"
    script.write_text(_SCENARIO)
    cfg = {"grace": GRACE, "kill_after": KILL_AFTER, "n": 8, "kill": None, **cfg}
    proc = subprocess.Popen([sys.executable, str(script), json.dumps(cfg)], env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        out, err = proc.communicate(timeout=CHILD_TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=30)
        assert _gone(proc.pid)
    assert proc.returncode == 0, err[-3000:]
    res = json.loads(out.strip().splitlines()[-1])
    for pid in res["seen"] + res["killed"]:  # a local cluster's workers end with it
        assert _gone(pid), f"worker {pid} outlived its cluster"
    return res


def test_remote_losing_one_of_two_workers_gives_the_same_results(tmp_path, scheduler):
    address = scheduler[0]
    with _workers(address, 2) as procs:
        res = _scenario(tmp_path, mode="remote", scheduler=address, wait_workers=2, kill="one",
                        pids=[procs[0].pid])
        assert res["killed"] == [procs[0].pid] and _gone(procs[0].pid)
        assert procs[1].poll() is None  # the other worker did the rest
    assert res["ok"] and res["same"], res


def test_remote_losing_every_worker_ends_the_map(tmp_path, scheduler):
    address = scheduler[0]
    with _workers(address, 2) as procs:
        res = _scenario(tmp_path, mode="remote", scheduler=address, wait_workers=2, kill="all",
                        pids=[p.pid for p in procs])
        assert all(_gone(p.pid) for p in procs)
    assert not res["ok"], res
    assert res["error"].startswith(f"all Dask workers of the scheduler at {address!r} were lost (none for "
                                   f"{GRACE:g} s); "), res
    assert res["error"].endswith(" of 8 tasks done") and int(res["error"].split()[-5]) < 8, res
    # killed at KILL_AFTER, given up GRACE later (plus a watch interval, plus a busy machine)
    assert KILL_AFTER + GRACE <= res["t"] < KILL_AFTER + GRACE + 30, res


def test_remote_without_workers_ends_the_map(tmp_path):
    with _scheduler() as (address, _, _):
        res = _scenario(tmp_path, mode="remote", scheduler=address)
    assert not res["ok"] and res["error"] == (f"the scheduler at {address!r} has no Dask workers (none for "
                                              f"{GRACE:g} s); 0 of 8 tasks done"), res
    assert GRACE <= res["t"] < GRACE + 30, res


def test_remote_scheduler_gone_ends_the_map(tmp_path):
    with _scheduler() as (address, _, sched), _workers(address, 1):
        script_cfg = dict(mode="remote", scheduler=address, wait_workers=1, kill="one", pids=[sched.pid])
        res = _scenario(tmp_path, **script_cfg)
        assert _gone(sched.pid)
    assert not res["ok"], res
    assert ("stopped answering" in res["error"] or "were cancelled" in res["error"]), res
    assert res["error"].endswith(" of 8 tasks done"), res
    assert res["t"] < KILL_AFTER + 60, res


def test_local_losing_one_of_two_workers_gives_the_same_results(tmp_path):
    res = _scenario(tmp_path, mode="local", kill="one")
    assert len(res["killed"]) == 1, res
    assert res["ok"] and res["same"], res


def test_local_workers_that_keep_dying_end_the_map(tmp_path):
    # the nannies restart each killed worker; Dask gives a task up once more workers than allowed-failures died
    # running it (KilledWorker): the map says so at once
    res = _scenario(tmp_path, mode="local", kill="repeat", allowed_failures=1, grace=30.0)
    assert not res["ok"], res
    assert res["error"].startswith("Dask workers of the local cluster kept dying: task "), res
    assert "was tried on 2 workers and each died running it" in res["error"], res
    assert res["error"].endswith(" of 8 tasks done"), res
    assert len(res["killed"]) >= 3 and res["t"] < 120, res
