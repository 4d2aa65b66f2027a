"""The named error of camera calibration.

Every refusal of :mod:`qp_servo.calibration` (too few views, degenerate motions, a
malformed file...) raises :class:`CalibrationError` with one line saying what is wrong
and, where it helps, what to do. It derives from
:class:`qp_servo.exceptions.QpServoError`, so the command line reports it as a user
error (exit 2), not as a bug.
"""

from qp_servo.exceptions import QpServoError


class CalibrationError(QpServoError):
    """Calibration data that cannot give a trustworthy answer, or a malformed input."""
