"""Ctrl-C while `ecosim` is still importing its commands: exit 130, no traceback.

(issue 11, class 5)
"""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest
from procs import signal_when

ROOT = Path(__file__).resolve().parents[2]


def _importing(pid: int, lib: str) -> bool:
    try:
        return lib in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


@pytest.mark.slow
@pytest.mark.parametrize("lib", ["numpy", "pyarrow", "pydantic"])
def test_ctrl_c_during_start_up_imports_exits_130_quietly(lib: str) -> None:
    """SIGINT once `lib` is being loaded (mid start-up): exit 130, nothing on stderr."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "ecosim", "run", str(ROOT / "scenarios" / "calm.yaml"),
         "--duration", "1000", "--out", "/nonexistent-never-written"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)

    def importing() -> bool:
        assert proc.poll() is None, "the command ended before the signal"
        return _importing(proc.pid, lib)

    _, err = signal_when(proc, signal.SIGINT, importing, 30, f"{lib} to be loaded", every=0.001)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
