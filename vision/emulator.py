"""An emulated servo controller behind a real pseudo-terminal.

:class:`EmulatedController` opens a pty pair (``os.openpty``); the tracker, or a test,
opens the slave end's path with pyserial exactly as it would open ``/dev/ttyACM0``.  The
emulator reads the master end, decodes the Pololu Maestro compact protocol and the Mini
SSC II protocol (a real Maestro understands both), answers Get Position and Get Errors,
and moves a simulated servo toward its target at a realistic speed, which pans the
synthetic camera (``angle_at``).

Time comes from ``clock`` (wall time by default; the tracker passes its SimPy clock).  A
background thread serves the line; :meth:`drain` decodes whatever has been written so far
in the caller's thread, so that in faster-than-real-time runs a command takes effect at
exactly the simulated time it was sent.
"""

from __future__ import annotations

import dataclasses
import os
import select
import threading
import time
import tty
from collections.abc import Callable

from vision.servo import (
    GET_ERRORS,
    GET_POSITION,
    SET_SPEED,
    SET_TARGET,
    SSC_SYNC,
    ServoSpec,
)

__all__ = ["ERROR_PROTOCOL", "EmulatedController"]

ERROR_PROTOCOL = 1 << 4
"""Maestro error bit "serial protocol error" (a data byte where a command was expected)."""

_ARGS = {SET_TARGET: 3, SET_SPEED: 3, GET_POSITION: 1, GET_ERRORS: 0, SSC_SYNC: 2}


@dataclasses.dataclass
class _Ramp:
    """Position moving linearly from ``p0`` (at ``t0``) toward ``target`` at ``rate`` µs/s."""

    t0: float
    p0: float
    target: float
    rate: float  # µs per second; inf = instantly

    def at(self, t: float) -> float:
        gap = self.target - self.p0
        if self.rate == float("inf") or gap == 0:
            return self.target
        step = self.rate * max(t - self.t0, 0.0)
        return self.target if step >= abs(gap) else self.p0 + (step if gap > 0 else -step)


