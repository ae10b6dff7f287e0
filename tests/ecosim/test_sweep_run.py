"""Sweeps on real Dask clusters: end to end, resume, failures, dead workers, external cluster."""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from procs import signal_when, wait_for

import analysis
from ecosim.sweep import (
    local_cluster,
    plan_from_text,
    read_sweep_manifest,
    register_kind,
    run_sweep,
)
from ecosim.sweep.task import run_dir_of
from learning.ethogram import EthogramRecorder
from learning.records import Manifest, read_manifest, write_ethogram

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "thesis.yaml"


# -- a test run kind: fails on chosen seeds, or kills its worker on a first attempt ---------
def flaky_prepare(base, overrides, *, method, params, seed, duration):
    return {"seed": seed, "method": method, "fail": seed in overrides.get("fail_seeds", []),
            "die_marker": overrides.get("die_marker"), "sleep": overrides.get("sleep", 0.0),
            "gate": overrides.get("gate")}


def _wait_at_gate(gate: dict) -> None:
    """The first ``gate["pass"]`` runs to start go through; later ones wait until the file
    ``open`` appears in ``gate["dir"]``.  Runs take their places by creating ``slot-i``
    files, so a test knows how many runs can complete before it opens the gate."""
    folder = Path(gate["dir"])
    i = 0
    while True:
        try:
            os.close(os.open(folder / f"slot-{i}", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            break
        except FileExistsError:
            i += 1
    while i >= gate["pass"] and not (folder / "open").exists():
        time.sleep(0.05)


def flaky_run(config, task_dir):
    if config["fail"]:
        raise RuntimeError(f"boom on seed {config['seed']}")
    marker = config.get("die_marker")
    if marker and not Path(marker).exists():
        Path(marker).write_text(str(os.getpid()))
        os._exit(3)  # the worker process dies mid-task
    if config.get("gate"):
        _wait_at_gate(config["gate"])
    time.sleep(config["sleep"])
    run_dir = Path(task_dir) / "run"
    m = Manifest(run_dir, method=config["method"], params={}, seed=config["seed"])
    rec = EthogramRecorder(0)
    rec.record(0.0, 1, None, [1, 2], 0, [0.0, 0.0], None, 1.0, 0.5)
    write_ethogram(run_dir, 0, rec.finish(), {"method": config["method"]})
    m.finish("complete")
    return {"status": "complete", "run_dir": str(run_dir)}


register_kind("flaky", prepare=f"{__name__}:flaky_prepare", run=f"{__name__}:flaky_run")


@pytest.fixture(scope="module")
def cluster():
    """One LocalCluster for the module, as `ecosim sweep` builds it: two worker processes."""
    c = local_cluster(2)
    yield c
    c.close()


def _ecosim(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ecosim", *args], capture_output=True,
                          text=True, check=False, timeout=120, **kw)


def _sweep(cluster, text: str, out: Path):
    """Plan the sweep ``text`` and run it on the module's cluster into ``out``."""
    return run_sweep(plan_from_text(text), out, scheduler=cluster.scheduler_address,
                     progress=False)


def test_small_ecosystem_sweep_end_to_end(cluster, tmp_path: Path) -> None:
    """2 methods x 2 seeds of the ecosystem: four complete run directories and a manifest."""
    res = _sweep(cluster, f"name: small\nscenario: {SCENARIO}\nduration: 6\nseeds: 2\n"
                          "grid: {beta: [0.5]}\nmethods: {irc: {}, rcrc: {}}\n", tmp_path / "out")
    assert (res.total, res.complete, res.failed, res.skipped) == (4, 4, 0, 0)
    sweep = read_sweep_manifest(tmp_path / "out")
    assert sweep["status"] == "complete" and sweep["counts"] == {"complete": 4}
    for e in sweep["runs"]:
        manifest = read_manifest(tmp_path / "out" / e["run_dir"])
        assert manifest["status"] == "complete"
        assert manifest["params"] == e["params"] == {"beta": 0.5}
        assert set(e) >= {"status", "seconds", "worker", "run_dir"} and "ethogram" not in e
    df = analysis.load(tmp_path / "out")
    assert set(df["method"]) == {"irc", "rcrc"} and df["run"].nunique() == 4
    assert df.groupby("run", observed=True)["seed"].first().sort_values().tolist() == [0, 0, 1, 1]


def test_rerun_skips_complete_runs_and_redoes_changed_ones(cluster, tmp_path: Path) -> None:
    """A second run skips every complete run; a changed configuration is run again."""
    text = ("name: p\nkind: problem\noverrides: {problem: bandit, episodes: 3}\nseeds: 2\n"
            "methods: {irc: {}}\n")
    out = tmp_path / "out"
    _sweep(cluster, text, out)
    started = {e["run_id"]: read_manifest(out / e["run_dir"])["started"]
               for e in read_sweep_manifest(out)["runs"]}
    again = _sweep(cluster, text, out)
    assert (again.skipped, again.complete) == (2, 2)
    assert {e["run_id"]: read_manifest(out / e["run_dir"])["started"]
            for e in read_sweep_manifest(out)["runs"]} == started
    changed = _sweep(cluster, text.replace("episodes: 3", "episodes: 4"), out)
    assert (changed.skipped, changed.complete) == (0, 2)


def test_failing_run_is_recorded_and_others_go_on(cluster, tmp_path: Path) -> None:
    """A run that raises is failed with its traceback; the others complete; a re-run redoes it."""
    text = "name: f\nkind: flaky\noverrides: {fail_seeds: [1]}\nseeds: 3\nmethods: {random: {}}\n"
    out = tmp_path / "out"
    res = _sweep(cluster, text, out)
    assert (res.complete, res.failed) == (2, 1)
    bad = next(e for e in read_sweep_manifest(out)["runs"] if e["seed"] == 1)
    assert bad["status"] == "failed" and bad["reason"] == "RuntimeError: boom on seed 1"
    manifest = read_manifest(out / bad["run_dir"])
    assert manifest["status"] == "failed"
    assert "raise RuntimeError" in manifest["traceback"]
    assert "boom on seed 1" in manifest["traceback"]
    fixed = _sweep(cluster, text.replace("[1]", "[]"), out)
    assert (fixed.skipped, fixed.complete, fixed.failed) == (2, 3, 0)  # only the failed one redone


def test_a_dead_worker_is_replaced_and_its_run_retried(cluster, tmp_path: Path) -> None:
    """A worker process that dies mid-run is restarted and the run completes on a retry."""
    marker = tmp_path / "died-once"
    text = (f"name: d\nkind: flaky\noverrides: {{die_marker: '{marker}'}}\nseeds: 1\n"
            "methods: {random: {}}\n")
    res = _sweep(cluster, text, tmp_path / "out")
    assert marker.exists(), "the first attempt should have killed its worker"
    entry = read_sweep_manifest(tmp_path / "out")["runs"][0]
    assert res.complete == 1 and entry["status"] == "complete"
    assert entry["worker"].split(":")[1] != marker.read_text()  # done by another process


def _cli_driver() -> tuple[list[str], dict[str, str]]:
    """The `ecosim` command run by a one-line driver that first imports this module.

    The flaky kind lives in this test module; a sitecustomize-free way to register it in
    the subprocess is to import this module before the CLI starts.
    """
    here = Path(__file__).parent  # this module, and the tests' helpers (procs) above it
    path = os.pathsep.join([str(here), str(here.parent), os.environ.get("PYTHONPATH", "")])
    driver = [sys.executable, "-c",
              f"import sys, {__name__}; from ecosim.cli import main; sys.exit(main(sys.argv[1:]))"]
    return driver, {**os.environ, "PYTHONPATH": path}


def _start_flaky_sweep(tmp_path: Path, name: str, gate: str = "",
                       **popen) -> tuple[Path, Path, subprocess.Popen]:
    """`ecosim sweep` of six half-second flaky runs on one worker: (sweep file, out, process).

    ``gate`` (YAML for the flaky kind's ``gate`` override) holds runs back at a gate."""
    sw = tmp_path / "sw.yaml"
    held = f", gate: {gate}" if gate else ""
    sw.write_text(f"name: {name}\nkind: flaky\noverrides: {{sleep: 0.5{held}}}\nseeds: 6\n"
                  "methods: {random: {}}\n")
    out = tmp_path / "out"
    driver, env = _cli_driver()
    proc = subprocess.Popen([*driver, "sweep", str(sw), "--out", str(out), "--workers", "1"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            **popen)
    return sw, out, proc


def _complete_on_disk(out: Path) -> dict[str, str]:
    """The runs in ``out`` whose own manifests say complete: run id -> their start time.

    The runs' manifests, not ``sweep.json``: that one is rewritten at most every half
    second, so it may lag the runs (and a sweep killed with SIGKILL never catches up);
    a resumed sweep, too, reads the runs' own folders.
    """
    found = {}
    for task_dir in sorted((out / "runs").glob("*")):
        run_dir = run_dir_of(task_dir)
        try:
            manifest = read_manifest(run_dir) if run_dir else {}
        except (OSError, json.JSONDecodeError):
            continue
        if manifest.get("status") == "complete":
            found[task_dir.name] = manifest["started"]
    return found


def _completed(out: Path, n: int):
    """A condition for ``wait_for``: n runs in ``out`` are complete."""
    return lambda: len(_complete_on_disk(out)) >= n


def test_killed_sweep_resumes(tmp_path: Path) -> None:
    """`ecosim sweep` killed with SIGKILL mid-way; running it again does only what is left."""
    gate = tmp_path / "gate"
    gate.mkdir()
    sw, out, proc = _start_flaky_sweep(tmp_path, "k", f"{{dir: '{gate}', pass: 2}}",
                                       start_new_session=True)
    try:  # two runs complete, the third waits at the gate, three are queued
        wait_for(_completed(out, 2), 60, "two complete runs", every=0.1)
        wait_for(lambda: (gate / "slot-2").exists(), 60, "the third run to start", every=0.1)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    started = _complete_on_disk(out)
    done = set(started)
    assert len(done) == 2
    counted = read_sweep_manifest(out)["counts"].get("complete", 0)
    assert counted <= 2  # it may lag the runs, never run ahead of them
    (gate / "open").touch()
    driver, env = _cli_driver()
    again = subprocess.run([*driver, "sweep", str(sw), "--out", str(out), "--workers", "2"],
                           env=env, capture_output=True, text=True, check=False, timeout=120)
    assert again.returncode == 0, again.stderr
    assert (f"6/6 runs complete ({len(done)} already done, {6 - len(done)} run now, 0 failed)"
            in again.stdout)
    final = read_sweep_manifest(out)
    assert all(e["status"] == "complete" for e in final["runs"])
    assert {e["run_id"]: read_manifest(out / e["run_dir"])["started"]
            for e in final["runs"] if e["run_id"] in done} == started
    assert set(_complete_on_disk(out)) == {e["run_id"] for e in final["runs"]}


def test_external_scheduler_and_two_worker_processes(tmp_path: Path) -> None:
    """A scheduler and two workers started as separate processes run a sweep given its address."""
    sched_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen(["dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)]
    try:
        wait_for(sched_file.exists, 30, "the scheduler file", every=0.1)
        wait_for(lambda: "address" in sched_file.read_text(), 30, "the scheduler's address",
                 every=0.1)
        for _ in range(2):
            procs.append(subprocess.Popen(
                ["dask", "worker", "--scheduler-file", str(sched_file), "--nthreads", "1",
                 "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
        address = json.loads(sched_file.read_text())["address"]
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        sw = tmp_path / "sw.yaml"
        sw.write_text("name: x\nkind: problem\noverrides: {problem: mdp18x8, episodes: 40}\n"
                      "seeds: 3\nmethods: {irc: {}, mc: {}}\n")
        res = _ecosim("sweep", str(sw), "--scheduler", address, "--out", str(tmp_path / "out"))
        assert res.returncode == 0, res.stderr
        assert "6/6 runs complete" in res.stdout
        sweep = read_sweep_manifest(tmp_path / "out")
        pids = {int(e["worker"].split(":")[1]) for e in sweep["runs"]}
        assert pids <= {p.pid for p in procs[1:]} and len(pids) == 2
        assert sweep["scheduler"] == address
    finally:
        for p in reversed(procs):
            os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


def test_sigterm_stops_the_sweep_cleanly(tmp_path: Path) -> None:
    """SIGTERM (or Ctrl-C) marks queued runs pending, says how to resume, exits 130."""
    _, out, proc = _start_flaky_sweep(tmp_path, "t")
    _, err = signal_when(proc, signal.SIGTERM, _completed(out, 1), 60, "a complete run",
                         every=0.1)
    assert proc.returncode == 130
    assert "interrupted; run the same command again to resume" in err and "Traceback" not in err
    sweep = read_sweep_manifest(out)
    assert sweep["status"] == "interrupted"
    assert "queued" not in sweep["counts"] and sweep["counts"].get("pending", 0) >= 1


def test_closing_the_client_hides_only_closed_comm_tracebacks(caplog) -> None:
    """While a sweep closes its client, tornado's log of a closed comm is dropped (the race of
    dask/distributed#7331, seen by the test above about one time in ten); other errors, and
    closed comms outside the close, are still logged."""
    from distributed.comm.core import CommClosedError

    from ecosim.sweep.engine import _closed_comms_quiet

    log = logging.getLogger("tornado.application")

    def fail(exc: BaseException) -> None:
        try:
            raise exc
        except BaseException:
            log.exception("Exception in callback")

    with caplog.at_level(logging.ERROR, logger="tornado.application"):
        with _closed_comms_quiet():
            fail(CommClosedError("in <TCP (closed) ConnectionPool.gather>: Stream is closed"))
            fail(ValueError("a real bug"))
        fail(CommClosedError("after the close"))
    assert [type(r.exc_info[1]).__name__ for r in caplog.records] == ["ValueError",
                                                                     "CommClosedError"]
    assert str(caplog.records[1].exc_info[1]) == "after the close"
