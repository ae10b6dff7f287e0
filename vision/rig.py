"""The synthetic rig: a metronome target before a high-contrast backdrop, seen by a panned camera.

The thesis's rig (§8, Fig. 8-9): a black-and-white disc on the arm of a metronome, placed
between the camera and a print of Monet's *Bras de la Seine près Vétheuil* chosen for its
contrast.  Here:

* the **backdrop** is a seeded, procedurally painted panorama (soft colour fields under
  many short opaque brush strokes) spanning the whole pan range plus the field of view,
  so that even a one-pixel pan changes most of the image;
* the **metronome** swings its arm ``psi(t) = psi_max sin(pi * bpm/60 * t)`` (one tick per
  half swing) about a pivot below the picture; the disc is white with a black core and a
  black rim, symmetric so that its motion centroid is its centre;
* the **camera** has a resolution (352x288 by default) and a horizontal field of view;
  world angles map linearly onto pixel columns (a cylindrical camera), and the servo's
  pan angle shifts the view across the backdrop;
* **sensor noise**: Gaussian, drawn from a seeded bank of noise frames.

All angles are in degrees, world x to the right; the camera looks at world angle ``pan``.
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

__all__ = ["Rig", "RigSpec"]

_SHIFT = 4  # sub-pixel bits for cv2 drawing
_NOISE_BANK = 16


@dataclasses.dataclass(frozen=True)
class RigSpec:
    """Geometry and appearance of the synthetic rig (see ``vision.config.RigConfig``)."""

    width: int = 352
    height: int = 288
    fov_deg: float = 48.0
    pan_range_deg: float = 45.0
    tempo_bpm: float = 60.0
    swing_deg: float = 35.0
    arm_deg: float = 24.0
    pivot_deg: float = 0.0
    pivot_below_px: float = 40.0
    disc_radius_px: float = 18.0
    arm_width_px: int = 3
    noise_sigma: float = 2.0
    phase: float = 0.0


class Rig:
    """Renders what the camera sees at time ``t`` with the servo at ``pan`` degrees.

    Args:
        spec: the rig's geometry.
        rng: draws the backdrop and the noise (the rig owns its generator; there is no
            unseeded default, so every rendered frame follows from a seed).
    """

    def __init__(self, spec: RigSpec | None = None, *, rng: np.random.Generator) -> None:
        self.spec = s = spec or RigSpec()
        self.rng = rng
        self.ppd = s.width / s.fov_deg  # pixels per degree
        self._half_span = s.pan_range_deg + s.fov_deg / 2 + 2.0
        pano_w = int(math.ceil(2 * self._half_span * self.ppd)) + 2
        self.backdrop = self._paint(pano_w, s.height)
        self._noise = self._noise_bank()
        self.last_truth: tuple[float, float] = (math.nan, math.nan)

    # -- building ---------------------------------------------------------------------
    def _paint(self, w: int, h: int) -> np.ndarray:
        """A Monet-ish panorama: smooth colour fields under short, opaque brush strokes."""
        rng = self.rng
        coarse = rng.integers(30, 226, (max(h // 24, 2), max(w // 24, 2), 3), dtype=np.uint8)
        img = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)
        n = int(w * h / 60)
        xs = rng.uniform(0, w, n)
        ys = rng.uniform(0, h, n)
        ang = rng.uniform(0, math.pi, n)
        length = rng.uniform(3, 12, n)
        thick = rng.integers(1, 4, n)
        cols = rng.integers(0, 256, (n, 3))
        for i in range(n):
            dx, dy = length[i] * math.cos(ang[i]), length[i] * math.sin(ang[i])
            cv2.line(
                img,
                (int(xs[i] - dx), int(ys[i] - dy)),
                (int(xs[i] + dx), int(ys[i] + dy)),
                tuple(int(c) for c in cols[i]),
                int(thick[i]),
                cv2.LINE_8,
            )
        return img

    def _noise_bank(self) -> list[tuple[np.ndarray, np.ndarray]]:
        s = self.spec
        bank = []
        for _ in range(_NOISE_BANK if s.noise_sigma > 0 else 0):
            n = np.rint(self.rng.normal(0.0, s.noise_sigma, (s.height, s.width, 3)))
            bank.append((np.clip(n, 0, 255).astype(np.uint8), np.clip(-n, 0, 255).astype(np.uint8)))
        return bank

    # -- the target ---------------------------------------------------------------------
    def psi(self, t: float) -> float:
        """Arm angle from the vertical at time ``t`` (°)."""
        s = self.spec
        return s.swing_deg * math.sin(math.pi * s.tempo_bpm / 60.0 * t + s.phase)

    def target_world(self, t: float) -> tuple[float, float]:
        """The disc's centre in world coordinates: (angle in °, image row in px)."""
        s = self.spec
        p = math.radians(self.psi(t))
        x_deg = s.pivot_deg + s.arm_deg * math.sin(p)
        pivot_row = s.height + s.pivot_below_px
        y = pivot_row - s.arm_deg * self.ppd * math.cos(p)
        return x_deg, y

    def target_pixel(self, t: float, pan: float) -> tuple[float, float]:
        """The disc's centre in the image of a camera panned to ``pan`` degrees."""
        x_deg, y = self.target_world(t)
        return self._column(x_deg, pan), y

    def _column(self, x_deg: float, pan: float) -> float:
        return self.spec.width / 2 + (x_deg - pan) * self.ppd - 0.5

    # -- rendering ---------------------------------------------------------------------
    def render(self, t: float, pan: float, out: np.ndarray | None = None) -> np.ndarray:
        """The BGR frame the camera takes at time ``t`` with the servo at ``pan`` degrees
        (drawn into ``out`` when given: a real-time loop reuses its frame buffers)."""
        s = self.spec
        pan = min(max(pan, -s.pan_range_deg), s.pan_range_deg)
        x0 = int(round((self._half_span + pan) * self.ppd - s.width / 2))
        if out is None:
            frame = self.backdrop[:, x0 : x0 + s.width].copy()
        else:
            frame = out
            np.copyto(frame, self.backdrop[:, x0 : x0 + s.width])
        # Columns are snapped to whole pixels of the backdrop, the target is drawn at the
        # same snapped pan so that both move together.
        pan_px = (x0 + s.width / 2) / self.ppd - self._half_span
        tx, ty = self.target_pixel(t, pan_px)
        px = self._column(s.pivot_deg, pan_px)
        py = s.height + s.pivot_below_px
        f = 1 << _SHIFT
        cv2.line(
            frame,
            (int(px * f), int(py * f)),
            (int(tx * f), int(ty * f)),
            (40, 40, 40),
            s.arm_width_px,
            cv2.LINE_AA,
            _SHIFT,
        )
        c = (int(round(tx * f)), int(round(ty * f)))
        r = s.disc_radius_px
        cv2.circle(frame, c, int(r * f), (0, 0, 0), -1, cv2.LINE_AA, _SHIFT)
        cv2.circle(frame, c, int(0.8 * r * f), (255, 255, 255), -1, cv2.LINE_AA, _SHIFT)
        cv2.circle(frame, c, int(0.35 * r * f), (0, 0, 0), -1, cv2.LINE_AA, _SHIFT)
        self.last_truth = (tx, ty)
        if self._noise:
            pos, neg = self._noise[int(self.rng.integers(len(self._noise)))]
            cv2.add(frame, pos, frame)
            cv2.subtract(frame, neg, frame)
        return frame
