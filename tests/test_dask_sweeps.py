"""Sweeps and multi-starts on the Dask engine, disturbed as a cluster gets disturbed (issue 12's must-show list):
a worker killed (``kill -9``) or stopped (SIGSTOP) mid-sweep, Ctrl-C then ``--resume``, an external ``dask
scheduler`` with two ``dask worker`` processes, and a disk that fills up mid-sweep. Each runs ``jaxbeam sweep`` as
users do (its own process group, as a terminal starts it) and compares every value with the same designs evaluated
in this process. Every test has a timeout and kills what it started."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _tmpfs import tmpfs

import jaxbeam  # noqa: F401  (float64 before anything else)

psutil = pytest.importorskip("psutil")
pytestmark = [pytest.mark.slow, pytest.mark.timeout(420)]

N_DESIGNS, CHUNK = 49152, 1024  # 48 chunks: ~10 s on two workers once compiled
SWEEP = f"""
[model]
base = "diamond-wing"
n_terms = 6
n_frequencies = 3
piezo = true
[variables]
ply_angle = {{ lower = 0.0, upper = 45.0 }}
kv = {{ lower = 0.0, upper = 0.2 }}
[sampling]
method = "lhs"
n = {N_DESIGNS}
seed = 3
[run]
chunk = {CHUNK}
workers = 2
chunk_timeout = TIMEOUT
[output]
keys = ["damping", "damped_frequencies", "max_real_part"]
"""
KEYS = ("damping", "damped_frequencies", "max_real_part", "status", "invalid_reason")


def sweep_file(folder: Path, timeout: float = 120.0) -> Path:
    f = folder / "sweep.toml"
    f.write_text(SWEEP.replace("TIMEOUT", repr(float(timeout))))
    return f


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The sweep's designs and outputs, evaluated in this process (no engine, no store)."""
    from optimize.config import load_sweep
    from optimize.sweep import SweepSpec, evaluate

    cfg = load_sweep(sweep_file(tmp_path_factory.mktemp("ref")))
    spec = SweepSpec(cfg.model, cfg.space.names, cfg.output_keys, cfg.space.fixed, chunk=cfg.chunk)
    x = cfg.samples
    return x, evaluate(spec, x)


def _as_a_terminal_job() -> None:  # in the child, before exec
    # a shell that runs CI in the background (`cmd &`, no job control) ignores SIGINT for it and all it starts; a
    # job started from a terminal has the default disposition, so Python turns Ctrl-C into KeyboardInterrupt
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(args, **kw) -> subprocess.Popen:
    """``jaxbeam ARGS`` in a new session (its own process group, as a shell starts a job from a terminal)."""
    return subprocess.Popen([sys.executable, "-m", "jaxbeam.cli", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_as_a_terminal_job, **kw)


@contextlib.contextmanager
def running(args, **kw):
    p = start(args, **kw)
    try:
        yield p
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(p.pid, signal.SIGKILL)
        p.wait(30)


def chunks_saved(out: Path) -> int:
    folder = Path(f"{out}.partial") / "sweep.zarr" / "chunk_completed"
    return sum(1 for e in os.scandir(folder) if e.name[2:].isdigit()) if folder.is_dir() else 0


def wait_for_chunks(out: Path, k: int, p: subprocess.Popen, timeout: float = 240.0) -> int:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        n = chunks_saved(out)
        if n >= k:
            return n
        if p.poll() is not None:
            raise AssertionError(f"exited early ({p.returncode}): {p.stderr.read()[-2000:]}")
        time.sleep(0.05)
    raise AssertionError(f"fewer than {k} chunks after {timeout} s")


def worker_processes(p: subprocess.Popen) -> list:
    """The Dask worker processes of a command's local cluster (spawned by its nannies)."""
    kids = psutil.Process(p.pid).children(recursive=True)
    return [k for k in kids if "spawn_main" in " ".join(k.cmdline())]


def assert_equal_to_reference(store_path: Path, reference, chunks=None):
    """Every (or every listed) chunk of the store equals the in-process evaluation, to 1e-12 relative."""
    from optimize.store import SweepStore

    x, ref = reference
    store = SweepStore.open(store_path, read_only=True)
    ds = store.dataset()
    for i in range(store.n_chunks) if chunks is None else chunks:
        a, b = store.chunk_bounds(i)
        np.testing.assert_array_equal(np.stack([ds["ply_angle"][a:b], ds["kv"][a:b]], axis=1), x[a:b])
        for k in KEYS:
            got, want = ds[k][a:b].values, ref[k][a:b]
            if want.dtype.kind == "f":
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=0, err_msg=k)
            else:
                np.testing.assert_array_equal(got, want, err_msg=k)
    return store