class EmulatedController:
    """A servo controller with one servo per channel, on a real pty.

    Args:
        spec: calibration of the servos (pulse to angle).
        servo_speed_dps: how fast the servo turns (°/s); an HS-300 does 60° in 0.19 s.
        clock: the time source (seconds).
        channels: number of channels.
    """

    def __init__(
        self,
        spec: ServoSpec | None = None,
        *,
        servo_speed_dps: float = 315.0,
        clock: Callable[[], float] = time.monotonic,
        channels: int = 6,
    ) -> None:
        self.spec = spec or ServoSpec()
        self.servo_rate = servo_speed_dps * self.spec.us_per_degree  # µs/s
        self.clock = clock
        t = clock()
        n = self.spec.neutral_us
        self._servo = [_Ramp(t, n, n, self.servo_rate) for _ in range(channels)]
        self._output = [_Ramp(t, n, n, float("inf")) for _ in range(channels)]
        self._speed = [0] * channels
        self.errors = 0
        self.commands: list[tuple[float, int, float]] = []  # (time, channel, target µs)
        self._buf = bytearray()
        self._lock = threading.RLock()
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.port = os.ttyname(self._slave)
        self._stop = threading.Event()
        self.connected = True
        self._thread = threading.Thread(target=self._serve, name="servo-emulator", daemon=True)
        self._thread.start()

    # -- positions -------------------------------------------------------------------
    def pulse_at(self, t: float | None = None, channel: int = 0) -> float:
        """The servo's physical position as a pulse width (µs) at time ``t``."""
        with self._lock:
            return self._servo[channel].at(self.clock() if t is None else t)

    def angle_at(self, t: float | None = None, channel: int = 0) -> float:
        """The servo's physical angle (°) at time ``t`` (now by default)."""
        return self.spec.us_to_deg(self.pulse_at(t, channel))

    def moving(self, t: float | None = None, channel: int = 0) -> bool:
        """Whether the servo has not reached its target at time ``t``."""
        with self._lock:
            r = self._servo[channel]
            return r.at(self.clock() if t is None else t) != r.target

    # -- the line ----------------------------------------------------------------------
    def drain(self) -> None:
        """Decode every byte already written to the line, in the caller's thread."""
        with self._lock:
            while self.connected and self._read_once() > 0:
                pass

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                r, _, _ = select.select([self._master], [], [], 0.05)
            except (OSError, ValueError):
                return
            if r:
                with self._lock:
                    if not self.connected or self._read_once() < 0:
                        return

    def _read_once(self) -> int:
        """Read what is there (non-blocking): bytes read, 0 if none, -1 if the line is dead."""
        try:
            data = os.read(self._master, 4096)
        except BlockingIOError:  # nothing there (the other reader got it first)
            return 0
        except OSError:
            return -1
        if not data:
            return -1
        self._buf.extend(data)
        self._decode(self.clock())
        return len(data)

    def _reply(self, value: int) -> None:
        try:
            os.write(self._master, bytes((value & 0xFF, (value >> 8) & 0xFF)))
        except OSError:
            pass

    def _decode(self, t: float) -> None:
        buf = self._buf
        while buf:
            cmd = buf[0]
            if cmd < 0x80:  # a data byte where a command should be
                self.errors |= ERROR_PROTOCOL
                del buf[0]
                continue
            need = _ARGS.get(cmd)
            if need is None:
                self.errors |= ERROR_PROTOCOL
                del buf[0]
                continue
            if len(buf) < 1 + need:
                return
            args = bytes(buf[1 : 1 + need])
            if cmd != SSC_SYNC and any(b >= 0x80 for b in args):
                self.errors |= ERROR_PROTOCOL
                del buf[0]
                continue
            del buf[: 1 + need]
            self._execute(cmd, args, t)

    def freeze(self) -> None:
        """Fault: the controller hangs; it takes bytes from the line but never acts or answers."""
        self.frozen = True

    def _execute(self, cmd: int, args: bytes, t: float) -> None:
        if getattr(self, "frozen", False):
            return
        if cmd == SET_TARGET:
            ch, lo, hi = args
            self._target(t, ch, (lo | hi << 7) / 4)
        elif cmd == SET_SPEED:
            ch, lo, hi = args
            if ch < len(self._speed):
                self._speed[ch] = lo | hi << 7
        elif cmd == GET_POSITION:
            (ch,) = args
            self._reply(round(self._output[ch].at(t) * 4) if ch < len(self._output) else 0)
        elif cmd == GET_ERRORS:
            self._reply(self.errors)
            self.errors = 0
        elif cmd == SSC_SYNC:
            ch, pos = args
            if pos > 254:
                self.errors |= ERROR_PROTOCOL
                return
            self._target(t, ch, self.spec.ssc_to_us(pos))

    def _target(self, t: float, ch: int, us: float) -> None:
        if ch >= len(self._servo):
            self.errors |= ERROR_PROTOCOL
            return
        self.commands.append((t, ch, us))
        speed = self._speed[ch]
        out_rate = float("inf") if speed == 0 else speed * 0.25 / 0.010  # µs/s
        self._output[ch] = _Ramp(t, self._output[ch].at(t), us, out_rate)
        self._servo[ch] = _Ramp(t, self._servo[ch].at(t), us, min(out_rate, self.servo_rate))

    # -- faults and shutdown -------------------------------------------------------------
    def disconnect(self) -> None:
        """Pull the plug: close both ends, so the other side's next write fails."""
        self._stop.set()
        if threading.current_thread() is not self._thread:
            # A select() in flight keeps the master open; the hang-up comes after it returns.
            self._thread.join(timeout=1.0)
        with self._lock:
            if not self.connected:
                return
            self.connected = False
            for fd in (self._master, self._slave):
                try:
                    os.close(fd)
                except OSError:
                    pass

    def close(self) -> None:
        """Stop serving and close the pty (idempotent)."""
        self.disconnect()

    def __enter__(self) -> EmulatedController:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
