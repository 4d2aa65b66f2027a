r"""A scene: any MJCF file with a robot, an eye camera and a target, read by contract.

The contract (nothing else is named in code):

- **Controlled joints**: every hinge or slide joint outside mocap and free bodies, in
  model order, or the list given by ``joints``; any number of them.
- **Camera**: the camera named ``camera`` (default ``eye``). Its optical frame
  (x right, y down, z forward) is derived from the MuJoCo camera; the intrinsics come
  from its fovy and the image size.
- **Target**: the mocap body ``target_body`` (default ``target``): a sphere (its
  first sphere geom gives the radius) or a square marker declared by
  ``<custom><numeric name="marker_size"/>`` (:mod:`qp_servo.targets`).
- **Start configuration**: the keyframe ``home`` if the file has one, else ``qpos0``.
- **Dynamic mode**: one velocity actuator (``<velocity>``) per controlled joint; its
  ``ctrlrange`` is that joint's velocity bound (whether or not ``ctrllimited``
  makes the servo clamp its command there). **Kinematic mode** needs no
  actuators: bounds from the ``ctrlrange`` where an actuator has one, else
  ``velocity_limit`` (default :data:`DEFAULT_VELOCITY_LIMIT`).
- **Acceleration bounds** (optional): ``<custom><numeric name="acceleration_limit"/>``,
  one value or one per controlled joint (rad/s²), times ``<numeric
  name="safety_factor"/>`` when declared: the QP's acceleration limit is then the
  smaller of its setting and these (``scenes/fr3.xml`` declares both).
- **Free camera** (``robot="free-camera"``): the camera sits on a mocap body and the
  robot is the camera itself (:mod:`qp_servo.robots.free_camera`); its bounds are
  ``velocity_limit`` m/s on v and :data:`DEFAULT_ANGULAR_LIMIT` rad/s on w.

A scene that breaks the contract raises :class:`~qp_servo.exceptions.SceneError`
with one line that names what is missing.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from ..calibration.files import MountRecord
from ..camera import camera_id
from ..exceptions import SceneError, hint
from ..robots import ArmKinematics, ArmRobot, FreeCamera, FreeCameraKinematics, Kinematics
from ..robots.arm import position_limits
from ..robots.base import SteppedRobot
from ..robots.free_camera import TWIST_NAMES
from ..targets.base import Target
from ..targets.registry import target_from_model, target_kind
from .camera_mount import mount_camera
from .files import available_scenes, is_path, load_model, scene_path

#: The robot kind of the free-flying camera (:mod:`qp_servo.robots.free_camera`).
FREE_CAMERA = "free-camera"
#: Robot kinds: an arm read from the scene, or the free-flying camera.
ROBOT_KINDS = ("arm", FREE_CAMERA)
#: Velocity bound in rad/s (m/s for slides) of a joint without an actuator ctrlrange in
#: kinematic mode; for the free camera, the bound on each linear velocity component.
DEFAULT_VELOCITY_LIMIT = 1.0
#: The free camera's bound on each angular velocity component, rad/s.
DEFAULT_ANGULAR_LIMIT = 1.0
#: Names of the model's ``<custom><numeric>`` acceleration bound and the safety factor
#: that scales it (the law's bound is their product).
ACCELERATION_LIMIT, SAFETY_FACTOR = "acceleration_limit", "safety_factor"


def scene_name(
    name: str | None, scenario_scene: str | None, robot: str, target: str = "sphere"
) -> str:
    """The scene a run uses: the one given, else the scenario's, else the default of
    the robot kind for the target kind (its ``default_scenes``).

    Raises:
        SceneError: An unknown robot kind, or a target kind with no default scene for it.
    """
    if robot not in ROBOT_KINDS:
        raise SceneError(f"unknown robot {robot!r} (choose from: {', '.join(ROBOT_KINDS)})")
    if name or scenario_scene:
        return name or scenario_scene
    defaults = target_kind(target).default_scenes
    if robot not in defaults:
        raise SceneError(f"no built-in {target} scene for --robot {robot}: give --scene")
    return defaults[robot]


#: The joint types a law can command one velocity each for.
_CONTROLLABLE = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


@dataclass
class Scene:
    """A loaded scene and the names the contract resolved.

    Attributes:
        name: The scene name or file path it was loaded from.
        path: The MJCF file.
        model: The simulation model (the loop owns it; laws get :meth:`kinematics`).
        robot: ``arm`` or ``free-camera``.
        joints: Controlled joint names (the twist components for a free camera).
        camera: The eye camera's name.
        target_body: The target's mocap body name.
        target: The target's geometry, read from the model (:mod:`qp_servo.targets`).
        home: The start configuration (n,).
        actuators: One velocity actuator id per controlled joint, or None if some
            joint has none (then only kinematic mode is possible).
        velocity_bounds: Per-joint bound from the actuators' ctrlrange (NaN where none).
        acceleration_bounds: Per-joint acceleration bound the model declares (rad/s²:
            its ``acceleration_limit`` numeric times its ``safety_factor``), or None.
    """

    name: str
    path: Path
    model: mujoco.MjModel
    robot: str
    joints: tuple[str, ...]
    camera: str
    target_body: str
    target: Target
    home: np.ndarray
    actuators: np.ndarray | None
    velocity_bounds: np.ndarray
    missing_actuator: str | None = field(default=None, repr=False)
    acceleration_bounds: np.ndarray | None = None

    @property
    def size(self) -> int:
        """Number of controlled joints n."""
        return len(self.joints)

    def qdot_max(self, kinematic: bool, velocity_limit: float | None = None) -> np.ndarray:
        """The controlled joints' velocity bounds for a run.

        Raises:
            SceneError: In dynamic mode, if a joint has no actuator or no ctrlrange.
        """
        if not kinematic:
            if self.missing_actuator is not None:
                raise SceneError(self.missing_actuator)
            bounds = self.velocity_bounds
            missing = [j for j, b in zip(self.joints, bounds, strict=True) if not b > 0.0]
            if missing:
                raise SceneError(
                    f"scene {self.name}: the velocity actuator of joint {missing[0]} has no "
                    "ctrlrange (its velocity bound)"
                )
            return bounds.copy()
        fallback = DEFAULT_VELOCITY_LIMIT if velocity_limit is None else float(velocity_limit)
        return np.where(self.velocity_bounds > 0.0, self.velocity_bounds, fallback)

    def kinematics(
        self,
        kinematic: bool = False,
        velocity_limit: float | None = None,
        camera_mount: MountRecord | None = None,
    ) -> Kinematics:
        """What a law may know of the robot: a private model without the target, its
        camera at ``camera_mount`` when given (the law's belief of the mount,
        :mod:`qp_servo.scene.camera_mount`), else the MJCF's.

        Raises:
            SceneError: A mount for a free camera (whose law commands the optical
                frame itself), or a mount whose parent the scene does not have.
        """
        if self.robot == "free-camera":
            if camera_mount is not None:
                raise SceneError(
                    "a camera mount applies to an arm; a free camera's law commands its "
                    "optical frame directly"
                )
            linear = DEFAULT_VELOCITY_LIMIT if velocity_limit is None else float(velocity_limit)
            return FreeCameraKinematics(linear, DEFAULT_ANGULAR_LIMIT)
        spec = mujoco.MjSpec.from_file(str(self.path))
        spec.delete(spec.body(self.target_body))
        if camera_mount is not None:
            mount_camera(spec, self.model, self.camera, camera_mount, self.name)
        return ArmKinematics(
            spec.compile(),
            self.joints,
            self.camera,
            self.qdot_max(kinematic, velocity_limit),
            self.acceleration_bounds,
        )

    def stepped_robot(
        self, kinematics: Kinematics, kinematic: bool, physics_steps: int = 1
    ) -> SteppedRobot:
        """The robot the loop drives on :attr:`model`."""
        if self.robot == "free-camera":
            assert isinstance(kinematics, FreeCameraKinematics)
            return FreeCamera(self.model, self.camera, kinematics)
        if not kinematic and self.actuators is None:
            raise SceneError(self.missing_actuator or "no velocity actuators")
        return ArmRobot(
            self.model,
            kinematics,
            self.camera,
            None if kinematic else self.actuators,
            physics_steps,
        )


def load_scene(
    name: str = "sphere_tracking",
    *,
    robot: str = "arm",
    joints: Sequence[str] | None = None,
    camera: str = "eye",
    target_body: str = "target",
) -> Scene:
    """Load a built-in scene by name, or any MJCF file by path, and check the contract.

    Raises:
        SceneError: Missing or unparsable file, unknown robot kind, no such camera or
            target body, a target without a sphere, unknown or unsuitable ``joints``,
            a controlled joint whose range is inverted or of zero width, a free camera
            not on a mocap body; one line naming what is missing.
    """
    if robot not in ROBOT_KINDS:
        raise SceneError(f"unknown robot {robot!r} (choose from: {', '.join(ROBOT_KINDS)})")
    path = scene_path(name)
    if not path.is_file():
        if not is_path(name):
            raise SceneError(
                f"unknown scene {name!r} (built in: {', '.join(available_scenes())}; "
                f"or give a path to an MJCF file){hint(name, available_scenes())}"
            )
        raise SceneError(f"scene file not found: {path}")
    model = load_model(str(path))
    cam = camera_id(model, camera)
    target = target_from_model(model, target_body, name)
    if robot == "free-camera":
        body = int(model.cam_bodyid[cam])
        if model.body_mocapid[body] < 0:
            raise SceneError(
                f"scene {name}: camera {camera!r} is not on a mocap body (a free camera needs one)"
            )
        data = mujoco.MjData(model)
        reset_to_home(model, data)
        kin = FreeCameraKinematics()
        home = FreeCamera(model, camera, kin).home(data)
        return Scene(
            name,
            path,
            model,
            robot,
            TWIST_NAMES,
            camera,
            target_body,
            target,
            home,
            None,
            np.full(6, np.nan),
        )
    names = _controlled_joints(model, joints, name, on_mocap=_on_mocap(model, cam))
    try:
        position_limits(model, names)  # A range MuJoCo ignored is refused here.
    except SceneError as exc:
        raise SceneError(f"scene {name}: {exc}") from None
    actuators, bounds, missing = _velocity_actuators(model, names, name)
    acceleration = _acceleration_bounds(model, len(names), name)
    data = mujoco.MjData(model)
    reset_to_home(model, data)
    qpos_ids = [model.jnt_qposadr[model.joint(j).id] for j in names]
    home = data.qpos[qpos_ids].copy()
    return Scene(
        name,
        path,
        model,
        robot,
        names,
        camera,
        target_body,
        target,
        home,
        actuators,
        bounds,
        missing,
        acceleration,
    )


def reset_to_home(model: mujoco.MjModel, data: mujoco.MjData, forward: bool = True) -> None:
    """``data`` at the keyframe ``home`` if the model has one, else at qpos0 (the
    contract's start configuration); then ``mj_forward`` unless ``forward`` is False."""
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    else:
        mujoco.mj_resetData(model, data)
    if forward:
        mujoco.mj_forward(model, data)


def _on_mocap(model: mujoco.MjModel, camera: int) -> bool:
    """Whether the camera ``camera`` (id) sits on a mocap body, as a free camera's does."""
    return bool(model.body_mocapid[int(model.cam_bodyid[camera])] >= 0)


def _controlled_joints(
    model: mujoco.MjModel, joints: Sequence[str] | None, scene: str, on_mocap: bool = False
):
    """The controlled joints' names (``joints``, checked, or every hinge and slide joint
    outside mocap and free bodies); ``on_mocap``: the camera is on a mocap body (a
    scene without joints is then a free camera's, which the error says)."""
    if joints is None:
        names = []
        for j in range(model.njnt):
            body = int(model.jnt_bodyid[j])
            if int(model.jnt_type[j]) not in _CONTROLLABLE or _in_free_or_mocap(model, body):
                continue
            names.append(model.joint(j).name or f"joint{j}")
        if not names:
            free = f"--robot {FREE_CAMERA}"
            why = (
                f"its camera is on a mocap body, as a free camera's is: give {free} "
                "(live runs drive arms only)"
                if on_mocap
                else f"an arm needs one ({free} drives a camera on a mocap body)"
            )
            raise SceneError(f"scene {scene}: no hinge or slide joint to control; {why}")
        return tuple(names)
    names = tuple(joints)
    if not names:
        raise SceneError("--joints names no joint")
    if len(set(names)) != len(names):
        raise SceneError("--joints names a joint twice")
    for j in names:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)
        if jid < 0:
            raise SceneError(f"scene {scene}: no joint {j!r}")
        if int(model.jnt_type[jid]) not in _CONTROLLABLE:
            raise SceneError(f"scene {scene}: joint {j!r} is not a hinge or slide joint")
    return names


