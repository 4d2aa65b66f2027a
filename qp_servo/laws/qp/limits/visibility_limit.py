r"""Visibility: keep the target's image points inside the image, minus a margin.

The descriptor names the points that must stay in view
(:meth:`~qp_servo.targets.base.FeatureDescriptor.visibility_points`: for the sphere, the four
extreme points of its blob at the centre's depth). Each point :math:`p_i` moves as
:math:`\dot p_i = L_{p_i} J_c \dot q` (point interaction matrix). Linearised over one
step, like mink's configuration limit, it may approach each border :math:`b` at most
at a fraction ``gain`` of its distance per step:

.. math::

    \pm L_{p_i, u|v} J_c \Delta q \le \gamma\, d_{i,b}, \qquad d_{i,b} = \text{distance of }
    p_i \text{ to the margin line of border } b \text{ (px)}.

A point already past the margin (:math:`d < 0`) must not move further out
(:math:`d` is clipped at 0), which keeps the limit feasible: :math:`\Delta q = 0`
always satisfies it. The QP law drops the limit for a step if the problem is still
infeasible (status ``relaxed``), before it drops the acceleration limit.
"""

from __future__ import annotations

import mink
import numpy as np

from ....camera import CameraIntrinsics


class VisibilityLimit(mink.Limit):
    """Keep image points ``margin_px`` inside the image border.

    Args:
        intrinsics: The eye camera.
        margin_px: Margin in pixels from each border.
        gain: :math:`\\gamma` in (0, 1]: fraction of the distance to the margin that
            may be covered in one step.
    """

    def __init__(self, intrinsics: CameraIntrinsics, margin_px: float, gain: float = 0.5):
        if not 0.0 < gain <= 1.0:
            raise mink.LimitDefinitionError("visibility gain must be in (0, 1]")
        if margin_px < 0.0:
            raise mink.LimitDefinitionError("visibility margin must be >= 0")
        self.intrinsics = intrinsics
        self.margin = float(margin_px)
        self.gain = float(gain)
        self.points: np.ndarray | None = None
        self.depths: np.ndarray | None = None
        self.camera_jacobian: np.ndarray | None = None
        # The last border mask's bytes and its kept (point, border) pairs as 4 i + b
        # (None: every border of every point).
        self._borders_key: bytes | None = None
        self._pairs: list[int] | None = None
        self._nearest = float("nan")  # The least distance to a margin line, px.

    def set_points(
        self,
        points: np.ndarray,
        depths: np.ndarray,
        camera_jacobian: np.ndarray,
        borders: np.ndarray | None = None,
    ):
        """This step's points (m, 2) px, their depths (m,) m, J_c (6 x nv), and which
        borders (left, right, top, bottom) each point is kept from, (m, 4) bool (None:
        all four)."""
        self.points = np.asarray(points, dtype=float).reshape(-1, 2)
        self.depths = np.asarray(depths, dtype=float)
        self.camera_jacobian = camera_jacobian
        if borders is None:
            self._borders_key = self._pairs = None
        else:
            mask = np.asarray(borders, dtype=bool).ravel()
            key = mask.tobytes()
            if key != self._borders_key:  # A descriptor's mask rarely changes: once.
                self._borders_key = key
                self._pairs = [j for j, keep in enumerate(mask.tolist()) if keep]
        self._nearest = float("nan")

    def margin_px(self) -> float:
        """Distance (px) from the kept point nearest its margin line to that line at this
        step's points (negative: past it), as :meth:`compute_qp_inequalities` found it;
        NaN before it ran on points."""
        return self._nearest

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float):
        del configuration, dt  # The state is set by set_points().
        if self.points is None or self.camera_jacobian is None:
            return mink.Constraint()
        k, m = self.intrinsics, self.margin
        f, cx, cy, gain = k.f, k.cx, k.cy, self.gain
        limits = (m, k.width - m, m, k.height - m)  # The margin line of each border.
        points, depths = self.points.tolist(), self.depths.tolist()
        pairs = range(4 * len(points)) if self._pairs is None else self._pairs
        # A few points and borders: plain floats beat array set-up here (every QP step).
        coefficients: list[float] = []  # The rows of G / J_c, one after the other.
        h: list[float] = []
        nearest = float("inf")
        for j in pairs:
            i, b = divmod(j, 4)
            (pu, pv), z = points[i], depths[i]
            u, v = pu - cx, pv - cy  # Centred pixels.
            # The u row (left/right) or v row (top/bottom) of the point interaction
            # matrix (qp_servo.targets.points.point_interaction_matrix), towards border
            # b: negated towards the left or top border (each entry's negation written
            # out: the same bits, as rounding is symmetric).
            if b == 0:
                coefficients += (f / z, -0.0, -u / z, -u * v / f, (f * f + u * u) / f, -v)
                distance = pu - limits[0]
            elif b == 1:
                coefficients += (-f / z, 0.0, u / z, u * v / f, -(f * f + u * u) / f, v)
                distance = limits[1] - pu
            elif b == 2:
                coefficients += (-0.0, f / z, -v / z, -(f * f + v * v) / f, u * v / f, u)
                distance = pv - limits[2]
            else:
                coefficients += (0.0, -f / z, v / z, (f * f + v * v) / f, -u * v / f, -u)
                distance = limits[3] - pv
            h.append(gain * max(distance, 0.0))
            nearest = min(nearest, distance)
        self._nearest = nearest if h else float("nan")
        if not h:
            return mink.Constraint()
        rows = np.array(coefficients).reshape(len(h), 6)
        return mink.Constraint(G=rows.dot(self.camera_jacobian), h=np.array(h))
