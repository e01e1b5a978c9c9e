"""bearcert sweep (#14 item 3): a gain / initial-condition sweep on dask.distributed gives the same
points as a serial run, whatever the number of workers, and loses no point when a worker dies."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time

import bearcert
import numpy as np
import pytest
from bearcert.certificate.sweep import SweepPoint, SweepResult, SweepTask, _variant, sweep
from bearcert.errors import SpecError
from bearcert.output.design import sweep_csv, sweep_markdown, sweep_text

KP, KD, TF = (1.0, 3.0), (2.0, 10.0), 3.0
FAST = ("tightened",)  # the machinery under test; the default (certify's routes) is in test_newcomer_api


@pytest.fixture(scope="module")
def pyramid():
    return bearcert.examples.load("paper-pyramid")


@pytest.fixture(scope="module")
def serial(pyramid):
    return sweep(pyramid, kp=KP, kd=KD, tf=TF, serial=True, routes=FAST)


def test_serial_points_and_inequalities(serial):
    assert [(p.kp, p.kd) for p in serial.points] == [
        (1.0, 2.0),
        (3.0, 2.0),
        (1.0, 10.0),
        (3.0, 10.0),
    ]
    by = {(p.kp, p.kd): p for p in serial.points}
    # kp < 4 - 4/kd^2 (m = 1): 3 < 4 - 1 fails at kd = 2, holds elsewhere
    assert not by[(3.0, 2.0)].admissible and by[(3.0, 2.0)].verdict == "NOT_CERTIFIED"
    assert all(by[k].admissible for k in [(1.0, 2.0), (1.0, 10.0), (3.0, 10.0)])
    # the paper's gains: agent 4 is the slowest follower, exact local rate 0.0456 (test_rates)
    assert abs(by[(3.0, 10.0)].exact_local - 0.04561) < 1e-4
    assert all(p.certified is not None and 0 < p.certified < p.exact_local
               for p in serial.points if p.admissible)  # fmt: skip


def test_local_cluster_equals_serial(pyramid, serial):
    res = sweep(pyramid, kp=KP, kd=KD, tf=TF, n_workers=2, progress=False, routes=FAST)
    assert res.points == serial.points


def test_ic_draw_is_per_point_and_has_the_radius(pyramid):
    t = SweepTask(5, None, None, 5, 7, 0.5)
    a, r = _variant(pyramid, t, None)
    b, r2 = _variant(pyramid, t, None)
    assert a == b and r == r2 and 0 <= r <= 0.5
    rng = np.random.default_rng([7, 5])  # the documented draw, redone here
    assert r == rng.uniform(0.0, 0.5)
    for ag in a.followers:
        d = np.subtract(ag.position, pyramid.agent(ag.id).desired)  # the motion starts at R(0)=I
        assert abs(np.linalg.norm(d) - r) < 1e-12


def _pt(i, verdict, measured, radius=None, collision=False):
    return SweepPoint(i, None, None, i if radius is not None else None, radius, verdict, True,
                      0.1, 0.01, measured, collision)  # fmt: skip


def test_summary_numbers(pyramid):
    pts = (_pt(0, "CERTIFIED", 0.1, 0.1), _pt(1, "SUPPORTED", 0.05, 0.3),
           _pt(2, "NOT_CERTIFIED", None, 0.4, collision=True), _pt(3, "SUPPORTED", 0.2, 0.45))  # fmt: skip
    res = SweepResult(pyramid, pts, (), (), None, 4, 0.5, 0, 3.0, ("tightened",))
    assert res.share_certified == 0.25 and res.share_supported == 0.75
    assert res.roa_radius == 0.4
    assert res.worst.index == 2
    text = sweep_text(res)
    assert "25.0%" in text and "0.4" in text
    csv = sweep_csv(res).splitlines()
    assert len(csv) == 5 and csv[0].startswith("index,kp,kd")
    assert "| 2 |" in sweep_markdown(res)


@pytest.mark.parametrize(
    "kw,field",
    [({"agent": 1}, "agent"), ({"ics": -1}, "ics"), ({"tf": 0}, "tf"),
     ({"radius": 0}, "radius"), ({"n_workers": 0}, "n_workers"), ({"routes": ["validatd"]}, "routes")],
)  # fmt: skip
def test_bad_options_name_the_field(pyramid, kw, field):
    """The library names its own parameters (issue #23); the CLI maps them to flags."""
    from bearcert.cli import LIBRARY_FLAGS

    with pytest.raises(SpecError) as exc:
        sweep(pyramid, serial=True, **kw)
    assert exc.value.field == field and LIBRARY_FLAGS[field].startswith("--")


def test_cli_names_a_library_parameter_by_its_flag(tmp_path, capsys):
    from bearcert.cli import main

    code = main(["tune", "--example", "paper-pyramid", "--margin", "0.7", "--budget", "0"])
    err = capsys.readouterr().err
    assert code == 2 and "invalid input: --margin: must be a number in [0, 0.5)" in err


def test_cli_range_parser():
    from bearcert.output.design_cli import _range

    assert _range("1:3:3", "--kp") == (1.0, 2.0, 3.0)
    for bad in ("1:3", "a:b:c", "1:3:0", "-1:2:3"):
        with pytest.raises(SpecError) as exc:
            _range(bad, "--kp")
        assert exc.value.field == "--kp"


# ----------------------------------------------------------------------------- external cluster
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask(*args: str) -> subprocess.Popen:
    exe = os.path.join(os.path.dirname(sys.executable), "dask")
    return subprocess.Popen([exe, *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # fmt: skip


def test_scheduler_and_two_workers_lose_no_point_when_one_dies(pyramid, serial):
    from distributed import Client

    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", str(port),
                   "--dashboard-address", ":0")]  # fmt: skip
    try:
        workers = [
            _dask(
                "worker",
                addr,
                "--nthreads",
                "1",
                "--nworkers",
                "1",
                "--no-nanny",
                "--host",
                "127.0.0.1",
            )  # fmt: skip
            for _ in range(2)
        ]
        procs += workers
        with Client(addr, timeout=60) as watch:
            watch.wait_for_workers(2, timeout=120)
            # the same sweep on the external cluster
            res = sweep(pyramid, kp=KP, kd=KD, tf=TF, scheduler=addr, progress=False,
                        routes=FAST)  # fmt: skip
            assert res.points == serial.points
            # again with other initial conditions; kill a worker while it holds a point
            out = {}
            ref = sweep(pyramid, kp=(1.0,), kd=(2.0,), ics=4, seed=3, tf=TF, serial=True,
                        routes=FAST)  # fmt: skip
            th = threading.Thread(target=lambda: out.setdefault("r", sweep(
                pyramid, kp=(1.0,), kd=(2.0,), ics=4, seed=3, tf=TF, scheduler=addr,
                progress=False, routes=FAST)))  # fmt: skip
            th.start()
            pids = watch.run(os.getpid)  # worker address -> pid of its process
            deadline = time.time() + 60
            killed = False
            while time.time() < deadline and not killed and th.is_alive():
                busy = [w for w, ts in watch.processing().items() if ts and w in pids]
                if busy:
                    os.kill(pids[busy[0]], signal.SIGKILL)
                    killed = True
                time.sleep(0.02)
            th.join(timeout=300)
            assert killed, "the victim worker never held a point"
            assert out["r"].points == ref.points
            assert len(out["r"].points) == 4
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


@pytest.mark.slow
def test_done_when_20x20_sweep_local_cluster(pyramid):
    """The issue's 20 x 20 gain sweep of paper-pyramid on the default LocalCluster."""
    kp = tuple(float(f"{v:.12g}") for v in np.linspace(0.2, 3.8, 20))
    kd = tuple(float(f"{v:.12g}") for v in np.linspace(1.1, 12.0, 20))
    res = sweep(pyramid, kp=kp, kd=kd, tf=TF, progress=False, routes=FAST)
    assert len(res.points) == 400 and [p.index for p in res.points] == list(range(400))
    # the gain inequalities, decided here: kp < 4 - 4/kd^2 (m = 1)
    for p in res.points:
        assert p.admissible == (p.kp < 4 - 4 / p.kd**2)
