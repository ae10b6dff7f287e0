"""The tracker's devices, opened together: the SimPy clock, the servo (real or emulated
on a pty), the camera (device, file or synthetic rig panned by that servo) and the
motion detector.  The tracker (:mod:`vision.tracker`) and the Gymnasium env
(:mod:`vision.env`) open them the same way.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import simpy
import simpy.rt

from vision.cameras import Camera, open_camera, parse_source
from vision.config import VisionConfig
from vision.emulator import EmulatedController
from vision.errors import CameraError, VisionError
from vision.motion import MotionDetector
from vision.rig import RigSpec
from vision.servo import Servo, ServoSpec, open_servo

__all__ = ["Devices", "open_devices"]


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
    c = cfg
    kind, _ = parse_source(c.camera.source)
    if faster_than_real_time and (kind == "device" or c.servo.port != "emulated"):
        raise VisionError(
            "--faster-than-real-time needs a synthetic or file camera and the emulated servo "
            f"(got camera {c.camera.source!r}, servo {c.servo.port!r})"
        )
    env = simpy.Environment() if faster_than_real_time else simpy.rt.RealtimeEnvironment(
        strict=False)
    spec = ServoSpec(
        neutral_us=c.servo.neutral_us,
        us_per_degree=c.servo.us_per_degree,
        min_us=c.servo.min_us,
        max_us=c.servo.max_us,
    )
    opened: list = []
    try:
        emulator = None
        port = c.servo.port
        if port == "emulated":
            emulator = EmulatedController(
                spec, servo_speed_dps=c.servo.servo_speed_dps, clock=lambda: env.now
            )
            opened.append(emulator)
            port = emulator.port
        beat = {"heartbeat_s": c.servo.heartbeat_s} if c.servo.protocol == "maestro" else {}
        servo = open_servo(
            port, c.servo.protocol, spec, channel=c.servo.channel, baudrate=c.servo.baudrate,
            **beat,
        )
        opened.append(servo)
        if c.servo.protocol == "maestro" and c.servo.maestro_speed:
            servo.set_speed(c.servo.maestro_speed)
        servo.neutral()
        if emulator is not None:
            emulator.drain()
        if beat:  # a frozen or absent Maestro is found before the run starts
            servo.check_responds()
        sign = -1.0 if c.servo.invert else 1.0
        pan = (
            (lambda t: sign * emulator.angle_at(t, c.servo.channel))
            if emulator
            else (lambda t: sign * servo.angle)
        )
        rig = RigSpec(
            width=c.camera.width,
            height=c.camera.height,
            fov_deg=c.rig.fov_deg,
            pan_range_deg=max(abs(spec.min_deg), abs(spec.max_deg)),
            tempo_bpm=c.rig.tempo_bpm,
            swing_deg=c.rig.swing_deg,
            arm_deg=c.rig.arm_deg,
            pivot_deg=c.rig.pivot_deg,
            pivot_below_px=c.rig.pivot_below_px,
            disc_radius_px=c.rig.disc_radius_px,
            noise_sigma=c.rig.noise_sigma,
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
        W = camera.width
        if W % 2:
            raise CameraError(
                f"camera {camera.name} gives an odd width {W}; Alg. 1 needs an even W"
            )
    except BaseException:
        for dev in reversed(opened):
            try:
                dev.close()
            except Exception:  # noqa: BLE001, S110 - the first problem is the one raised
                pass
        raise
    detector = MotionDetector(
        camera.width,
        camera.height,
        noise_threshold=c.motion.noise_threshold,
        moving_fraction=c.motion.moving_fraction,
        min_pixels=c.motion.min_pixels,
    )
    return Devices(env, servo, emulator, camera, detector, sign, W)
