"""The tracker's devices, opened together: the SimPy clock, the servo (real or emulated
on a pty), the camera (device, file or synthetic rig panned by that servo) and the
motion detector.  The tracker (:mod:`vision.tracker`) and the Gymnasium env
(:mod:`vision.env`) open them the same way.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import simpy
import simpy.rt

from vision.cameras import Camera, open_camera, parse_source
from vision.config import ServoConfig, VisionConfig
from vision.emulator import EmulatedController
from vision.errors import CameraError, VisionError
from vision.motion import MotionDetector
from vision.rig import RigSpec
from vision.servo import Servo, ServoSpec, open_servo

__all__ = ["Devices", "check_simulated_time", "open_devices"]


@dataclasses.dataclass
class Devices:
    """Open devices of one tracker run.

    Attributes:
        env: ``simpy.Environment`` (faster than real time) or a ``RealtimeEnvironment``.
        servo: the pan servo.
        emulator: the emulated controller behind ``servo`` (None for a real one).
        camera: the frame source.
        detector: motion measurement for the camera's frame size.
        sign: -1 when the servo is mounted inverted, else 1.
        W: frame width (even, Alg. 1).
    """

    env: simpy.Environment
    servo: Servo
    emulator: EmulatedController | None
    camera: Camera
    detector: MotionDetector
    sign: float
    W: int

    def sync(self) -> None:
        """Wait until the emulated controller has taken every command sent."""
        if self.emulator is not None:
            self.emulator.drain()

    def close(self) -> None:
        """Close servo, emulator and camera (each at most once)."""
        self.servo.close()
        if self.emulator is not None:
            self.emulator.close()
        self.camera.close()


def open_devices(cfg: VisionConfig, *, faster_than_real_time: bool,
                 rng: np.random.Generator) -> Devices:
    """Open what ``cfg`` names; the servo is sent to neutral.  If a later device fails to
    open, the ones already open are closed again.

    Raises:
        VisionError: faster than real time with a real camera or servo; a camera or
            servo that cannot be opened.
    """
    check_simulated_time(cfg, faster_than_real_time)
    env = simpy.Environment() if faster_than_real_time else simpy.rt.RealtimeEnvironment(
        strict=False)
    spec = _servo_spec(cfg.servo)
    opened: list = []
    try:
        servo, emulator = _open_servo(cfg.servo, spec, env, opened)
        sign = -1.0 if cfg.servo.invert else 1.0
        pan = (
            (lambda t: sign * emulator.angle_at(t, cfg.servo.channel))
            if emulator
            else (lambda t: sign * servo.angle)
        )
        camera = _open_camera(cfg, spec, pan, rng, opened)
    except BaseException:
        for dev in reversed(opened):
            try:
                dev.close()
            except Exception:  # noqa: BLE001, S110 - the first problem is the one raised
                pass
        raise
    m = cfg.motion
    detector = MotionDetector(
        camera.width,
        camera.height,
        noise_threshold=m.noise_threshold,
        moving_fraction=m.moving_fraction,
        min_pixels=m.min_pixels,
    )
    return Devices(env, servo, emulator, camera, detector, sign, camera.width)


def check_simulated_time(cfg: VisionConfig, faster_than_real_time: bool) -> None:
    """Refuse faster than real time with a real camera or servo (:class:`VisionError`)."""
    kind, _ = parse_source(cfg.camera.source)
    if faster_than_real_time and (kind == "device" or cfg.servo.port != "emulated"):
        raise VisionError(
            "--faster-than-real-time needs a synthetic or file camera and the emulated servo "
            f"(got camera {cfg.camera.source!r}, servo {cfg.servo.port!r})"
        )


def _servo_spec(s: ServoConfig) -> ServoSpec:
    return ServoSpec(
        neutral_us=s.neutral_us, us_per_degree=s.us_per_degree, min_us=s.min_us, max_us=s.max_us
    )


def _open_servo(
    s: ServoConfig, spec: ServoSpec, env: simpy.Environment, opened: list
) -> tuple[Servo, EmulatedController | None]:
    """The servo (on an emulated controller's pty for ``emulated``), sent to neutral and,
    for a Maestro, asked once whether it answers."""
    emulator = None
    port = s.port
    if port == "emulated":
        emulator = EmulatedController(
            spec, servo_speed_dps=s.servo_speed_dps, clock=lambda: env.now
        )
        opened.append(emulator)
        port = emulator.port
    beat = {"heartbeat_s": s.heartbeat_s} if s.protocol == "maestro" else {}
    servo = open_servo(port, s.protocol, spec, channel=s.channel, baudrate=s.baudrate, **beat)
    opened.append(servo)
    if s.protocol == "maestro" and s.maestro_speed:
        servo.set_speed(s.maestro_speed)
    servo.neutral()
    if emulator is not None:
        emulator.drain()
    if beat:  # a frozen or absent Maestro is found before the run starts
        servo.check_responds()
    return servo, emulator


def _open_camera(
    c: VisionConfig,
    spec: ServoSpec,
    pan: Callable[[float], float],
    rng: np.random.Generator,
    opened: list,
) -> Camera:
    """The camera (the synthetic rig panned by ``pan``); its width must be even (Alg. 1)."""
    rig = RigSpec(
        width=c.camera.width,
        height=c.camera.height,
        pan_range_deg=max(abs(spec.min_deg), abs(spec.max_deg)),
        **c.rig.model_dump(exclude={"fail_after_frames"}),  # RigConfig's fields are RigSpec's
    )
    camera = open_camera(
        c.camera.source,
        rig=rig,
        pan=pan,
        rng=rng,
        fps=c.camera.fps,
        stall_timeout=c.camera.stall_timeout,
        fail_after=c.rig.fail_after_frames,
    )
    opened.append(camera)
    if camera.width % 2:
        raise CameraError(
            f"camera {camera.name} gives an odd width {camera.width}; Alg. 1 needs an even W"
        )
    return camera
