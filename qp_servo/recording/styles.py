"""How a run's series look: one colour per controller, one naming scheme.

Every series of a run is drawn in its controller's colour (:mod:`qp_servo.outputs.palette`,
the same as in ``comparison.png``): the series that compare controllers (errors, step
time, joint commands) in the colour itself, the ones that only share a plot with the
same controller's other series (the feature errors, the measured joint velocity, the
rolling p90 of the step time) in tints of it (same hue, lighter), and joint limits in a
neutral grey. :func:`series_colors` is the one rule, used by the recorder and by
:func:`~.merge.merge_recordings` (which recolours each run of a comparison by its
position).

Names: ``"{controller}: {quantity} ({unit})"`` for every series of a run, with
``{quantity}`` the words of the plot title (e.g. ``qp: MAE (px)`` in the plot "MAE
(px)"); limits are ``"{quantity} limit ({unit})"``.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..outputs.palette import NEUTRAL, RGB, tint, tints

#: Lighter tint of the controller colour for a run's secondary series.
SECONDARY_TINT = 0.5


def series_colors(subpath: str, n: int, base: Sequence[int]) -> list[RGB]:
    """Colours of the ``n`` series of the entity at ``subpath`` (below the run's root,
    e.g. ``errors/features``) for a controller coloured ``base``."""
    base = tint(base, 0.0)
    if subpath == "errors/features":
        return tints(base, n)
    if subpath.startswith("joints/") and subpath.endswith("/position"):
        return ([base] + [NEUTRAL] * (n - 1))[:n]
    if subpath.startswith("joints/") and subpath.endswith("/velocity"):
        return ([base, tint(base, SECONDARY_TINT)] + [NEUTRAL] * max(n - 2, 0))[:n]
    if subpath == "law/step_time_rolling/p90_us":
        return [tint(base, SECONDARY_TINT)] * n
    return [base] * n
