"""The camera's pan servo behind a serial servo controller, spoken to with pyserial.

A hobby servo of the Hitec HS-300 class takes a pulse of about 1100-1900 µs (neutral
1500 µs) and turns about ±40° over that range.  Two standard serial protocols drive it:

* the Pololu Maestro **compact protocol**: Set Target ``0x84, channel, low7, high7`` with
  the target in quarter-microseconds split into two 7-bit bytes; Set Speed ``0x87``
  (units of 0.25 µs per 10 ms, 0 = unlimited); Get Position ``0x90, channel`` answered
  by two bytes (quarter-microseconds, low byte first); Get Errors ``0xA1`` answered by two
  bytes of error bits;
* the **Mini SSC II** protocol: ``0xFF, servo, position`` with position 0-254 (127 is
  neutral) spread over the servo's range.

Every command goes through :meth:`ServoSpec.clamp_us`: no byte sequence this module
writes ever asks for a pulse outside ``[min_us, max_us]``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections.abc import Iterator
from typing import Any

import serial

from vision.errors import ServoError

__all__ = [
    "MaestroServo",
    "MiniSSCServo",
    "Servo",
    "ServoSpec",
    "encode_maestro_get_errors",
    "encode_maestro_get_position",
    "encode_maestro_set_speed",
    "encode_maestro_set_target",
    "encode_ssc",
    "open_servo",
]

SET_TARGET = 0x84
SET_SPEED = 0x87
GET_POSITION = 0x90
GET_ERRORS = 0xA1
SSC_SYNC = 0xFF


@dataclasses.dataclass(frozen=True)
class ServoSpec:
    """Pulse/angle calibration of one servo and its hard clamp.

    Attributes:
        neutral_us: pulse width at 0° (µs).
        us_per_degree: pulse change per degree (µs/°); HS-300: 400 µs over 40°.
        min_us: the hard clamp's lower end (µs); commands never go below it.
        max_us: the hard clamp's upper end (µs).
        ssc_half_range_us: Mini SSC II positions 0 and 254 are neutral ∓ this (µs).
    """

    neutral_us: float = 1500.0
    us_per_degree: float = 10.0
    min_us: float = 1100.0
    max_us: float = 1900.0
    ssc_half_range_us: float = 400.0

    def __post_init__(self) -> None:
        if not self.min_us <= self.neutral_us <= self.max_us:
            raise ServoError(
                f"servo clamp must satisfy min_us <= neutral_us <= max_us "
                f"(got {self.min_us} <= {self.neutral_us} <= {self.max_us})"
            )
        if not (0 < self.min_us and self.max_us < 4096):
            raise ServoError(
                f"servo clamp must lie in (0, 4096) µs (got {self.min_us}..{self.max_us})"
            )
        if self.us_per_degree <= 0:
            raise ServoError(f"us_per_degree must be > 0 (got {self.us_per_degree})")

    @property
    def min_deg(self) -> float:
        """The lowest angle the clamp allows (°)."""
        return self.us_to_deg(self.min_us)

    @property
    def max_deg(self) -> float:
        """The highest angle the clamp allows (°)."""
        return self.us_to_deg(self.max_us)

    def clamp_us(self, us: float) -> float:
        """``us`` limited to ``[min_us, max_us]``."""
        return min(max(float(us), self.min_us), self.max_us)

    def deg_to_us(self, deg: float) -> float:
        """Pulse width for angle ``deg``, clamped."""
        return self.clamp_us(self.neutral_us + deg * self.us_per_degree)

    def us_to_deg(self, us: float) -> float:
        """Angle for pulse width ``us`` (not clamped)."""
        return (us - self.neutral_us) / self.us_per_degree

    def us_to_ssc(self, us: float) -> int:
        """Mini SSC II position (0-254) nearest to the clamped pulse ``us``."""
        u = self.clamp_us(us)
        pos = math.floor(127 + (u - self.neutral_us) / self.ssc_half_range_us * 127 + 0.5)
        pos = min(max(pos, 0), 254)
        # Rounding must not step outside the clamp.
        while self.ssc_to_us(pos) > self.max_us + 1e-9:
            pos -= 1
        while self.ssc_to_us(pos) < self.min_us - 1e-9:
            pos += 1
        return pos

    def ssc_to_us(self, pos: int) -> float:
        """Pulse width that Mini SSC II position ``pos`` asks for."""
        return self.neutral_us + (pos - 127) / 127 * self.ssc_half_range_us


def _check_channel(channel: int) -> int:
    if not 0 <= channel <= 127:
        raise ServoError(f"servo channel must be in 0..127 (got {channel})")
    return channel


def _maestro_14_bits(command: int, channel: int, value: int, what: str, unit: str = "") -> bytes:
    """``command, channel, low 7 bits, high 7 bits`` of the 14-bit ``value``."""
    v = int(value)
    if not 0 <= v < 1 << 14:
        raise ServoError(f"Maestro {what} must be in 0..16383{unit} (got {v})")
    return bytes((command, _check_channel(channel), v & 0x7F, (v >> 7) & 0x7F))


def encode_maestro_set_target(channel: int, quarter_us: int) -> bytes:
    """Compact protocol Set Target: ``0x84, channel, low 7 bits, high 7 bits``."""
    return _maestro_14_bits(SET_TARGET, channel, quarter_us, "target", " quarter-µs")


def encode_maestro_set_speed(channel: int, speed: int) -> bytes:
    """Compact protocol Set Speed (0.25 µs per 10 ms; 0 = unlimited)."""
    return _maestro_14_bits(SET_SPEED, channel, speed, "speed")


def encode_maestro_get_position(channel: int) -> bytes:
    """Compact protocol Get Position request (the reply is two bytes, low first)."""
    return bytes((GET_POSITION, _check_channel(channel)))


def encode_maestro_get_errors() -> bytes:
    """Compact protocol Get Errors request (the reply is two bytes, low first)."""
    return bytes((GET_ERRORS,))


def encode_ssc(servo: int, position: int) -> bytes:
    """Mini SSC II: ``0xFF, servo, position`` (servo 0-254, position 0-254)."""
    if not 0 <= servo <= 254:
        raise ServoError(f"Mini SSC servo number must be in 0..254 (got {servo})")
    if not 0 <= position <= 254:
        raise ServoError(f"Mini SSC position must be in 0..254 (got {position})")
    return bytes((SSC_SYNC, servo, position))


class Servo:
    """A pan servo on one channel of a serial controller.

    Args:
        port: a pyserial port name or URL (``/dev/ttyACM0``, ``COM3``, ``rfc2217://...``).
        spec: calibration and clamp.
        channel: the controller channel the servo is plugged into.
        baudrate: serial speed (the Maestro detects it automatically).
        timeout: seconds to wait for a reply byte.
    """

    protocol = ""

    def __init__(
        self,
        port: str,
        spec: ServoSpec | None = None,
        *,
        channel: int = 0,
        baudrate: int = 9600,
        timeout: float = 0.5,
    ) -> None:
        self.port = port
        self.spec = spec or ServoSpec()
        self.channel = _check_channel(channel)
        self.angle = 0.0
        self.commanded_us: float | None = None
        try:
            self._ser = serial.serial_for_url(
                port, baudrate=baudrate, timeout=timeout, write_timeout=timeout
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            raise ServoError(
                f"cannot open servo controller on serial port {port!r}: {exc}"
            ) from None

    # -- the wire ------------------------------------------------------------------------
    @contextlib.contextmanager
    def _line(self) -> Iterator[None]:
        """A serial fault inside becomes a :class:`ServoError` naming the line."""
        try:
            yield
        except (serial.SerialException, OSError) as exc:
            raise ServoError(
                f"serial line {self.port!r} to the servo controller failed: {exc}"
            ) from None

    def _write(self, data: bytes) -> None:
        with self._line():
            self._ser.write(data)
            self._ser.flush()

    def _read(self, n: int, what: str) -> bytes:
        with self._line():
            data = self._ser.read(n)
        if len(data) != n:
            raise ServoError(
                f"no reply to {what} from the servo controller on {self.port!r} "
                f"(got {len(data)} of {n} bytes within {self._ser.timeout} s)"
            )
        return data

    # -- commands ------------------------------------------------------------------------
    def set_us(self, us: float) -> float:
        """Ask for pulse ``us`` (clamped first); return the pulse actually sent."""
        data, sent = self._encode_clamped(us)
        self._write(data)
        self.commanded_us = sent
        self.angle = self.spec.us_to_deg(sent)
        return sent

    def _encode_clamped(self, us: float) -> tuple[bytes, float]:
        raise NotImplementedError

    def set_angle(self, deg: float) -> float:
        """Turn to ``deg`` (clamped to the safe range); return the angle asked for."""
        self.set_us(self.spec.deg_to_us(deg))
        return self.angle

    def neutral(self) -> None:
        """Send the servo to its neutral position."""
        self.set_us(self.spec.neutral_us)

    def close(self) -> None:
        """Close the serial port (never raises)."""
        try:
            self._ser.close()
        except Exception:  # noqa: BLE001, S110 - closing a dead line must not mask the real error
            pass

    def __enter__(self) -> Servo:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class MaestroServo(Servo):
    """A servo behind a Pololu Maestro, in the compact protocol.

    Args:
        heartbeat_s: if set, a move asks Get Position at most this often (wall-clock s), so
            a controller that stopped answering (frozen firmware, brown-out) is reported as
            a :class:`ServoError` instead of the run going on blind.  The Mini SSC II
            protocol has no reply, so only a Maestro can be checked.
        **kw: as :class:`Servo`.
    """

    protocol = "maestro"

    def __init__(self, port: str, spec: ServoSpec | None = None, *,
                 heartbeat_s: float | None = None, **kw: Any) -> None:
        super().__init__(port, spec, **kw)
        self.heartbeat_s = heartbeat_s
        self._checked = time.monotonic()

    def set_us(self, us: float) -> float:
        sent = super().set_us(us)
        if self.heartbeat_s is not None and time.monotonic() - self._checked >= self.heartbeat_s:
            self.check_responds()
        return sent

    def check_responds(self) -> None:
        """Ask Get Position; raise :class:`ServoError` if the controller does not answer."""
        try:
            self.get_position()
        except ServoError as exc:
            raise ServoError(f"the servo controller on {self.port!r} stopped answering "
                             f"(frozen or unpowered?): {exc}") from None
        self._checked = time.monotonic()

    def _encode_clamped(self, us: float) -> tuple[bytes, float]:
        u = self.spec.clamp_us(us)
        q = math.floor(u * 4 + 0.5)
        if q / 4 > self.spec.max_us:  # quarter-µs rounding must not step outside the clamp
            q -= 1
        elif q / 4 < self.spec.min_us:
            q += 1
        return encode_maestro_set_target(self.channel, q), q / 4

    def set_speed(self, speed: int) -> None:
        """Limit the Maestro's ramp speed (0.25 µs per 10 ms; 0 = as fast as the servo)."""
        self._write(encode_maestro_set_speed(self.channel, speed))

    def get_position(self) -> float:
        """The pulse width the Maestro is putting out now (µs), by Get Position."""
        self._write(encode_maestro_get_position(self.channel))
        lo, hi = self._read(2, "Get Position")
        return (lo | hi << 8) / 4

    def get_errors(self) -> int:
        """The Maestro's error bits (reading them clears them), by Get Errors."""
        self._write(encode_maestro_get_errors())
        lo, hi = self._read(2, "Get Errors")
        return lo | hi << 8


class MiniSSCServo(Servo):
    """A servo behind a Mini SSC II compatible controller."""

    protocol = "ssc"

    def _encode_clamped(self, us: float) -> tuple[bytes, float]:
        pos = self.spec.us_to_ssc(us)
        return encode_ssc(self.channel, pos), self.spec.ssc_to_us(pos)


def open_servo(port: str, protocol: str = "maestro", spec: ServoSpec | None = None, **kw) -> Servo:
    """Open a servo on ``port`` speaking ``protocol`` (``maestro`` or ``ssc``)."""
    classes = {"maestro": MaestroServo, "ssc": MiniSSCServo}
    try:
        cls = classes[protocol]
    except KeyError:
        raise ServoError(f"servo protocol must be 'maestro' or 'ssc' (got {protocol!r})") from None
    return cls(port, spec, **kw)
