"""`--set KEY.PATH=VALUE` on run, validate, sweep and track, through the real `ecosim` command."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from ecosim.errors import ScenarioError
from ecosim.scenario import Scenario
from ecosim.scenario import overrides as ov

ROOT = Path(__file__).resolve().parents[2]
STORM = ROOT / "scenarios" / "storm.yaml"


def ecosim(*args: str, cwd: Path = ROOT, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """The real `ecosim` console script of this environment."""
    exe = Path(sys.executable).with_name("ecosim")
    return subprocess.run([str(exe), *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, check=False)


class TestParse:
    """``--set`` items are KEY.PATH=VALUE with a YAML value."""

    def test_values_are_yaml(self):
        """Numbers, booleans, strings, lists and mappings come out typed."""
        got = ov.parse(["a.b=3", "a.c=0.5", "d=true", "e=fox", "f=[1, 2]", "g={x: 1}",
                        "adversaries[0].speed=2"])
        assert [o.value for o in got] == [3, 0.5, True, "fox", [1, 2], {"x": 1}, 2]
        assert got[-1].path == ("adversaries", 0, "speed")

    def test_malformed_items_are_all_named(self):
        """Every malformed item is reported, with the expected form."""
        with pytest.raises(ScenarioError) as info:
            ov.parse(["duration", "x.=1", "y=[1"])
        assert len(info.value.problems) == 3
        assert info.value.problems[0].startswith("--set duration: expected KEY.PATH=VALUE")
        assert "not valid YAML" in info.value.problems[2]


class TestOverrideModel:
    """Overrides are checked against the schema and validated like the file."""

    def test_nested_value_and_merge(self):
        """A leaf is replaced; a mapping is merged into its section."""
        sc = ov.override_model(Scenario(), ov.parse(["bots.count=7", "wind={mean: 1}"]))
        assert sc.bots.count == 7 and sc.wind.mean == 1 and sc.wind.gust_rate == 0.1

    def test_unknown_key_suggests(self):
        """The issue's own example, word for word."""
        with pytest.raises(ScenarioError, match=r"^--set bots.cout=3: unknown key 'cout' "
                                                r"\(did you mean 'count'\?\)$"):
            ov.override_model(Scenario(), ov.parse(["bots.cout=3"]))

    def test_every_problem_at_once(self):
        """Bad keys, a bad index and a bad value are reported together, each by its item."""
        with pytest.raises(ScenarioError) as info:
            ov.override_model(Scenario(), ov.parse([
                "bots.cout=3", "adversaries.4.count=1", "duration=0", "world.lines.x=1"]))
        lines = info.value.problems
        assert len(lines) == 4
        assert ("--set adversaries.4.count=1: adversaries has 1 item(s): "
                "expected an index 0..0 (got 4)") in lines
        assert "--set duration=0: expected a number > 0 (got 0)" in lines
        assert any(p.startswith("--set world.lines.x=1: world.lines is a list") for p in lines)


