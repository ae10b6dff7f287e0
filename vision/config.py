"""The tracker's configuration: the ``vision:`` section of a scenario, as a pydantic model.

A file may be a tracker-only scenario (``name``, ``seed``, ``vision:``) or a full
ecosystem scenario with a ``vision:`` section; :class:`TrackerScenario` reads the first
and ignores an ecosystem's other sections, which the ecosystem's own schema checks.
Every field has a default, so ``vision: {}`` is a valid tracker.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from learning.controller import params_for
from learning.episodes import SECTION_7, check_order
from learning.records import check_printable
from vision.errors import ConfigError, VisionError

__all__ = [
    "CameraConfig",
    "EpisodeConfig",
    "MotionConfig",
    "RewardConfig",
    "RigConfig",
    "ServoConfig",
    "TrackerScenario",
    "VisionConfig",
    "parse_vision",
    "with_options",
]


class _Section(BaseModel):
    """Unknown keys refused; every number finite and inside the range its field documents."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)


class CameraConfig(_Section):
    """Where frames come from."""

    source: str = Field("synthetic", description="`synthetic`, `file:PATH` or `device:N`.")
    width: int = Field(
        352, gt=0, le=4096,
        description="Frame width W in pixels (asked of a device; the rig's width).",
    )
    height: int = Field(288, gt=0, le=4096, description="Frame height in pixels.")
    fps: float = Field(30.0, gt=0, le=240, description="Frames per second the tracker takes.")
    stall_timeout: float = Field(
        2.0, gt=0, le=600, description="A device with no new frame this long (s) has stopped."
    )

    @field_validator("source")
    @classmethod
    def _source(cls, v: str) -> str:
        kind, sep, arg = v.partition(":")
        if (
            v == "synthetic"
            or (sep and kind == "file" and arg)
            or (sep and kind == "device" and arg.isdigit())
        ):
            return v
        raise ValueError(f"expected 'synthetic', 'file:PATH' or 'device:N' (got {v!r})")

    @field_validator("width")
    @classmethod
    def _even(cls, v: int) -> int:
        if v % 2:
            raise ValueError(f"expected an even width, Alg. 1 folds the image at W/2 (got {v})")
        return v


class RigConfig(_Section):
    """The synthetic rig (§8): metronome, disc, backdrop, field of view, noise."""

    fov_deg: float = Field(
        48.0, gt=1, lt=170, description="Horizontal field of view of the camera (°)."
    )
    tempo_bpm: float = Field(
        60.0, gt=0, le=240, description="Metronome tempo: ticks (half swings) per minute."
    )
    swing_deg: float = Field(
        35.0, ge=0, le=80, description="Amplitude of the arm's swing from the vertical (°)."
    )
    arm_deg: float = Field(
        24.0, gt=0, le=170,
        description="Arm length, as the angle it spans seen from the camera (°).",
    )
    pivot_deg: float = Field(
        0.0, ge=-180, le=180,
        description="World angle of the metronome's pivot (°); 0 is the servo's neutral.",
    )
    pivot_below_px: float = Field(
        40.0, ge=-10_000, le=10_000,
        description="Pivot's distance below the bottom edge of the picture (px).",
    )
    disc_radius_px: float = Field(
        18.0, gt=1, le=2048, description="Radius of the black-and-white disc (px)."
    )
    noise_sigma: float = Field(
        2.0, ge=0, le=50, description="Sensor noise, standard deviation per channel (levels)."
    )
    fail_after_frames: int | None = Field(
        None,
        ge=0,
        le=10**9,
        description="Fault injection: the camera stops delivering frames after this many.",
    )


