"""Named errors of qp_servo.

Every error the library raises on purpose derives from :class:`QpServoError`, so a
caller (and the command line) can tell a user mistake from a bug.
"""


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
