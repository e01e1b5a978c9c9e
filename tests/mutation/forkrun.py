"""Run many pytest jobs on mutated package copies from one pre-loaded interpreter (a script).

Usage: ``python forkrun.py JOBS.json RESULTS.json WORKERS TIMEOUT``.  JOBS is a list of
``{"name", "dir", "nodes"[, "tb"]}`` (``tb``: pytest's ``--tb`` style, default ``auto``); each job
runs ``pytest.main(nodes)`` in a forked child whose
``sys.path`` starts with ``dir`` (where the copy ``dir/bearcert`` lives).  numpy, scipy, flint,
mpmath, sympy, cvxpy, networkx, hypothesis and pytest are imported once here, before any fork; ``bearcert`` never
is, so each child imports its own copy.  This saves the interpreter start-up and those imports
(about 0.8 s of CPU) per mutant.  A child that exceeds TIMEOUT seconds is killed and reported
as timed out.  Results: ``{name: {"rc", "timed_out", "output", "where"}}``, ``where`` the files
of every ``bearcert`` module the child imported (all must lie in its copy).
"""

from __future__ import annotations

import gc
import json
import os
import signal
import sys
import time


def _preload() -> None:
    import cvxpy  # noqa: F401  (the SDP proposals of lyapunov.py: ~0.3 s per child otherwise)
    import flint  # noqa: F401
    import hypothesis  # noqa: F401
    import mpmath  # noqa: F401
    import networkx  # noqa: F401  (bearcert.model.graph: ~0.35 s per child otherwise)
    import numpy  # noqa: F401
    import pytest  # noqa: F401
    import scipy.integrate  # noqa: F401
    import scipy.linalg  # noqa: F401
    import scipy.optimize  # noqa: F401
    import scipy.spatial  # noqa: F401
    import sympy  # noqa: F401
    import threadpoolctl  # noqa: F401

    assert not any(m == "bearcert" or m.startswith("bearcert.") for m in sys.modules)


def _child(job: dict, log: str) -> None:
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    sys.path.insert(0, job["dir"])
    os.environ["PYTHONPATH"] = job["dir"]
    rc = 3
    try:
        import pytest

        tb = f"--tb={job.get('tb', 'auto')}"
        args = ["-q", "-x", "--no-header", "-p", "no:cacheprovider", tb]
        rc = int(pytest.main(args + list(job["nodes"])))
        mods = [
            m for m in sys.modules.values() if getattr(m, "__name__", "").startswith("bearcert")
        ]
        with open(os.path.join(job["dir"], "where.txt"), "w") as fh:
            fh.write("\n".join(sorted({str(getattr(m, "__file__", "")) for m in mods})))
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(rc)


def main(jobs_path: str, out_path: str, workers: int, timeout: float) -> None:
    _preload()
    # the pre-loaded heap to the permanent generation: pytest's gc.collect() calls at session end
    # (unraisableexception plugin) otherwise traverse it in every child, about 1.2 s of CPU each,
    # and touch every page (copy-on-write faults)
    gc.freeze()
    with open(jobs_path) as fh:
        jobs = json.load(fh)
    pending = list(jobs)
    running: dict[int, tuple[dict, float, str]] = {}
    results: dict[str, dict] = {}
    while pending or running:
        while pending and len(running) < workers:
            job = pending.pop(0)
            log = os.path.join(job["dir"], "pytest.log")
            pid = os.fork()
            if pid == 0:  # child
                _child(job, log)
            running[pid] = (job, time.monotonic(), log)
        pid, status = os.waitpid(-1, os.WNOHANG)
        if pid == 0:
            now = time.monotonic()
            for p, (job, t0, _log) in list(running.items()):
                if now - t0 > timeout:
                    os.kill(p, signal.SIGKILL)
                    os.waitpid(p, 0)
                    results[job["name"]] = {"rc": -1, "timed_out": True, "output": "", "where": []}
                    del running[p]
            time.sleep(0.02)
            continue
        job, _t0, log = running.pop(pid)
        with open(log, errors="replace") as fh:
            out = fh.read()[-4000:]
        rc = os.waitstatus_to_exitcode(status)
        wpath = os.path.join(job["dir"], "where.txt")
        where = []
        if os.path.exists(wpath):
            with open(wpath) as fh:
                where = fh.read().split("\n")
        results[job["name"]] = {"rc": rc, "timed_out": False, "output": out, "where": where}
    with open(out_path, "w") as fh:
        json.dump(results, fh)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4]))