def _in_free_or_mocap(model: mujoco.MjModel, body: int) -> bool:
    """Whether a body is a mocap body or moves with a free joint of an ancestor."""
    while body > 0:
        if model.body_mocapid[body] >= 0:
            return True
        for j in range(model.body_jntadr[body], model.body_jntadr[body] + model.body_jntnum[body]):
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                return True
        body = int(model.body_parentid[body])
    return False


def _velocity_actuators(model: mujoco.MjModel, joints: Sequence[str], scene: str):
    """One velocity actuator per joint: (ids or None, ctrlrange bounds, missing message)."""
    ids, bounds, missing = [], [], None
    for name in joints:
        jid = model.joint(name).id
        found = [
            a
            for a in range(model.nu)
            if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
            and model.actuator_trnid[a, 0] == jid
            and _is_velocity_servo(model, a)
        ]
        if len(found) != 1:
            if missing is None:
                what = "no velocity actuator" if not found else "more than one velocity actuator"
                missing = (
                    f"scene {scene}: joint {name!r} has {what} (dynamic mode needs one per "
                    "controlled joint; use --kinematic)"
                )
            bounds.append(np.nan)
            continue
        a = found[0]
        ids.append(a)
        # The ctrlrange is the bound whether MuJoCo clamps the command to it or not
        # (the Puma's servos do not: the paper's laws reach the arm unclipped).
        lo, hi = model.actuator_ctrlrange[a]
        bounds.append(min(-lo, hi) if min(-lo, hi) > 0.0 else np.nan)
    return (np.array(ids) if missing is None else None), np.array(bounds, dtype=float), missing


