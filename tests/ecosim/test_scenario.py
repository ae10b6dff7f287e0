"""Scenario loading: every bad-input class gives its positioned message; good files load."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import BaseModel, ConfigDict, Field

from ecosim.errors import ScenarioError
from ecosim.scenario import Scenario, load, load_model, loads
from ecosim.scenario.yamlpos import parse

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted((ROOT / "scenarios").glob("*.yaml"))


def _problems(text: str) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        loads(text, filename="s.yaml")
    return info.value.problems


def test_minimal_scenario_takes_defaults() -> None:
    """A two-line scenario fills every other field with its documented default."""
    sc, _ = loads("name: tiny\nseed: 3\n", filename="s.yaml")
    assert (sc.name, sc.seed, sc.bots.count) == ("tiny", 3, Scenario().bots.count)


def test_empty_file_is_the_default_scenario() -> None:
    """An empty file is a valid scenario made of defaults only."""
    assert loads("", filename="s.yaml")[0] == Scenario()


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_scenarios_load(path: Path) -> None:
    """Every scenario in scenarios/ validates as shipped."""
    assert load(path).name == path.stem


@pytest.mark.parametrize(("text", "expected"), [
    # a misspelt key, at its line, with a 'did you mean'
    pytest.param("bots:\n  cuont: 3\n",
                 "s.yaml:2:3: bots.cuont: unknown key (got 'cuont'); did you mean 'count'?",
                 id="unknown-key-close"),
    # a key given twice in one mapping, pointing at the first
    pytest.param("seed: 1\nname: a\nseed: 2\n",
                 "s.yaml:3:1: seed: duplicate key (first given at line 1, column 1)",
                 id="duplicate-key"),
    # a string where a number belongs: the key, the type expected and the value
    pytest.param("duration: long\n",
                 "s.yaml:1:11: duration: expected a valid number (got 'long')", id="wrong-type"),
    # a value outside its range: the bound and the value
    pytest.param("lightning:\n  kill_chance: 1.5\n",
                 "s.yaml:2:16: lightning.kill_chance: expected a number <= 1 (got 1.5)",
                 id="out-of-range"),
    # max swarm size < min, on max_size's line
    pytest.param("bots:\n  swarm:\n    min_size: 5\n    max_size: 3\n",
                 "s.yaml:4:15: bots.swarm.max_size: expected at least min_size (5) (got 3)",
                 id="swarm-max-below-min"),
    # a tower outside the world, at that tower, with its coordinates
    pytest.param("world:\n  width: 100\n  lines:\n    - towers:\n        - {x: 10, y: 10}\n"
                 "        - {x: 500, y: 10}\n",
                 "s.yaml:6:11: world.lines[0].towers[1]: expected a tower inside the world "
                 "[0, 100] x [0, 1000] (got (500, 10))", id="tower-outside-world"),
    # a decision step longer than the shortest episode
    pytest.param("decision_step: 3\n",
                 "s.yaml:1:16: decision_step: expected at most episode.min (2 s) (got 3)",
                 id="decision-step-too-long"),
    # a list at the top
    pytest.param("- 1\n- 2\n", "s.yaml:1:1: expected a mapping of keys at the top (got a list)",
                 id="top-level-not-a-mapping"),
])
def test_one_problem_is_reported_at_its_position(text: str, expected: str) -> None:
    """A file with one mistake gives exactly one problem: file:line:col, key, expected, got."""
    (p,) = _problems(text)
    assert p == expected


def test_unknown_key_without_a_close_one_lists_the_known() -> None:
    """An unknown key far from any known key lists the keys the section accepts."""
    (p,) = _problems("wind:\n  zzz: 1\n")
    assert p.startswith("s.yaml:2:3: wind.zzz: unknown key (got 'zzz'); expected one of: ")
    assert "gust_rate" in p


def test_no_coercion_of_strings_or_booleans() -> None:
    """Quoted numbers and booleans are refused for numeric keys (strict types)."""
    probs = _problems("bots:\n  count: '5'\nduration: true\n")
    assert [p.split(": ")[1] for p in probs] == ["bots.count", "duration"]


def test_yaml_syntax_error_has_a_position() -> None:
    """Broken YAML is reported at the position the parser stopped."""
    (p,) = _problems("bots: [1, 2\nseed: 3\n")
    assert p.startswith("s.yaml:2:5: YAML syntax error: ")


def test_every_problem_is_reported_at_once_in_file_order() -> None:
    """Problems in different sections are all collected, sorted by line."""
    probs = _problems("seed: -1\nbots:\n  count: x\n  cout: 1\nwind: {mean: -2}\n")
    assert [p.split(":")[1] for p in probs] == ["1", "3", "4", "5"]


def test_unknown_method_lists_the_known_names() -> None:
    """An unknown controller method names every method learning.make knows."""
    (p,) = _problems("controller:\n  method: telepathy\n")
    assert p.startswith("s.yaml:2:11: controller.method: expected one of ")
    assert "random" in p and p.endswith("(got 'telepathy')")


def test_bad_controller_parameter_is_caught_by_building_one() -> None:
    """A parameter the method refuses is reported before anything runs."""
    (p,) = _problems("controller:\n  method: random\n  params: {beta: 2}\n")
    assert p.startswith("s.yaml:3:12: controller.params.beta: random: unknown parameter(s) 'beta'")


def test_safe_loader_refuses_python_tags() -> None:
    """YAML tags that would build Python objects are a syntax problem, never executed."""
    (p,) = _problems("name: !!python/object/apply:os.system ['true']\n")
    assert p.startswith("s.yaml:1:7: name: YAML tag "
                        "'tag:yaml.org,2002:python/object/apply:os.system' is not allowed")


def test_missing_file() -> None:
    """A file that does not exist is a ScenarioError, not a traceback."""
    with pytest.raises(ScenarioError, match=r"nope\.yaml: no such file"):
        load("nope.yaml")


def test_merge_keys_expand() -> None:
    """YAML merge keys work and own keys override merged ones."""
    located = parse("d: &d {count: 7, sensor_range: 9}\nbots: {<<: *d, count: 3}\n")
    assert located.data["bots"] == {"sensor_range": 9, "count": 3}


class _Tracker(BaseModel):
    model_config = ConfigDict(extra="forbid")
    width: int = Field(352, gt=0)
    fps: float = 15.0


def test_load_model_is_generic(tmp_path: Path) -> None:
    """load_model validates any pydantic model with the same positioned messages."""
    f = tmp_path / "t.yaml"
    f.write_text("width: 352\nfsp: 10\n")
    with pytest.raises(ScenarioError,
                       match=r"t\.yaml:2:1: fsp: unknown key \(got 'fsp'\); did you mean 'fps'\?"):
        load_model(f, _Tracker)
    f.write_text("width: 100\n")
    assert load_model(f, _Tracker).width == 100
