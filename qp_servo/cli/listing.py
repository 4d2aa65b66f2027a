"""``qp-servo list``: what is available (scenes, scenarios, targets and descriptors,
trajectories, QP solvers, controllers, and every law's settings)."""

from __future__ import annotations

import argparse

from ..exceptions import SceneError
from ..laws.presets import LAWS, PRESETS
from ..laws.qp.backends import available_solvers
from ..laws.settings import show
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
    print("scenarios:    " + ", ".join(available_scenarios()))
    print("descriptors (--descriptor; by target kind):")
    for kind in target_kinds():
        print(f"  {kind:8s} " + ", ".join(target_kind(kind).descriptor_names))
    print("trajectories: " + ", ".join(TRAJECTORY_NAMES))
    print("QP solvers:   " + ", ".join(available_solvers()))
    print("controllers (preset, law, descriptor, settings that differ from the law's):")
    for p in PRESETS.values():
        changes = ", ".join(f"{k}={show(v)}" for k, v in p.changes.items() if k != "gain")
        print(
            f"  {p.name:15s} {p.law:15s} {p.descriptor:9s} gain {show(p.settings.gain):6s} "
            f"{p.description}" + (f" [{changes}]" if changes else "")
        )
    print("law settings (--law-option KEY=VALUE, sweeps' law.KEY; type = default, range):")
    for law, cls in LAWS.items():
        print(f"  {law} ({cls.SETTINGS.__name__}):")
        for spec in cls.SETTINGS.specs():
            print(f"    {spec.describe()}")
    return 0
