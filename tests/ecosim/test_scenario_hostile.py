"""Hostile and extreme scenario files (issue 11, classes 6-9), through the real command.

Each case must exit 2 within seconds, with ``file:line:col`` where the file has one, and
run nothing.  The unit tests at the bottom pin the loader's limits without a process.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ecosim.errors import ScenarioError
from ecosim.scenario import loads
from ecosim.scenario.loader import MAX_FILE_BYTES, read_text
from ecosim.scenario.yamlpos import MAX_VALUES, parse

ROOT = Path(__file__).resolve().parents[2]


def _ecosim(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ecosim", *args], capture_output=True,
                          text=True, timeout=timeout, check=False, start_new_session=True)


def _alias_bomb(levels: int = 9) -> str:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\nname: bomb\n"


CASES = {
    # class 6: hostile files
    "alias bomb": (_alias_bomb(), "x.yaml:6:1: a5: more than 200000 values once aliases"),
    "deep nesting": ("a: " + "[" * 5000 + "]" * 5000 + "\n", "nesting deeper than 50 levels"),
    "NUL byte": ("name: a\x00b\n", "x.yaml:1:8: character U+0000 is not allowed"),
    "ESC byte": ("name: x\nseed: 1 \x1b[2J\n", "x.yaml:2:9: character U+001B is not allowed"),
    "not UTF-8": (b"name: \xff\xfe\n", "x.yaml:1:7: not UTF-8 text"),
    "too big": ("#" * (MAX_FILE_BYTES + 10) + "\n", "files are limited to 1 MB"),
    # class 7: non-finite and extreme values
    "duration inf": ("duration: .inf\n",
                     "x.yaml:1:11: duration: expected a finite number (got inf)"),
    "event rate 1e300": ("storms: {rate: 1e300}\n", "storms.rate: expected a number <= 100 "),
    "tiny decision step": ("decision_step: 1.0e-300\n",
                           "decision_step: expected a number >= 0.001"),
    "episode max inf": ("episode: {max: .inf}\n", "episode.max: expected a finite number"),
    "world width inf": ("world: {width: .inf}\n", "world.width: expected a finite number"),
    "NaN wind": ("wind: {mean: .nan}\n", "wind.mean: expected a finite number (got nan)"),
    "a billion bots": ("bots: {count: 1000000000}\n", "bots.count: expected a number <= 10000000"),
    "trajectory 1e-9": ("output: {trajectory_interval: 1e-9}\n",
                        "expected 0 (off) or at least 0.01"),
    # class 9: terminal escapes in a name (YAML's own \e escape)
    "escape in name": ('name: "red\\e[31mtext"\n',
                       "x.yaml:1:7: name: expected printable characters only"),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_hostile_scenarios_exit_2_with_a_position(case: str, tmp_path: Path) -> None:
    """`ecosim run` refuses each file (through the same checks as validate); nothing is written."""
    text, message = CASES[case]
    path = tmp_path / "x.yaml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    for cmd in (["run", str(path), "--out", str(tmp_path / "out")],):
        proc = _ecosim(*cmd)
        assert proc.returncode == 2, (cmd, proc.stderr)
        assert message in proc.stderr, proc.stderr
        assert "Traceback" not in proc.stderr and "Error:" not in proc.stderr
    assert not (tmp_path / "out").exists()
    assert "\x1b" not in proc.stderr  # nothing raw echoed back to the terminal


@pytest.mark.slow
@pytest.mark.parametrize("special", ["fifo", "/dev/zero", "directory"])
def test_only_regular_files_are_read(special: str, tmp_path: Path) -> None:
    """A FIFO (which would block forever), /dev/zero (endless) and a folder: exit 2 at once."""
    if special == "fifo":
        path = tmp_path / "pipe.yaml"
        os.mkfifo(path)
        what = "is a FIFO"
    elif special == "directory":
        path, what = tmp_path, "is a directory"
    else:
        path, what = Path("/dev/zero"), "is a character device"
    proc = _ecosim("run", str(path), "--out", str(tmp_path / "out"), timeout=30)
    assert proc.returncode == 2 and what in proc.stderr, proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize("value", ["inf", "1e400", "-5", "nan"])
def test_command_line_duration_must_be_finite(value: str, tmp_path: Path) -> None:
    """`--duration inf` / `1e400` (which is inf) / `nan` / negative: refused, named."""
    proc = _ecosim("run", str(ROOT / "scenarios" / "storm.yaml"), "--duration", value,
                   "--out", str(tmp_path))
    assert proc.returncode == 2, proc.stderr
    assert "--duration: expected" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.slow
def test_a_run_too_big_for_memory_is_refused_with_the_figure(tmp_path: Path) -> None:
    """Within the schema but beyond this machine: the estimate and the memory available."""
    path = tmp_path / "big.yaml"
    path.write_text("name: big\nbots:\n  count: 10000000\n  arrival_rate: 1000\nduration: 1e8\n")
    proc = _ecosim("validate", str(path))
    assert proc.returncode == 2, proc.stderr
    assert "big.yaml:4:17: bots.arrival_rate: the run would need about" in proc.stderr
    assert "GiB is available; refused before it starts" in proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize("where", ["file", "under a file", "read-only"])
def test_out_that_cannot_hold_a_run_is_one_line(where: str, tmp_path: Path) -> None:
    """--out naming a file, a path under a file, or a read-only folder: one `error:` line."""
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    if where == "file":
        out, expect = blocker, "is a file; give --out a directory"
    elif where == "under a file":
        out, expect = blocker / "sub", "is under"
    else:
        out = tmp_path / "ro"
        out.mkdir()
        mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k,ro", "tmpfs", str(out)],
                                 capture_output=True, text=True, check=False)
        if mounted.returncode != 0:  # not root: a plain read-only folder does the same
            out.chmod(0o555)
            if os.access(out, os.W_OK):
                pytest.skip(f"cannot make a read-only folder here: {mounted.stderr.strip()}")
        expect = "cannot create a run directory there"
    try:
        proc = _ecosim("run", str(ROOT / "scenarios" / "calm.yaml"), "--duration", "2",
                       "--out", str(out))
    finally:
        if where == "read-only":
            subprocess.run(["umount", str(out)], capture_output=True, check=False)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and expect in lines[0], proc.stderr


def test_no_power_lines_is_a_documented_control() -> None:
    """`world.lines: []` validates; the reference says what such a world means."""
    sc, _ = loads("name: empty\nworld: {lines: []}\n")
    assert sc.world.lines == []
    assert "An empty list is allowed, as a control" in (ROOT / "docs" / "scenarios.md").read_text()


@pytest.mark.parametrize("text, value", [
    ("x: 1e-3", 0.001), ("x: 1E5", 100000.0), ("x: -2e+3", -2000.0), ("x: .5e1", 5.0),
    ("x: 1.5", 1.5), ("x: 12", 12), ("x: 1e", "1e"), ("x: e5", "e5"), ("x: 1_000.5", 1000.5),
])
def test_floats_read_as_yaml_1_2(text: str, value: object) -> None:
    """`1e-3` is a number (YAML 1.1 would read a string); non-numbers stay strings."""
    assert parse(text).data == {"x": value}


def test_an_alias_bomb_stops_at_the_value_budget() -> None:
    """Nine levels of nine aliases would be 387 million values: refused at MAX_VALUES."""
    located = parse(_alias_bomb())
    assert located.data is None and f"more than {MAX_VALUES} values" in located.problems[0].message


def test_the_largest_file_still_reads(tmp_path: Path) -> None:
    """Exactly MAX_FILE_BYTES is read; one byte more is refused with the limit."""
    p = tmp_path / "x.yaml"
    p.write_text("#" * (MAX_FILE_BYTES - 1) + "\n")
    assert len(read_text(p)) == MAX_FILE_BYTES
    p.write_text("#" * MAX_FILE_BYTES + "\n")
    with pytest.raises(ScenarioError, match="limited to 1 MB"):
        read_text(p)
