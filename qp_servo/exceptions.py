"""Named errors of qp_servo, and the "did you mean" hint of unknown-name errors.

Every error the library raises on purpose derives from :class:`QpServoError`, so a
caller (and the command line) can tell a user mistake from a bug.
"""

import difflib
from collections.abc import Iterable


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """``"did you mean 'X'?"`` for the choice nearest ``word``, or ``""`` if none is close
    (:func:`difflib.get_close_matches`); for any name (presets, scenarios, keys...)."""
    choices = list(choices)
    close = difflib.get_close_matches(word, choices, n=1, cutoff=0.6)
    if not close:
        lowered = {c.lower(): c for c in choices}
        close = [lowered[m] for m in difflib.get_close_matches(word.lower(), list(lowered), n=1)]
    return f"did you mean {close[0]!r}?" if close else ""


def hint(word: str, choices: Iterable[str]) -> str:
    """``"; did you mean 'X'?"`` or ``""``, to append to a message."""
    text = did_you_mean(word, choices)
    return f"; {text}" if text else ""


class QpServoError(Exception):
    """Base class of every error qp_servo raises on purpose."""


class SceneError(QpServoError):
    """A scene file is missing, unreadable or lacks a required element."""


class RenderingError(QpServoError):
    """No OpenGL backend could create an offscreen context."""


class InvalidImage(QpServoError):
    """An image has the wrong shape or dtype for the detector."""


class InvalidDescriptor(QpServoError):
    """An unknown feature descriptor name, or a detection it cannot use."""


class InvalidTrajectory(QpServoError):
    """An unknown trajectory name or a malformed trajectory spec."""


class InvalidScenario(QpServoError):
    """A scenario file that cannot be read or holds invalid fields."""


class InvalidController(QpServoError):
    """An unknown controller preset or an invalid controller setting."""


class GeometryError(QpServoError):
    """A geometric quantity is undefined (e.g. a sphere behind the camera)."""


class DriverError(QpServoError):
    """A robot driver refused a command, lost its robot or reported a robot fault."""


class CameraError(QpServoError):
    """A camera source cannot open, does not match its calibration, or lost its stream."""


class LiveError(QpServoError):
    """The wall-clock loop refused to start: its parts do not fit, or the arm is not
    where the run starts."""


class LoopFault(LiveError):
    """The wall-clock loop stopped on a fault of the robot or the camera (the arm was
    stopped where the link allowed it).

    Attributes:
        result: The run so far (:class:`~qp_servo.live.loop.LiveResult`), or None.
    """

    def __init__(self, message: str, result: object | None = None) -> None:
        super().__init__(message)
        self.result = result