def _numeric(model: mujoco.MjModel, name: str) -> np.ndarray | None:
    """The data of the model's ``<custom><numeric name=...>``, or None."""
    nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    return None if nid < 0 else np.array(model.numeric(nid).data, dtype=float)


def _acceleration_bounds(model: mujoco.MjModel, n: int, scene: str) -> np.ndarray | None:
    """The acceleration bounds the model declares: ``acceleration_limit`` (one value, or
    one per controlled joint, rad/s²) times ``safety_factor`` (default 1), or None.

    Raises:
        SceneError: The wrong number of values, or values not positive and finite.
    """
    limit = _numeric(model, ACCELERATION_LIMIT)
    if limit is None:
        return None
    factor = _numeric(model, SAFETY_FACTOR)
    scale = 1.0 if factor is None else float(factor[0])
    if limit.size not in (1, n) or not np.all(np.isfinite(limit) & (limit > 0.0)):
        raise SceneError(
            f"scene {scene}: {ACCELERATION_LIMIT} must hold 1 or {n} positive numbers "
            f"(one per controlled joint), got {limit.tolist()}"
        )
    if factor is not None and not (factor.size == 1 and 0.0 < scale <= 1.0):
        raise SceneError(f"scene {scene}: {SAFETY_FACTOR} must be one number in (0, 1]")
    return np.broadcast_to(limit * scale, (n,)).copy()


def _is_velocity_servo(model: mujoco.MjModel, a: int) -> bool:
    """A ``<velocity>`` actuator: force = kv (ctrl - qdot), no position term."""
    gain, bias = model.actuator_gainprm[a], model.actuator_biasprm[a]
    return bool(
        model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
        and gain[0] > 0.0
        and bias[0] == 0.0
        and bias[1] == 0.0
        and np.isclose(bias[2], -gain[0])
    )
