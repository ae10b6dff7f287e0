"""vision: the monocular tracker of Henry's thesis (§8-10) on a servo over a serial line.

Entry points::

    vision.run_tracker(config, run_dir, faster_than_real_time=True, duration=300, seed=1)
    handle = vision.spawn_tracker(section, run_dir, duration=60, seed=1)  # own process
    handle.wait()  # -> "complete" | "failed" | "interrupted"
"""

from vision.config import TrackerScenario, VisionConfig, parse_vision
from vision.errors import CameraError, ConfigError, ServoError, VisionError
from vision.process import TrackerProcess, spawn_tracker
from vision.tracker import Tracker, run_tracker

__all__ = [
    "CameraError",
    "ConfigError",
    "ServoError",
    "Tracker",
    "TrackerProcess",
    "TrackerScenario",
    "VisionConfig",
    "VisionError",
    "parse_vision",
    "run_tracker",
    "spawn_tracker",
]