def finished(p: subprocess.Popen, timeout: float = 300.0):
    out, err = p.communicate(timeout=timeout)
    return p.returncode, out, err


def test_a_killed_worker_loses_nothing(tmp_path, reference):
    out = tmp_path / "out"
    with running(["sweep", sweep_file(tmp_path), "--out", out]) as p:
        wait_for_chunks(out, 6, p)
        victims = worker_processes(p)
        assert len(victims) == 2
        victims[0].send_signal(signal.SIGKILL)
        rc, _, err = finished(p)
    assert rc == 0, err[-3000:]
    store = assert_equal_to_reference(out / "sweep.zarr", reference)
    assert store.is_complete
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["chunks"]["total"] == N_DESIGNS // CHUNK and meta["status_counts"]["ok"] + meta["status_counts"][
        "unstable"] + meta["status_counts"]["invalid"] == N_DESIGNS
    assert "Traceback" not in err


def test_a_stopped_worker_times_out_and_its_chunk_is_retried(tmp_path, reference):
    out = tmp_path / "out"
    stopped = None
    with running(["sweep", sweep_file(tmp_path, timeout=8.0), "--out", out]) as p:
        try:
            wait_for_chunks(out, 6, p)
            stopped = worker_processes(p)[0]
            stopped.send_signal(signal.SIGSTOP)
            t0 = time.monotonic()
            rc, _, err = finished(p)
            wall = time.monotonic() - t0
        finally:
            if stopped is not None:
                with contextlib.suppress(psutil.NoSuchProcess):
                    stopped.send_signal(signal.SIGCONT)
                    stopped.kill()
    assert rc == 0, err[-3000:]
    meta = json.loads((out / "sweep.json").read_text())
    retried = meta["chunks"]["retried"]
    assert retried and all("timed out after 8 s" in r["why"] for r in retried), retried
    assert "computed again (timed out after 8 s)" in err
    assert wall < 120, wall  # one timeout, not one per chunk queued behind the stopped worker
    assert assert_equal_to_reference(out / "sweep.zarr", reference).is_complete


