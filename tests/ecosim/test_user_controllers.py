"""A user's controller, `module:Class` or an `ecosim.controllers` entry point, through the real
`ecosim` command: run, validate, and sweeps on Dask workers (local and `--scheduler`)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from ecosim.world.tables import ACTION_SETS

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "greedy_controller.py"
BIN = Path(sys.executable).parent


def ecosim(*args: str, cwd: Path, env: dict | None = None, timeout: float = 300):
    """The real `ecosim` console script (which, unlike `python -m`, does not add cwd)."""
    return subprocess.run([str(BIN / "ecosim"), *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, check=False, env=env)


def clean_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["NO_COLOR"] = "1"
    return env


@pytest.fixture
def project(tmp_path: Path) -> Path:
    """A folder that alone holds the module `mypolicies` (nowhere else on any sys.path)."""
    home = tmp_path / "project"
    home.mkdir()
    shutil.copy(EXAMPLE, home / "mypolicies.py")
    (home / "scenario.yaml").write_text(
        "name: mine\nduration: 8\nbots: {count: 40}\nadversaries: []\nstorms: {rate: 0}\n"
        "controller: {method: 'mypolicies:Greedy', params: {epsilon: 0.2}}\n")
    return home


def test_scenario_method_module_class_runs(project: Path, tmp_path: Path) -> None:
    """`controller.method: mypolicies:Greedy` beside the scenario runs from another folder."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    proc = ecosim("run", str(project / "scenario.yaml"), "--out", "runs", "--quiet",
                  cwd=elsewhere, env=clean_env())
    assert proc.returncode == 0, proc.stderr
    (run_dir,) = (elsewhere / "runs").iterdir()
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["method"] == "mypolicies:Greedy" and manifest["params"] == {"epsilon": 0.2}
    files = sorted((run_dir / "ethograms").glob("*.parquet"))
    table = pq.read_table(files[-1])
    steps = table.to_pandas().groupby(["agent", "t"]).agg(s=("s", "first"), a=("a", sorted),
                                                          d=("d", "sum"))
    events = pq.read_table(run_dir / "events.parquet").to_pandas()
    ended = events[(events["kind"] == "episode_end")
                   & (events["episode"] == int(files[-1].stem.split("-")[1]))]
    # the world's count of the episode's decision steps; each offers Table 7's A(s), one
    # row per action, one of them chosen
    assert ended["steps"].tolist() == [len(steps)]
    assert steps["a"].tolist() == [sorted(ACTION_SETS[s]) for s in steps["s"]]
    assert table.num_rows == sum(len(ACTION_SETS[s]) for s in steps["s"]) and (steps.d == 1).all()
    assert set(table.column("method").to_pylist()) == {"mypolicies:Greedy"}


def test_bad_references_are_refused_with_their_fix(project: Path) -> None:
    """A missing module, class or a bad parameter: exit 2, the fix named, no traceback."""
    cases = {
        "nomodule:Greedy": "cannot import module 'nomodule'",
        "mypolicies:Nope": "module 'mypolicies' has no 'Nope'",
        "mypolicies:math": "expected a subclass of learning.Controller",
    }
    for method, message in cases.items():
        proc = ecosim("validate", "scenario.yaml", "--method", method, cwd=project,
                      env=clean_env())
        assert proc.returncode == 2 and message in proc.stderr, proc.stderr
        assert "Traceback" not in proc.stderr
    proc = ecosim("validate", "scenario.yaml", "--set", "controller.params.epsilon=fast",
                  cwd=project, env=clean_env())
    assert proc.returncode == 2
    assert "--set controller.params.epsilon=fast: 'epsilon' must be a number (got 'fast')" \
        in proc.stderr


def test_entry_point_name_works_with_method(tmp_path: Path) -> None:
    """An installed package's `ecosim.controllers` entry point is a method name."""
    site = tmp_path / "site"
    (site / "eppolicies").mkdir(parents=True)
    shutil.copy(EXAMPLE, site / "eppolicies" / "__init__.py")
    info = site / "eppolicies-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: eppolicies\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[ecosim.controllers]\ngreedy = eppolicies:Greedy\n")
    env = {**clean_env(), "PYTHONPATH": str(site)}
    proc = ecosim("validate", str(ROOT / "scenarios" / "calm.yaml"), "--method", "greedy",
                  cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    assert "method greedy" in proc.stdout
    listed = subprocess.run(
        [sys.executable, "-c", "import learning; print(learning.method_names())"],
        capture_output=True, text=True, env=env, cwd=tmp_path, check=True)
    assert "'greedy'" in listed.stdout


SWEEP = """\
name: mine-sweep
scenario: scenario.yaml
duration: 6
seeds: [0, 1]
methods:
  "mypolicies:Greedy": {label: GREEDY, params: {epsilon: 0.1}}
"""


def _sweep_ok(project: Path, *extra: str) -> dict:
    (project / "sweep.yaml").write_text(SWEEP)
    proc = ecosim("sweep", "sweep.yaml", "--out", "out", "--quiet", *extra, cwd=project,
                  env=clean_env(), timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    sweep = json.loads((project / "out" / "sweep.json").read_text())
    assert [e["status"] for e in sweep["runs"]] == ["complete", "complete"]
    assert sweep["shipped_modules"] == ["mypolicies.py"]
    files = sorted((project / "out" / "runs").rglob("*.parquet"))
    ethograms = [pq.read_table(f) for f in files if f.parent.name == "ethograms"]
    rows = [t for t in ethograms if t.num_rows]
    assert rows, "no swarm decided in any run"
    assert {m for t in rows for m in t.column("method").to_pylist()} == {"mypolicies:Greedy"}
    return sweep


@pytest.mark.slow
def test_sweep_on_a_local_cluster(project: Path) -> None:
    """A module that exists only in the project folder runs on LocalCluster workers."""
    _sweep_ok(project, "--workers", "2")


@pytest.mark.slow
def test_sweep_on_a_scheduler_whose_workers_never_saw_the_folder(project: Path,
                                                                 tmp_path: Path) -> None:
    """Workers started elsewhere (other cwd, no PYTHONPATH) get the module shipped to them."""
    where = tmp_path / "cluster"
    where.mkdir()
    env = clean_env()
    sched_file = where / "scheduler.json"
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(sched_file)], cwd=where, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        procs.append(subprocess.Popen(
            [str(BIN / "dask"), "worker", address, "--nthreads", "1", "--nworkers", "1",
             "--no-dashboard", "--local-directory", str(where / "worker")],
            cwd=where, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        probe = subprocess.run(  # the worker really cannot import the module by itself
            [sys.executable, "-c", "import mypolicies"], cwd=where, env=env, capture_output=True)
        assert probe.returncode != 0
        _wait_for_worker(address)
        sweep = _sweep_ok(project, "--scheduler", address)
        assert sweep["scheduler"] == address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def _wait_for_worker(address: str) -> None:
    from distributed import Client

    with Client(address, timeout="30s") as client:
        client.wait_for_workers(1, timeout=60)