class ServoConfig(_Section):
    """The pan servo and its serial controller (Hitec HS-300 class by default)."""

    port: str = Field(
        "emulated",
        description="`emulated` (a pty with an emulated controller) or a pyserial port/URL.",
    )
    protocol: Literal["maestro", "ssc"] = Field(
        "maestro", description="Pololu Maestro compact protocol or Mini SSC II."
    )
    channel: int = Field(0, ge=0, le=127, description="Controller channel of the pan servo.")
    baudrate: int = Field(9600, gt=0, le=10_000_000, description="Serial speed.")
    neutral_us: float = Field(1500.0, gt=0, lt=4096, description="Pulse width at 0° (µs).")
    us_per_degree: float = Field(
        10.0, ge=0.1, le=100, description="Pulse change per degree (µs/°)."
    )
    min_us: float = Field(
        1100.0, gt=0, lt=4096, description="Hard clamp, lower end (µs); no command goes below."
    )
    max_us: float = Field(
        1900.0, gt=0, lt=4096, description="Hard clamp, upper end (µs); no command goes above."
    )
    maestro_speed: int = Field(
        0, ge=0, lt=16384, description="Maestro Set Speed (0.25 µs/10 ms; 0 = unlimited)."
    )
    servo_speed_dps: float = Field(
        315.0, gt=0, le=100_000,
        description="Emulated servo's turning speed (°/s); HS-300: 60° in 0.19 s.",
    )
    heartbeat_s: float | None = Field(
        1.0, ge=0.05, le=3600,
        description="Maestro only: ask Get Position at most this often while moving, so a "
                    "controller that stops answering ends the run (null: never).",
    )
    invert: bool = Field(False, description="The servo turns the camera left for positive angles.")
    disconnect_after_s: float | None = Field(
        None,
        gt=0,
        le=1e6,
        description="Fault injection (emulated only): the line disconnects at this time (s).",
    )

    @model_validator(mode="after")
    def _clamp(self) -> ServoConfig:
        if not self.min_us <= self.neutral_us <= self.max_us:
            raise ValueError(
                f"neutral_us: expected min_us <= neutral_us <= max_us "
                f"(got {self.min_us} <= {self.neutral_us} <= {self.max_us})"
            )
        return self


class MotionConfig(_Section):
    """Motion detection (§9)."""

    noise_threshold: float = Field(
        20.0, ge=0, le=255, description="j (Eq. 19) at or below this is noise."
    )
    moving_fraction: float = Field(
        0.15, gt=0, le=1, description="Camera moving when more than this fraction of pixels moved."
    )
    min_pixels: int = Field(
        20, ge=1, le=4096 * 4096, description="Fewer moving pixels than this is no motion."
    )


class RewardConfig(_Section):
    """Reward (Eq. 21) and §14's remedy."""

    kind: Literal["linear", "exponential"] = Field(
        "linear", description="`linear` is Eq. 21; `exponential` is §14's remedy."
    )
    k: float = Field(3.0, gt=0, le=100, description="Steepness of the exponential reward.")
    lost_penalty: float | None = Field(
        None,
        ge=0,
        le=1e6,
        description="If set, an action after which the target is lost earns -lost_penalty (§14).",
    )
    lost_after_s: float = Field(
        0.5, gt=0, le=3600,
        description="No motion this long (s), camera still, means the target is lost.",
    )
    search_after_s: float = Field(
        2.0,
        gt=0,
        le=3600,
        description="No decision this long (s), camera still: the camera returns to neutral "
                    "to find the target.",
    )


class EpisodeConfig(_Section):
    """Episode lengths: uniform over min..max in steps (2-4 s in 200 ms steps, §7)."""

    min_s: float = Field(SECTION_7[0], ge=0.01, le=3600, description="Shortest episode (s).")
    max_s: float = Field(SECTION_7[1], ge=0.01, le=3600, description="Longest episode (s).")
    step_s: float = Field(SECTION_7[2], ge=0.01, le=3600,
                          description="Granularity of episode lengths (s).")

    @model_validator(mode="after")
    def _order(self) -> EpisodeConfig:
        check_order(self.min_s, self.max_s, names=("min_s", "max_s"))
        return self