def test_ctrl_c_then_resume_computes_each_chunk_once(tmp_path, reference):
    out = tmp_path / "out"
    f = sweep_file(tmp_path)
    with running(["sweep", f, "--out", out]) as p:
        wait_for_chunks(out, 6, p)
        workers = worker_processes(p)
        os.killpg(p.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole foreground group
        rc, _, err = finished(p, timeout=60)
    assert rc == 130, err[-3000:]
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "interrupted" in lines[0] and "--resume" in lines[0], err[-3000:]
    deadline = time.monotonic() + 15
    while any(w.is_running() and w.status() != psutil.STATUS_ZOMBIE for w in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(w.is_running() and w.status() != psutil.STATUS_ZOMBIE for w in workers), "orphaned workers"
    saved = chunks_saved(out)
    assert 6 <= saved < N_DESIGNS // CHUNK and not out.exists()
    # every chunk already saved is exactly the in-process result
    from optimize.store import SweepStore

    done_before = np.flatnonzero(SweepStore.open(Path(f"{out}.partial") / "sweep.zarr").completed()).tolist()
    assert_equal_to_reference(Path(f"{out}.partial") / "sweep.zarr", reference, chunks=done_before)
    res = subprocess.run([sys.executable, "-m", "jaxbeam.cli", "sweep", str(f), "--out", str(out), "--resume"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    meta = json.loads((out / "sweep.json").read_text())
    total = N_DESIGNS // CHUNK
    assert meta["chunks"]["resumed"] == saved and meta["chunks"]["computed_this_run"] == total - saved
    assert sum(len(v) for v in meta["compilations_per_chunk"].values()) == total - saved  # counted per chunk
    assert assert_equal_to_reference(out / "sweep.zarr", reference).is_complete


def test_an_external_scheduler_and_two_workers_give_the_local_result(tmp_path, reference):
    from optimize.engine import WORKER_ENV

    sched_file = tmp_path / "scheduler.json"
    env = dict(os.environ, **WORKER_ENV)
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--scheduler-file",
                               str(sched_file), "--port", "0", "--dashboard-address", ":0"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)]
    try:
        t0 = time.monotonic()
        while not sched_file.exists() and time.monotonic() - t0 < 60:
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
                                           str(sched_file), "--nthreads", "1", "--nworkers", "1"], env=env,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
        from distributed import Client

        with Client(address, timeout=60) as c:
            c.wait_for_workers(2, timeout=120)
        out = tmp_path / "out"
        res = subprocess.run([sys.executable, "-m", "jaxbeam.cli", "sweep", str(sweep_file(tmp_path)), "--out",
                              str(out), "--scheduler", address, "--quiet"], capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, res.stderr[-3000:]
        meta = json.loads((out / "sweep.json").read_text())
        assert meta["scheduler"] == address and len(meta["compilations_per_chunk"]) == 2  # both workers served
        assert assert_equal_to_reference(out / "sweep.zarr", reference).is_complete
        with Client(address, timeout=60) as c:  # the command left the cluster running, as it found it
            assert len(c.scheduler_info(n_workers=-1)["workers"]) == 2
    finally:
        for q in procs:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(q.pid, signal.SIGKILL)
            q.wait(30)


@pytest.fixture
def small_disk(tmp_path):
    """A 32 MB tmpfs (needs root; skipped where it cannot be mounted)."""
    with tmpfs(tmp_path / "disk", "size=32m") as mnt:
        yield mnt


def test_a_full_disk_mid_sweep_then_resume(tmp_path, small_disk, reference):
    out = small_disk / "out"
    f = sweep_file(tmp_path)
    filler = small_disk / "filler"
    with running(["sweep", f, "--out", out]) as p:
        wait_for_chunks(out, 6, p)
        with open(filler, "wb") as fh, contextlib.suppress(OSError):  # another writer fills the disk
            while True:
                fh.write(b"\0" * (1 << 20))
                fh.flush()
        rc, _, err = finished(p)
    assert rc == 2, err[-3000:]
    line = [ln for ln in err.splitlines() if ln.strip()][-1]
    assert "No space left on device" in line and "--resume" in line, err[-3000:]
    assert "Traceback" not in err
    from optimize.store import SweepStore

    store = SweepStore.open(Path(f"{out}.partial") / "sweep.zarr")
    done = np.flatnonzero(store.completed()).tolist()
    assert 6 <= len(done) < store.n_chunks
    assert_equal_to_reference(store.path, reference, chunks=done)  # only complete chunks are marked
    filler.unlink()  # space freed
    res = subprocess.run([sys.executable, "-m", "jaxbeam.cli", "sweep", str(f), "--out", str(out), "--resume",
                          "--quiet"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    assert assert_equal_to_reference(out / "sweep.zarr", reference).is_complete
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["chunks"]["resumed"] == len(done)


MULTISTART = """
[model]
base = "diamond-wing"
n_terms = 6
n_frequencies = 2
piezo = true
[variables]
ply_angle = { lower = 0.0, upper = 45.0, initial = 15.0 }
kv = { lower = 0.0, upper = 0.2, initial = 0.01 }
[objective]
type = "max-min-damping"
modes = [1, 2]
tau = 1e-3
[driver]
method = "scipy:trust-constr"
n_starts = 24
steps = 100
seed = 0
"""


def test_multi_start_on_two_workers_ctrl_c_then_resume(tmp_path):
    problem = tmp_path / "problem.toml"
    problem.write_text(MULTISTART)
    out = tmp_path / "out"
    with running(["optimize", problem, "--out", out, "--workers", "2", "--no-plots"]) as p:
        starts = Path(f"{out}.partial") / "starts"
        t0 = time.monotonic()
        while len(list(starts.glob("start_*.pkl"))) < 3 and time.monotonic() - t0 < 240:
            assert p.poll() is None, p.stderr.read()[-2000:]
            time.sleep(0.05)
        os.killpg(p.pid, signal.SIGINT)
        rc, _, err = finished(p, timeout=60)
    assert rc == 130, err[-3000:]
    assert "interrupted" in err and "--resume" in err and "Traceback" not in err
    saved = len(list(starts.glob("start_*.pkl")))
    assert 3 <= saved < 24
    res = subprocess.run([sys.executable, "-m", "jaxbeam.cli", "optimize", str(problem), "--out", str(out),
                          "--workers", "2", "--no-plots", "--resume"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    assert f"resumed: {saved} of 24 starts were already saved; ran {24 - saved}" in res.stdout
    resumed = json.loads((out / "report.json").read_text())
    # the same problem from scratch, in one process: the same starts, the same optimum
    ref = subprocess.run([sys.executable, "-m", "jaxbeam.cli", "optimize", str(problem), "--out",
                          str(tmp_path / "ref"), "--no-plots", "--quiet"], capture_output=True, text=True, timeout=300)
    assert ref.returncode == 0, ref.stderr[-3000:]
    single = json.loads((tmp_path / "ref" / "report.json").read_text())
    assert len(resumed["starts"]) == len(single["starts"]) == 24
    for a, b in zip(resumed["starts"], single["starts"]):
        np.testing.assert_allclose(a["x"], b["x"], rtol=1e-9, atol=1e-12)
    assert resumed["objective"] == pytest.approx(single["objective"], rel=1e-12)
