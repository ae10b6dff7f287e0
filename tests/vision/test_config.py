"""The ``vision:`` section: defaults, and errors that name the key, the expectation and the
value; the command line's options on top of it."""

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
            r"vision\.camera\.source: expected 'synthetic', 'file:PATH' or 'device:N'"
            r" \(got 'webcam'\)",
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


def test_command_line_options_replace_the_files_choices() -> None:
    """Camera, servo, method and duration from the command line; the file's parameters are
    kept where the new method takes them (irc -> rcrc keeps beta, drops alpha)."""
    from vision.config import with_options

    cfg = parse_vision({"method": "irc", "params": {"alpha": 0.3, "beta": 0.7}, "duration": 9})
    c = with_options(cfg, camera="device:1", servo="/dev/ttyACM3", method="rcrc", duration=2.5)
    assert (c.camera.source, c.servo.port, c.method, c.duration) == (
        "device:1", "/dev/ttyACM3", "rcrc", 2.5)
    assert c.params == {"beta": 0.7}
    assert with_options(cfg, method="irc") == cfg and with_options(cfg).params == cfg.params


@pytest.mark.parametrize(
    ("options", "error", "message"),
    [
        ({"duration": 0.0}, "VisionError", r"--duration must be > 0 \(got 0.0\)"),
        ({"camera": "webcam"}, "ConfigError", r"vision\.camera\.source: expected 'synthetic'"),
    ],
)
def test_bad_command_line_options_name_the_option(options, error, message) -> None:
    """A duration not > 0 names --duration; a bad camera names the key it sets."""
    import vision.errors
    from vision.config import with_options

    with pytest.raises(getattr(vision.errors, error), match=message):
        with_options(parse_vision({}), **options)


@pytest.mark.parametrize(
    ("section", "options", "message"),
    [
        ({"method": "nope"}, {}, "unknown learning method 'nope'"),
        ({"servo": {"port": "/dev/ttyACM3"}}, {"faster_than_real_time": True},
         r"--faster-than-real-time needs a synthetic or file camera .*servo '/dev/ttyACM3'"),
        ({"camera": {"source": "device:0"}}, {"faster_than_real_time": True},
         r"needs a synthetic or file camera .*\(got camera 'device:0'"),
        ({}, {"record": "video.avi"}, r"\.mp4"),
    ],
)
def test_a_run_that_cannot_start_is_refused_in_the_caller(section, options, message) -> None:
    """vision.process.check_start: the method, real hardware faster than real time, and
    the record path are refused before a process starts or a file is written."""
    import learning
    from vision.process import check_start

    with pytest.raises(learning.EcosimError, match=message):
        check_start(parse_vision(section), **options)
    check_start(parse_vision({}), faster_than_real_time=True)  # the defaults can start


def test_the_rig_config_names_the_rigs_own_fields_and_defaults() -> None:
    """vision.devices builds the RigSpec from the RigConfig by field name: every field
    (but the fault injection) is one of RigSpec's, with the same default."""
    import dataclasses

    from vision.config import RigConfig
    from vision.rig import RigSpec

    spec = {f.name: f.default for f in dataclasses.fields(RigSpec)}
    config = RigConfig().model_dump(exclude={"fail_after_frames"})
    assert config == {k: spec[k] for k in config}
