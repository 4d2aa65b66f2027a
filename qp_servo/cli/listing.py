"""``qp-servo list``: what is available (scenes, scenarios, targets and descriptors,
trajectories, QP solvers, controllers, and every law's settings)."""

from __future__ import annotations

import argparse
import textwrap

from ..exceptions import SceneError
from ..laws.presets import LAWS, PRESETS
from ..laws.qp.backends import available_solvers
from ..laws.settings import show
from ..outputs.table import TEXT_WIDTH
from ..scenario import available_scenarios
from ..scene.contract import ROBOT_KINDS, load_scene
from ..scene.files import available_scenes
from ..targets.registry import target_kind, target_kinds
from ..trajectories import TRAJECTORY_NAMES


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``list`` to ``qp-servo``'s subparsers."""
    return subparsers.add_parser(
        "list",
        help="scenes, scenarios, descriptors, trajectories, QP solvers, controllers, settings",
        description="List what is available.",
    )


def _print(line: str, indent: int | None = None) -> None:
    """Print ``line`` wrapped within :data:`TEXT_WIDTH` columns, its continuation lines
    indented by ``indent`` spaces (default: 4 more than the line's own indent)."""
    if indent is None:
        indent = len(line) - len(line.lstrip()) + 4
    print(
        textwrap.fill(
            line,
            TEXT_WIDTH,
            subsequent_indent=" " * indent,
            break_long_words=False,
            break_on_hyphens=False,
        )
    )


def main(args: argparse.Namespace) -> int:
    """Print the lists; exit code 0."""
    del args
    print("scenes (--scene; any MJCF file works too):")
    for name in available_scenes():
        for robot in ROBOT_KINDS:
            try:
                scene = load_scene(name, robot=robot)
            except SceneError:
                continue
            what = "free camera" if robot == "free-camera" else f"{scene.size} joints"
            print(f"  {name:22s} --robot {robot:12s} {what}, {scene.target.describe()}")
    _print("scenarios:    " + ", ".join(available_scenarios()), 14)
    print("descriptors (--descriptor; by target kind):")
    for kind in target_kinds():
        _print(f"  {kind:8s} " + ", ".join(target_kind(kind).descriptor_names), 11)
    _print("trajectories: " + ", ".join(TRAJECTORY_NAMES), 14)
    _print("QP solvers:   " + ", ".join(available_solvers()), 14)
    print("controllers (preset, law, descriptor, settings that differ from the law's):")
    wide = max(len(p.descriptor) for p in PRESETS.values())
    for p in PRESETS.values():
        changes = ", ".join(f"{k}={show(v)}" for k, v in p.changes.items() if k != "gain")
        head = f"  {p.name:15s} {p.law:15s} {p.descriptor:{wide}s} gain {show(p.settings.gain):6s} "
        _print(head + p.description + (f" [{changes}]" if changes else ""), len(head))
    print("law settings (--law-option KEY=VALUE, sweeps' law.KEY; type = default, range):")
    for law, cls in LAWS.items():
        print(f"  {law} ({cls.SETTINGS.__name__}):")
        for spec in cls.SETTINGS.specs():
            _print(f"    {spec.describe()}")
    return 0
