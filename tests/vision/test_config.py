"""The ``vision:`` section: defaults, and errors that name the key, the expectation and the value."""

from __future__ import annotations

import pytest

from vision.config import TrackerScenario, VisionConfig, parse_vision
from vision.errors import ConfigError


def test_an_empty_section_is_the_thesis_rig() -> None:
    """Defaults: 352x288 at 30 Hz, HS-300 clamp 1100-1900 us, Eq. 21, episodes 2-4 s."""
    c = parse_vision({})
    assert (c.camera.width, c.camera.height, c.camera.fps) == (352, 288, 30.0)
    assert (c.servo.min_us, c.servo.neutral_us, c.servo.max_us) == (1100.0, 1500.0, 1900.0)
    assert c.reward.kind == "linear" and c.reward.lost_penalty is None
    assert (c.episode.min_s, c.episode.max_s, c.episode.step_s) == (2.0, 4.0, 0.2)


@pytest.mark.parametrize(
    ("section", "message"),
    [
        (
            {"camera": {"source": "webcam"}},
            r"vision\.camera\.source: expected 'synthetic', 'file:PATH' or 'device:N' \(got 'webcam'\)",
        ),
        ({"camera": {"width": 351}}, r"vision\.camera\.width: expected an even width"),
        ({"actions_deg": [1, -2]}, r"vision\.actions_deg: expected step sizes >= 0"),
        ({"actions_deg": []}, r"vision\.actions_deg: expected at least one pan step size"),
        (
            {"servo": {"neutral_us": 2000}},
            r"vision\.servo: neutral_us: expected min_us <= neutral_us <= max_us",
        ),
        ({"servo": {"protocol": "pwm"}}, r"vision\.servo\.protocol: .*'maestro' or 'ssc'"),
        (
            {"episode": {"min_s": 3, "max_s": 2}},
            r"vision\.episode: max_s: expected at least min_s \(3\) \(got 2\)",
        ),
        ({"rig": {"tempo": 60}}, r"vision\.rig\.tempo: Extra inputs are not permitted"),
    ],
)
def test_bad_values_name_the_key(section: dict, message: str) -> None:
    """Each mistake is reported with its key path and what was expected."""
    with pytest.raises(ConfigError, match=message):
        parse_vision(section)


def test_every_problem_is_reported_at_once() -> None:
    """Two mistakes, two lines."""
    with pytest.raises(ConfigError) as info:
        parse_vision({"camera": {"fps": 0}, "duration": -1})
    assert len(info.value.problems) == 2


def test_a_full_ecosystem_scenario_is_read_for_its_vision_section() -> None:
    """Other top-level sections are left to the ecosystem's schema."""
    sc = TrackerScenario.model_validate(
        {"name": "storm", "seed": 4, "bots": {"count": 9}, "vision": {"method": "random"}}
    )
    assert (sc.name, sc.seed, sc.vision.method) == ("storm", 4, "random")
    assert isinstance(sc.vision, VisionConfig)
