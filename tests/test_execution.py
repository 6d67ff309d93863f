"""Tests of pvard_cosim.execution.workers: the process pool and Dask, their workers' deaths, signals and clean-up."""

import http.server
import os
import signal
import socket
import socketserver
import subprocess
import sys
import threading
import time

import numpy as np
import pandas as pd
import pytest

from command_helpers import started
from pvard_cosim import sweep
from sweep_helpers import GRID, METRICS

BASE = {"I": 20, "J": 1}


# --- the process pool: its workers clean up, die with the sweep, and a death answers every call

def _children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as handle:
            return [int(c) for c in handle.read().split()]
    except FileNotFoundError:
        return []


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="worker death with the parent is Linux's prctl")
def test_pool_workers_clean_up_their_fmus_and_die_with_the_sweep(tmp_path):
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    env = {**os.environ, "TMPDIR": str(scratch)}
    store = tmp_path / "a.csv"
    code = ("from pvard_cosim import sweep; "
            f"sweep.run('CompliantSDS', {{'rpm': [100.0, 200.0, 300.0, 400.0]}}, store={str(store)!r}, progress=False)")
    subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=300, cwd=tmp_path)  # the installed package
    assert len(pd.read_csv(store)) == 4
    assert not list(scratch.glob("pvard-fmu-*"))  # every worker removed what it unpacked
    # kill -9 of a sweep: its workers go with it
    many = {"rpm": np.linspace(50, 600, 40).tolist()}
    run = subprocess.Popen([sys.executable, "-c", f"from pvard_cosim import sweep; sweep.run('CompliantSDS', {many!r})"],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path)
    deadline = time.time() + 60
    while time.time() < deadline and len(_children(run.pid)) < 2:
        time.sleep(0.2)
    workers = _children(run.pid)
    assert workers, "the sweep started no workers"
    run.kill()
    run.wait()
    deadline = time.time() + 20
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.2)
    assert not any(_alive(w) for w in workers)


def _dies_at_two(x):
    if x == 2:
        os._exit(3)  # the worker process itself dies
    time.sleep(0.1)
    return x


def test_a_worker_that_dies_in_a_stream_leaves_every_call_answered():
    # the pool takes no call after a death: each later one is answered with it, none is lost,
    # and the stream does not raise (the sweep then says which points were not run)
    calls = iter([(x,) for x in range(6)])
    with sweep.Workers(None) as workers:
        answered = dict(workers.stream(_dies_at_two, lambda: next(calls, None)))
    assert sorted(answered) == [(x,) for x in range(6)]
    assert isinstance(answered[(2,)], BaseException) and isinstance(answered[(5,)], BaseException)


# --- signals: a signalled sweep stops at once, keeps its rows and leaves no folders ----------

def long_sweep(tmp_path):
    config = tmp_path / "long.toml"
    speeds = ", ".join(f"{150.0 + 2 * k:g}" for k in range(150))
    config.write_text(f'system = "CompliantSDS"\n[grid]\nrpm = [{speeds}]\nzeta = [0.1, 0.2]\n')
    return str(config)


def unpacked(tmp):
    return [p for p in tmp.iterdir() if p.name.startswith("pvard-")]


@pytest.mark.slow
@pytest.mark.parametrize("how", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "Ctrl-C"])
def test_a_signalled_pool_sweep_stops_at_once_keeps_its_rows_and_leaves_no_folders(tmp_path, how):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    sweep_run = started(tmp, "sweep", long_sweep(tmp_path), "--out", str(tmp_path / "out"))
    time.sleep(6)  # start-up, then points on both workers
    signalled = time.perf_counter()
    os.killpg(sweep_run.pid, how)
    _, err = sweep_run.communicate(timeout=60)
    assert sweep_run.returncode == 128 + how and time.perf_counter() - signalled < 3, err
    said = "SIGTERM: " if how == signal.SIGTERM else ""
    assert err.strip().splitlines()[-1].startswith(f"pvard-cosim sweep: {said}interrupted after")
    assert len(pd.read_csv(tmp_path / "out" / "long.csv")) > 0 and unpacked(tmp) == []


