"""`ecosim sweep --scheduler ADDRESS` that is no scheduler: one clear line, sweep.json failed.

Issue 11, class 11: a closed port, a malformed address and an HTTP server (a real one, on
127.0.0.1) each end within the connect timeout, without a traceback.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from http.server import HTTPServer, SimpleHTTPRequestHandler
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

SWEEP = ("name: x\nkind: problem\noverrides: {problem: mdp18x8, episodes: 5}\nseeds: 1\n"
         "methods: {irc: {}}\n")


@pytest.fixture
def http_address():
    """A real HTTP server on a free local port (it never speaks Dask)."""
    server = HTTPServer(("127.0.0.1", 0), SimpleHTTPRequestHandler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


@pytest.mark.parametrize("address, message", [
    ("tcp://127.0.0.1:1", "cannot reach the Dask scheduler at tcp://127.0.0.1:1 within 2 s"),
    ("nonsense", "--scheduler 'nonsense': not a scheduler address"),
    ("http", "sent no Dask handshake within 2 s"),
])
def test_a_bad_scheduler_fails_fast_with_one_line(
        address: str, message: str, http_address: str, tmp_path: Path) -> None:
    """Exit 2 with one `error:` line in seconds; sweep.json says failed and why."""
    if address == "http":
        address = http_address
    sw = tmp_path / "sw.yaml"
    sw.write_text(SWEEP)
    proc = subprocess.run(
        [sys.executable, "-m", "ecosim", "sweep", str(sw), "--scheduler", address,
         "--connect-timeout", "2", "--out", str(tmp_path / "out")],
        capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], lines
    sweep = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert sweep["status"] == "failed" and message in sweep["reason"]
