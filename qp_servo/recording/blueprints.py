"""Viewer layouts (Rerun blueprints) for one run or several runs side by side.

Readability rules of every layout: error plots show the log10 series (sub-pixel errors
next to 30 px ones), legends sit in the top-right corner (away from the first second,
where the transients are), step times are shown as a rolling median and p90 (one slow
step does not flatten the plot), the 3-D views are framed on the camera and the target
(:func:`eye_for`), and the selection and blueprint panels start collapsed.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun.blueprint as rrb

from .paths import entity_root

#: Camera and target positions (world, m) framed when none are known: the reference
#: circle's first step (camera at the arm's start pose, the sphere 0.8 m in front).
DEFAULT_FRAME = ((0.656, -0.150, 0.627), (1.456, -0.300, 0.627))

_LEGEND = rrb.PlotLegend(corner=rrb.Corner2D.RightTop, visible=True)
#: y range of the log10 pixel-error plots: 0.03 px to 1000 px. The headroom above the
#: paper laws' ~30 px keeps the legend (top right) off every curve.
LOG_PX_RANGE = (-1.5, 3.0)
_LOG_TITLE = "(log10 px: 1 = 10 px, 0 = 1 px, -1 = 0.1 px)"
#: ... of the log10 depth-error plots: 0.1 mm to 3 m (headroom for the legend again).
LOG_CM_RANGE = (-2.0, 2.5)
_LOG_CM_TITLE = "(log10 cm: 0 = 1 cm, -1 = 1 mm)"
#: y range of the linear pixel-error plots (the log10 plot above them shows sub-pixel).
PX_RANGE = (0.0, 100.0)


def eye_for(camera: Sequence[float], target: Sequence[float]) -> rrb.EyeControls3D:
    """A 3-D eye that sees both the camera and the target: from the side of the line
    between them, a little behind and above the camera, looking at its midpoint."""
    c, t = np.asarray(camera, dtype=float), np.asarray(target, dtype=float)
    d = t - c
    length = max(float(np.linalg.norm(d)), 0.2)
    forward = d / length
    side = np.cross(forward, [0.0, 0.0, 1.0])
    side = side / n if (n := np.linalg.norm(side)) > 1e-6 else np.array([0.0, 1.0, 0.0])
    mid = (c + t) / 2
    eye = mid - 1.1 * length * side - 0.5 * length * forward + np.array([0.0, 0.0, 0.5 * length])
    return rrb.EyeControls3D(
        kind=rrb.Eye3DKind.Orbital, position=eye, look_target=mid, eye_up=[0.0, 0.0, 1.0]
    )


def _log_px_view(contents: list[str], name: str) -> rrb.TimeSeriesView:
    return _series_view(contents, f"{name} {_LOG_TITLE}", axis_y=rrb.ScalarAxis(range=LOG_PX_RANGE))


def _series_view(contents: list[str] | str, name: str, **kwargs) -> rrb.TimeSeriesView:
    if isinstance(contents, str):
        return rrb.TimeSeriesView(origin=contents, name=name, plot_legend=_LEGEND, **kwargs)
    return rrb.TimeSeriesView(contents=contents, name=name, plot_legend=_LEGEND, **kwargs)


def _scene_view(root: str, name: str, frame) -> rrb.Spatial3DView:
    return rrb.Spatial3DView(origin=f"{root}/world", name=name, eye_controls=eye_for(*frame))


def _run_views(root: str, name: str, frame, joint_names: Sequence[str]) -> rrb.Container:
    """The full layout of one run rooted at ``root``."""
    image = rrb.Spatial2DView(origin=f"{root}/world/camera/image", name=f"{name}: camera")
    scene = _scene_view(root, f"{name}: 3-D", frame)
    log_errors = _log_px_view(
        [f"{root}/errors/log10/mae_px", f"{root}/errors/log10/center_error_px"],
        f"{name}: pixel errors",
    )
    pixel = _series_view(
        [f"{root}/errors/mae_px", f"{root}/errors/center_error_px"],
        f"{name}: pixel errors (px)",
        axis_y=rrb.ScalarAxis(range=PX_RANGE),
    )
    features = _series_view(f"{root}/errors/features", f"{name}: feature errors")
    depth = _series_view(f"{root}/errors/depth_error_cm", f"{name}: depth error (cm)")
    positions = rrb.Grid(
        *[_series_view(f"{root}/joints/{j}/position", f"{name}: q {j} (rad)") for j in joint_names],
        grid_columns=3,
        name="joint positions",
    )
    velocities = rrb.Grid(
        *[
            _series_view(f"{root}/joints/{j}/velocity", f"{name}: qdot {j} (rad/s)")
            for j in joint_names
        ],
        grid_columns=3,
        name="joint velocities",
    )
    law = rrb.Vertical(
        _series_view(
            f"{root}/law/step_time_rolling",
            f"{name}: law step time, median and p90 of the last 25 steps (us)",
        ),
        _series_view(f"{root}/law/step_time_us", f"{name}: law step time, every step (us)"),
        _series_view(f"{root}/law/status_code", f"{name}: status code"),
        rrb.TextLogView(origin=f"{root}/law/status", name=f"{name}: status"),
        row_shares=[3, 2, 2, 2],
        name="law",
    )
    errors = rrb.Vertical(log_errors, pixel, features, depth, name="errors")
    return rrb.Horizontal(
        rrb.Vertical(image, scene, row_shares=[1, 1]),
        rrb.Tabs(errors, positions, velocities, law, active_tab=0),
        column_shares=[1, 1],
        name=name,
    )


def blueprint(
    prefixes: Sequence[str], frame=None, joint_names: Sequence[str] = ()
) -> rrb.Blueprint:
    """The viewer layout for runs recorded under ``prefixes`` (``[""]`` for one bare run).

    One run: camera image with the detected/desired points, the 3-D scene, and tabs of
    error, joint position, joint velocity and law plots. Several runs: a "side by side"
    tab (a row of camera images, a row of 3-D views, and every controller's log10 MAE
    in one plot), a "comparison" tab overlaying every controller's errors and step
    time, and one full tab per controller.

    Args:
        prefixes: The runs' prefixes, in the order of their colours.
        frame: ``(camera_xyz, target_xyz)`` to frame the 3-D views on (default
            :data:`DEFAULT_FRAME`).
    """
    prefixes = list(dict.fromkeys(prefixes)) or [""]
    frame = frame if frame is not None else DEFAULT_FRAME
    panels = (
        rrb.TimePanel(timeline="sim_time", state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )
    if len(prefixes) == 1:
        p = prefixes[0]
        return rrb.Blueprint(_run_views(entity_root(p), p or "run", frame, joint_names), *panels)
    roots = [(p, entity_root(p)) for p in prefixes]

    def overlay(key: str, title: str) -> rrb.TimeSeriesView:
        return _series_view([f"{root}/{key}" for _, root in roots], title)

    def log_overlay(key: str, title: str) -> rrb.TimeSeriesView:
        return _log_px_view([f"{root}/{key}" for _, root in roots], title)

    side_by_side = rrb.Vertical(
        rrb.Horizontal(
            *[
                rrb.Spatial2DView(origin=f"{root}/world/camera/image", name=f"{p}: camera")
                for p, root in roots
            ]
        ),
        rrb.Horizontal(*[_scene_view(root, f"{p}: 3-D", frame) for p, root in roots]),
        log_overlay("errors/log10/mae_px", "MAE"),
        row_shares=[3, 3, 3],
        name="side by side",
    )
    comparison = rrb.Grid(
        log_overlay("errors/log10/mae_px", "MAE"),
        log_overlay("errors/log10/center_error_px", "centre error"),
        _series_view(
            [f"{root}/errors/log10/depth_error_cm" for _, root in roots],
            f"depth error {_LOG_CM_TITLE}",
            axis_y=rrb.ScalarAxis(range=LOG_CM_RANGE),
        ),
        overlay(
            "law/step_time_rolling/median_us", "law step time, median of the last 25 steps (us)"
        ),
        grid_columns=2,
        name="comparison",
    )
    tabs = [_run_views(root, p or "run", frame, joint_names) for p, root in roots]
    return rrb.Blueprint(rrb.Tabs(side_by_side, comparison, *tabs, active_tab=0), *panels)