@pytest.mark.slow
def test_ctrl_c_stops_a_map_whose_workers_are_deep_in_a_step(tmp_path):
    # 8 s in, both workers run the map's resonant points at large amplitude, where an FMU's step
    # returns to Python only every few seconds: the interpreter's exit waited for them (5.7 s)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    run = started(tmp, "map", "CompliantSDS", "--set", "plates=0", "--points", "10", "--out", str(tmp_path / "out"))
    time.sleep(8)
    signalled = time.perf_counter()
    os.killpg(run.pid, signal.SIGINT)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 130 and time.perf_counter() - signalled < 3, err
    assert err.strip().splitlines()[-1].startswith("pvard-cosim map: interrupted after") and unpacked(tmp) == []


@pytest.mark.slow
def test_what_a_killed_sweep_left_is_removed_by_the_next_run(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    sweep_run = started(tmp, "sweep", long_sweep(tmp_path), "--out", str(tmp_path / "out"))
    time.sleep(6)
    os.killpg(sweep_run.pid, signal.SIGKILL)  # no handler runs: the folders stay behind
    sweep_run.communicate(timeout=60)
    time.sleep(1)
    assert unpacked(tmp)
    after = started(tmp, "simulate", "RigidSDS", "--stop-time", "0.1", "--out", str(tmp_path / "r.csv"))
    after.communicate(timeout=60)
    assert after.returncode == 0 and unpacked(tmp) == []  # named by their dead owner's pid


# --- Dask: a LocalCluster, Ctrl-C on it, and an address where no scheduler answers ----------

@pytest.mark.slow
def test_a_sweep_on_a_dask_local_cluster(tmp_path):
    table = sweep.run("CompliantSDS", {"rpm": [150.0, 300.0]}, base=BASE, scheduler="local", progress=False)
    assert list(table["rpm"]) == [150.0, 300.0]
    assert table["converged"].all()
    assert set(METRICS) <= set(table.columns)
    # in steady state the rock's work per revolution is what the damping takes: positive
    assert (table["energy_dissipated_per_cycle"] > 0).all()


@pytest.mark.slow
def test_ctrl_c_stops_a_dask_sweep_in_one_line(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    run = started(tmp, "sweep", long_sweep(tmp_path), "--out", str(tmp_path / "out"), "--scheduler", "local")
    time.sleep(12)  # the LocalCluster's two workers started, and points running on them
    signalled = time.perf_counter()
    os.killpg(run.pid, signal.SIGINT)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 130 and time.perf_counter() - signalled < 5, err
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("pvard-cosim sweep: interrupted after")
    assert unpacked(tmp) == []


class Quiet(http.server.BaseHTTPRequestHandler):
    def log_message(self, *args):
        pass


def http_listener():
    server = socketserver.TCPServer(("127.0.0.1", 0), Quiet)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server.server_address[1]  # answers nothing to Dask's handshake: it waits for a request


def replies_and_closes():
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()

    def serve():
        while True:
            peer, _ = listener.accept()
            peer.sendall(b"HTTP/1.0 400 Bad Request\r\n\r\n" * 8)  # read by Dask as a frame of exabytes
            peer.close()
    threading.Thread(target=serve, daemon=True).start()
    return listener.getsockname()[1]


def refused():
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    return port


@pytest.mark.parametrize("listener", [http_listener, replies_and_closes, refused])
def test_an_address_where_no_dask_scheduler_answers_is_refused_within_seconds(tmp_path, listener):
    address = f"tcp://127.0.0.1:{listener()}"
    started = time.perf_counter()
    with pytest.raises(ValueError, match=rf"scheduler = '{address}': no Dask scheduler answered there within 5 s"):
        sweep.run("RigidSDS", GRID, scheduler=address, store=tmp_path / "s.csv", progress=False)
    assert time.perf_counter() - started < sweep.CONNECT_TIMEOUT + 1  # a documented margin for the thread's end
    assert not (tmp_path / "s.csv").exists()


def test_a_scheduler_address_that_is_no_address_is_named():
    with pytest.raises(ValueError, match=r"--scheduler '127.0.0.1': a Dask scheduler's address is tcp://HOST:PORT"):
        sweep.run("RigidSDS", GRID, scheduler="127.0.0.1", progress=False)
