"""The small things a new user hits on day one, through the real `ecosim` command."""

from __future__ import annotations

import os
import pty
import re
import subprocess
import sys
from pathlib import Path

import pytest
from procs import read_pty

ROOT = Path(__file__).resolve().parents[1]
ECOSIM = str(Path(sys.executable).with_name("ecosim"))
COLOUR = re.compile(r"\x1b\[[0-9;]*(3[0-9]|9[0-7]|38;[0-9;]+)m")


def ecosim(*args: str, cwd: Path = ROOT, env: dict | None = None, timeout: float = 300):
    return subprocess.run([ECOSIM, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, check=False, env=env)


def on_a_terminal(*args: str, env: dict) -> str:
    """Run `ecosim` with stdout on a real pseudo-terminal; what it printed."""
    main, sub = pty.openpty()
    proc = subprocess.Popen([ECOSIM, *args], stdout=sub, stderr=sub, env=env)
    os.close(sub)
    out = read_pty(main, proc, timeout=60)
    proc.wait(timeout=60)
    os.close(main)
    return out.decode()


def test_help_is_plain_when_piped() -> None:
    """No box drawing and no escape codes when stdout is not a terminal."""
    for args in (["--help"], ["run", "--help"], ["sweep", "--help"]):
        proc = ecosim(*args)
        assert proc.returncode == 0
        assert not set("╭╮╰╯│─") & set(proc.stdout), proc.stdout
        assert "\x1b[" not in proc.stdout
        assert "Usage: ecosim" in proc.stdout


def test_help_on_a_terminal_is_rich_and_honours_no_color() -> None:
    """On a terminal the panels are drawn; NO_COLOR takes the colours away."""
    env = {k: v for k, v in os.environ.items() if k != "NO_COLOR"}
    env.update(TERM="xterm-256color", COLUMNS="100")
    rich = on_a_terminal("--help", env=env)
    assert "╭" in rich and COLOUR.search(rich)
    plain = on_a_terminal("--help", env={**env, "NO_COLOR": "1"})
    assert "╭" in plain and not COLOUR.search(plain)


def test_docs_command_is_listed_and_works(tmp_path: Path) -> None:
    """docs/scenarios.md tells users to run `ecosim docs`: it is in the help and writes."""
    assert re.search(r"^\s+docs\s+Regenerate docs/scenarios.md", ecosim("--help").stdout, re.M)
    proc = ecosim("docs", "--out", str(tmp_path / "scenarios.md"))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "scenarios.md").read_text() == (ROOT / "docs" / "scenarios.md").read_text()
    assert "`ecosim docs`" in (ROOT / "docs" / "scenarios.md").read_text()


def test_docs_cite_the_thesis_not_a_missing_file() -> None:
    """No document points at spec/thesis.txt, which is not in the repository."""
    assert not (ROOT / "spec" / "thesis.txt").exists()
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        assert "spec/thesis.txt" not in doc.read_text(), doc.name
    assert "*Reinforcement Learning in\nBiologically-Inspired Collective Robotics: A Rough Set " \
           "Approach*" in (ROOT / "docs" / "learning.md").read_text()


def test_bench_methods_writes_under_runs_and_is_quiet(tmp_path: Path) -> None:
    """Default output runs/bench-methods; --quiet prints only the final line."""
    proc = ecosim("bench-methods", "-p", "maze", "-m", "random", "--seeds", "1", "--episodes",
                  "3", "--evals", "1", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    assert proc.stdout.startswith("bench-methods: 1 runs in ")
    assert (tmp_path / "runs" / "bench-methods" / "summary.csv").is_file()
    assert not (tmp_path / "bench-methods").exists()


@pytest.mark.slow
def test_report_of_a_single_run_has_no_other_methods_title(tmp_path: Path) -> None:
    """`ecosim report` on one run titles its figure by the method, not "OTHER methods"."""
    run = ecosim("run", str(ROOT / "scenarios" / "storm.yaml"), "--duration", "12", "--quiet",
                 "--out", "runs", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    (run_dir,) = (tmp_path / "runs").iterdir()
    proc = ecosim("report", str(run_dir), "--out", "report", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    md = (tmp_path / "report" / "report.md").read_text()
    assert "OTHER" not in md
    assert "## IRC: normalised average reward" in md