class VisionConfig(_Section):
    """The tracker: camera, servo, learning method, actions and reward."""

    method: str = Field("irc", description="Learning method, any name `learning.make` knows.")
    params: dict[str, Any] = Field(
        default_factory=dict, description="The method's hyperparameters."
    )
    actions_deg: list[float] = Field(
        default_factory=lambda: [0.0, 1.0, 2.0, 4.0, 8.0],
        description="Pan step sizes (°), the actions; the direction comes from the target's "
                    "motion.",
    )
    duration: float = Field(
        60.0, gt=0, le=1e6, description="Length of a tracker run (s, at most 1e6)."
    )
    realtime_priority: int | None = Field(
        10,
        ge=0,
        le=99,
        description=(
            "Real-time runs: ask for SCHED_FIFO at this priority (Linux); where refused, a "
            "higher time-sharing priority (nice -10), else the default with one logged line. "
            "0 or null: the default scheduling."
        ),
    )
    camera: CameraConfig = Field(default_factory=CameraConfig, description="Frame source.")
    rig: RigConfig = Field(default_factory=RigConfig, description="The synthetic rig.")
    servo: ServoConfig = Field(default_factory=ServoConfig, description="The pan servo.")
    motion: MotionConfig = Field(default_factory=MotionConfig, description="Motion detection.")
    reward: RewardConfig = Field(default_factory=RewardConfig, description="Reward.")
    episode: EpisodeConfig = Field(default_factory=EpisodeConfig, description="Episode lengths.")

    @field_validator("actions_deg")
    @classmethod
    def _actions(cls, v: list[float]) -> list[float]:
        if not v:
            raise ValueError("expected at least one pan step size (got an empty list)")
        if any(a > 90 for a in v):
            raise ValueError(f"expected step sizes of at most 90° (got {v})")
        if any(a < 0 for a in v):
            raise ValueError(
                f"expected step sizes >= 0, the direction comes from the target (got {v})"
            )
        if len(set(v)) != len(v):
            raise ValueError(f"expected distinct step sizes (got {v})")
        return v


class TrackerScenario(BaseModel):
    """A scenario file as the tracker reads it: its name, seed and ``vision:`` section."""

    model_config = ConfigDict(extra="ignore", allow_inf_nan=False)

    name: str = Field(
        "tracker", min_length=1, max_length=200,
        description="Scenario name, written in the manifest and ethograms (printable characters).",
    )

    @field_validator("name")
    @classmethod
    def _printable(cls, v: str) -> str:
        return check_printable(v)  # no terminal escapes echoed from a name
    seed: int = Field(0, ge=0, description="Seed of the run.")
    vision: VisionConfig = Field(description="The tracker.")


def _problems(exc: ValidationError, prefix: str) -> list[str]:
    out = []
    for e in exc.errors():
        loc = ".".join(str(p) for p in (prefix, *e["loc"]) if p != "")
        got = e.get("input")
        msg = e["msg"].removeprefix("Value error, ")
        out.append(f"{loc}: {msg}" + ("" if "got" in msg else f" (got {got!r})"))
    return out


def parse_vision(section: dict[str, Any] | VisionConfig | None) -> VisionConfig:
    """Validate a ``vision:`` mapping; raise :class:`ConfigError` naming each bad key."""
    if isinstance(section, VisionConfig):
        return section
    try:
        return VisionConfig.model_validate(section or {})
    except ValidationError as exc:
        raise ConfigError(_problems(exc, "vision")) from None


def with_options(
    cfg: VisionConfig,
    *,
    camera: str | None = None,
    servo: str | None = None,
    method: str | None = None,
    duration: float | None = None,
) -> VisionConfig:
    """``cfg`` with what the command line chose (None: keep the file's).

    Args:
        cfg: the scenario's ``vision:`` section.
        camera: the camera source.
        servo: the servo port.
        method: the learning method; the file's parameters are kept where it takes them.
        duration: seconds to track, > 0.

    Raises:
        VisionError: a duration not > 0.
        ConfigError: the result is no valid ``vision:`` section (each bad key named).
    """
    v = cfg.model_dump()
    if camera is not None:
        v["camera"]["source"] = camera
    if servo is not None:
        v["servo"]["port"] = servo
    if method is not None and method != v["method"]:
        v["params"], _ = params_for(method, v["params"])
        v["method"] = method
    if duration is not None:
        if duration <= 0:
            raise VisionError(f"--duration must be > 0 (got {duration})")
        v["duration"] = duration
    return parse_vision(v)