def test_validate_print_shows_every_default_with_overrides(tmp_path: Path) -> None:
    """`validate --print` is the resolved scenario: overrides in, every default filled in."""
    (tmp_path / "min.yaml").write_text("name: tiny\nbots: {count: 5}\n")
    proc = ecosim("validate", "min.yaml", "--print", "--set", "bots.arrival_rate=0.5",
                  "--set", "controller.params={beta: 0.3}", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    data = yaml.safe_load(proc.stdout)
    assert data == Scenario.model_validate(data).model_dump(mode="json")  # complete
    assert data["bots"]["count"] == 5 and data["bots"]["arrival_rate"] == 0.5
    assert data["controller"]["params"] == {"beta": 0.3}
    assert data["sunlight"]["day_length"] == 120.0  # a default the file never named


def test_validate_refuses_bad_override_naming_it(tmp_path: Path) -> None:
    """Exit 2, the override named, no traceback."""
    proc = ecosim("validate", str(STORM), "--set", "bots.cout=3", "--set", "seed=-1")
    assert proc.returncode == 2
    assert "--set bots.cout=3: unknown key 'cout' (did you mean 'count'?)" in proc.stderr
    assert "--set seed=-1: expected a number >= 0 (got -1)" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_validate_reports_file_and_method_problems_together(tmp_path: Path) -> None:
    """A bad method is reported with the schema's problems, not after they are fixed."""
    (tmp_path / "bad.yaml").write_text("bots: {count: -1}\ncontroller: {method: telepathy}\n")
    proc = ecosim("validate", "bad.yaml", "--set", "bots.cout=1", cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert lines[0].startswith("bad.yaml:1:15: bots.count: expected a number >= 0")
    assert lines[1].startswith("bad.yaml:2:22: controller.method: expected one of ")
    assert lines[2] == "--set bots.cout=1: unknown key 'cout' (did you mean 'count'?)"
    assert lines[3] == "error: bad.yaml: 3 problems; nothing was run"
    proc = ecosim("validate", "bad.yaml", "--method", "nope", cwd=tmp_path)
    assert proc.returncode == 2 and "--method: expected one of " in proc.stderr
    assert len(proc.stderr.splitlines()) == 4  # bots.count, controller.method, --method, summary


@pytest.mark.slow
def test_run_with_set_records_the_resolved_scenario(tmp_path: Path) -> None:
    """docs/ecosystem.md's `--set bots.arrival_rate=0` works; the manifest has the result."""
    proc = ecosim("run", str(STORM), "--duration", "5", "--out", str(tmp_path), "--quiet",
                  "--set", "bots.arrival_rate=0", "--set", "bots.count=12")
    assert proc.returncode == 0, proc.stderr
    (run_dir,) = tmp_path.iterdir()
    m = json.loads((run_dir / "manifest.json").read_text())
    assert m["scenario_resolved"]["bots"]["arrival_rate"] == 0
    assert m["scenario_resolved"]["bots"]["count"] == 12
    assert m["overrides"] == ["bots.arrival_rate=0", "bots.count=12"]
    assert "--set bots.arrival_rate=0" in (ROOT / "docs" / "ecosystem.md").read_text()


@pytest.mark.slow
def test_sweep_set_reaches_every_run_and_names_bad_keys(tmp_path: Path) -> None:
    """`sweep --set` overrides every run's scenario; a bad key is named by its item."""
    (tmp_path / "sw.yaml").write_text(
        "name: s\nduration: 4\nseeds: [0, 1]\nmethods: {irc: {}}\n")
    bad = ecosim("sweep", "sw.yaml", "--dry-run", "--set", "bots.cout=3", cwd=tmp_path)
    assert bad.returncode == 2
    assert "--set bots.cout=3: unknown key 'cout' (did you mean 'count'?)" in bad.stderr
    proc = ecosim("sweep", "sw.yaml", "--workers", "1", "--quiet", "--out", "out",
                  "--set", "bots.count=9", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    manifests = sorted((tmp_path / "out" / "runs").rglob("manifest.json"))
    assert len(manifests) == 2
    for m in manifests:
        assert json.loads(m.read_text())["scenario_resolved"]["bots"]["count"] == 9


@pytest.mark.slow
def test_track_set(tmp_path: Path) -> None:
    """`track --set` changes the tracker's configuration; a typo is named."""
    metronome = str(ROOT / "scenarios" / "metronome.yaml")
    bad = ecosim("track", metronome, "--set", "vision.cmaera.fps=3")
    assert bad.returncode == 2
    assert "--set vision.cmaera.fps=3: unknown key 'cmaera' (did you mean 'camera'?)" in bad.stderr
    proc = ecosim("track", metronome, "--faster-than-real-time", "--duration", "2", "--quiet",
                  "--out", str(tmp_path), "--set", "vision.camera.fps=12")
    assert proc.returncode == 0, proc.stderr
    (run_dir,) = tmp_path.iterdir()
    assert json.loads((run_dir / "manifest.json").read_text())["vision"]["camera"]["fps"] == 12
