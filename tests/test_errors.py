"""One error family: positioned problems under EcosimError, in every package."""

from __future__ import annotations

import pickle

import pytest

from ecosim.errors import ScenarioError
from ecosim.run_writer import WriterError
from ecosim.scenario import load
from ecosim.sweep.kinds import KindProblem
from learning.errors import EcosimError, Problem, ProblemsError
from vision.errors import ConfigError


def test_problem_prints_file_line_col_key_and_message():
    """A Problem is its printed line and keeps its parts."""
    p = Problem("expected a number (got 'x')", ("world", "size"), "a.yaml:3:5")
    assert p == "a.yaml:3:5: world.size: expected a number (got 'x')"
    assert (p.message, p.path, p.where) == (
        "expected a number (got 'x')", ("world", "size"), "a.yaml:3:5")
    assert pickle.loads(pickle.dumps(p)).path == ("world", "size")  # noqa: S301 - our own bytes


@pytest.mark.parametrize("cls", [ScenarioError, ConfigError, KindProblem])
def test_every_problems_error_shares_the_base(cls):
    """Scenario, tracker-config and run-kind errors are ProblemsErrors with Problem lists."""
    arg = [((), "bad")] if cls is KindProblem else ["bad"]
    exc = cls(arg)
    assert isinstance(exc, ProblemsError) and isinstance(exc, EcosimError)
    assert [type(p) for p in exc.problems] == [Problem]


def test_scenario_problems_carry_their_position(tmp_path):
    """A refused scenario's problems know their file position and key path."""
    f = tmp_path / "bad.yaml"
    f.write_text("world:\n  size: -3\n")
    with pytest.raises(ScenarioError) as info:
        load(f)
    positioned = [p for p in info.value.problems if p.path]
    assert positioned, info.value.problems
    assert all(p.where.startswith(f"{f}:") for p in positioned)


def test_kind_problem_keeps_its_one_line_message():
    """KindProblem joins its problems with '; ' and names the top level '<top>'."""
    exc = KindProblem([(("controller", "params"), "bad"), ((), "top")])
    assert str(exc) == "controller.params: bad; <top>: top"
    assert exc.problems[0].path == ("controller", "params")


def test_writer_error_is_in_the_family():
    """WriterError is an EcosimError (one line at the CLI) and still a RuntimeError."""
    assert issubclass(WriterError, EcosimError) and issubclass(WriterError, RuntimeError)
