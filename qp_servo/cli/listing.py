"""TODO."""

from __future__ import annotations


def _cmd_list(args) -> int:
    from ..exceptions import SceneError
    from ..laws.options import option_specs
    from ..laws.presets import LAWS, PRESETS
    from ..laws.qp.backends import available_solvers
    from ..scenario import available_scenarios
    from ..scene.contract import load_scene
    from ..scene.files import available_scenes
    from ..targets import target_kind, target_kinds
    from ..trajectories import TRAJECTORY_NAMES

    print("scenes (--scene; any MJCF file works too):")
    for name in available_scenes():
        for robot in ("arm", "free-camera"):
            try:
                scene = load_scene(name, robot=robot)
            except SceneError:
                continue
            what = "free camera" if robot == "free-camera" else f"{scene.size} joints"
            print(f"  {name:22s} --robot {robot:12s} {what}, {scene.target.describe()}")
    print("scenarios:    " + ", ".join(available_scenarios()))
    for kind in target_kinds():
        print(f"descriptors ({kind}): " + ", ".join(target_kind(kind).descriptor_names))
    print("trajectories: " + ", ".join(TRAJECTORY_NAMES))
    print("QP solvers:   " + ", ".join(available_solvers()))
    print("controllers:")
    for p in PRESETS.values():
        print(
            f"  {p.name:15s} {p.law:15s} {p.descriptor:9s} gain {p.resolved_gain:g}  "
            f"{p.description}"
        )
    print("law options (--law-option KEY=VALUE; type = default):")
    for law, cls in LAWS.items():
        print(f"  {law}:")
        for spec in option_specs(cls):
            print(f"    {spec.describe()}")
    return 0
