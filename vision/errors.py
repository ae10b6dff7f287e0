"""Errors of the tracker, all rooted in :class:`learning.errors.EcosimError`.

The CLI prints any of them as one line (``error: ...``, exit status 2); the tracker marks
its manifest ``failed`` with the same message as the reason.
"""

from __future__ import annotations

from learning.errors import EcosimError, ProblemsError

__all__ = ["CameraError", "ConfigError", "ServoError", "VisionError"]


class VisionError(EcosimError):
    """Base of every error the tracker raises on purpose."""


class ConfigError(VisionError, ProblemsError, ValueError):
    """The ``vision:`` section is invalid (each problem names the key, expected and got)."""


class CameraError(VisionError):
    """A camera cannot be opened, or it stopped delivering frames."""


class ServoError(VisionError):
    """The serial servo controller cannot be opened, or the line failed mid-run."""
