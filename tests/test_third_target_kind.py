"""A third target kind, defined here and nowhere in the project, runs closed loops.

The kind is a flat green disc of known radius, declared by the scene with
``<custom><numeric name="dot_radius"/>``: its detector segments green pixels, its one
descriptor is the blob's centroid (a point feature, with the point interaction matrix
at the disc's depth from its apparent radius). It is registered with
``qp_servo.targets.register`` (the one registry line a new kind needs) and runs through
``run_episode`` with the paper's pseudo-inverse law and with the QP on the free camera,
touching no project file.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

import cv2
import mujoco
import numpy as np
import pytest
import rerun as rr

import qp_servo as qs
from qp_servo.camera import CameraIntrinsics
from qp_servo.targets.points import point_interaction_matrix

RADIUS = 0.04  # m
SCENE = f"""
<mujoco model="dot">
  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.5 0.5 0.5" diffuse="0.4 0.4 0.4" specular="0 0 0"/>
  </visual>
  <custom><numeric name="dot_radius" data="{RADIUS}"/></custom>
  <worldbody>
    <body name="camera_rig" mocap="true" pos="0 0 1.0">
      <camera name="eye" pos="0 0 0" xyaxes="0 -1 0 0 0 1" fovy="60" resolution="320 240"/>
    </body>
    <body name="target" mocap="true" pos="0.8 0 1.0" euler="0 90 0">
      <geom name="dot" type="cylinder" size="{RADIUS} 0.001" rgba="0.1 0.8 0.1 1"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
"""


@dataclass(frozen=True, eq=False)
class DotDetection:
    """The green blob: its centroid (px, pixel centres at +0.5) and equal-area radius."""

    center: np.ndarray
    radius: float

    def with_pixel_noise(self, sigma_px: float, rng: np.random.Generator) -> DotDetection:
        if sigma_px == 0.0:
            return self
        return replace(self, center=self.center + rng.normal(0.0, sigma_px, size=2))

    def summary(self) -> str:
        return f"dot at ({self.center[0]:.1f}, {self.center[1]:.1f}) px, r = {self.radius:.1f} px"

    def draw(self, image: np.ndarray, scale: int) -> None:
        centre = tuple(int(round(c)) for c in self.center)
        cv2.circle(image, centre, int(round(self.radius)), (0, 255, 0), scale)


class DotDetector:
    """Green pixels (G high, R and B low): their centroid and area."""

    def __call__(self, image: np.ndarray) -> DotDetection | None:
        rgb = image.astype(np.int16)
        mask = (rgb[..., 1] > 120) & (rgb[..., 0] < 100) & (rgb[..., 2] < 100)
        rows, cols = np.nonzero(mask)
        if rows.size < 5:
            return None
        centre = np.array([cols.mean() + 0.5, rows.mean() + 0.5])
        return DotDetection(centre, float(np.sqrt(rows.size / np.pi)))

    def reset(self) -> None:
        pass


@dataclass(frozen=True)
class DotCentroid(qs.FeatureDescriptor):
    """s = the blob centroid (u, v) px; L = the point matrix at the disc's depth
    Z = f R / r (apparent radius r)."""

    radius: float
    desired_depth: float = qs.DESIRED_DEPTH_M
    name: str = "dot_centroid"

    @property
    def feature_names(self) -> tuple[str, ...]:
        return ("c.u", "c.v")

    def desired(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        return intrinsics.principal_point

    def usable(self, detection) -> bool:
        return detection.radius > 1.0

    def measure(self, detection, intrinsics: CameraIntrinsics):
        return self.features(detection, intrinsics), intrinsics.f * self.radius / detection.radius

    def features(self, detection, intrinsics: CameraIntrinsics) -> np.ndarray:
        return np.asarray(detection.center, dtype=float)

    def interaction_matrix(self, s, depth, intrinsics: CameraIntrinsics) -> np.ndarray:
        return point_interaction_matrix(s, depth, intrinsics)

    def image_points(self, s, intrinsics: CameraIntrinsics) -> np.ndarray:
        return np.asarray(s, dtype=float).reshape(1, 2)

    def pixel_error(self, detection, intrinsics: CameraIntrinsics) -> np.ndarray:
        return self.features(detection, intrinsics) - self.desired(intrinsics)

    def pixel_scale(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        return np.ones(2)

    def visibility_points(self, detection, depth: float):
        return np.asarray(detection.center, dtype=float).reshape(1, 2), np.array([depth]), None


@dataclass(frozen=True)
class DotTarget(qs.Target):
    radius: float

    kind: ClassVar[str] = "dot"
    descriptor_names: ClassVar[tuple[str, ...]] = ("dot_centroid",)
    image_error_name: ClassVar[str] = "centre error"
    declared_by: ClassVar[str] = '<custom><numeric name="dot_radius"/>'

    @classmethod
    def from_model(cls, model: mujoco.MjModel, body_id: int, scene: str) -> DotTarget | None:
        nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, "dot_radius")
        return None if nid < 0 else cls(float(model.numeric(nid).data[0]))

    def make_descriptor(self, name: str, desired_depth: float) -> qs.FeatureDescriptor:
        return DotCentroid(self.radius, desired_depth)

    def detector(self) -> DotDetector:
        return DotDetector()

    def image_error(self, rotation, position, intrinsics, depth) -> float:
        if position[2] <= 0.0:
            return float("nan")
        return float(np.linalg.norm(intrinsics.project(position) - intrinsics.principal_point))

    def in_view(self, rotation, position, intrinsics) -> bool:
        return bool(position[2] > 0.0 and intrinsics.contains(intrinsics.project(position)))

    def extent(self) -> float:
        return 2.0 * self.radius

    def describe(self) -> str:
        return f"green dot r = {self.radius} m"

    def rerun_shape(self, rotation: np.ndarray):
        return rr.Ellipsoids3D.from_fields(half_sizes=[[self.radius] * 3], colors=[(0, 200, 0)])

    def rerun_centres(self, centres: np.ndarray):
        return rr.Ellipsoids3D.columns(centers=centres)


@pytest.fixture
def dot_scene(tmp_path):
    qs.register(DotTarget)
    path = tmp_path / "dot.xml"
    path.write_text(SCENE)
    try:
        yield str(path)
    finally:
        qs.targets.unregister("dot")


@pytest.mark.parametrize("preset", ["pinv", "qp"])
def test_a_kind_defined_in_a_test_runs_a_closed_loop(dot_scene, preset):
    scene = qs.load_scene(dot_scene, robot="free-camera")
    assert isinstance(scene.target, DotTarget) and scene.target.radius == RADIUS
    scenario = qs.Scenario(
        name="dot",
        target="dot",
        trajectory="static:shift=0.06;-0.04;0",  # Off the optical axis: something to do.
        duration_s=3.0,
        kinematic=True,
        width=320,
        height=240,
    )
    spec = qs.ControllerSpec(preset, descriptor="dot_centroid")
    result = qs.run_episode(spec, scenario, qs.SceneSpec(dot_scene, "free-camera"))
    m = result.metrics
    assert m["descriptor"] == "dot_centroid" and m["target_lost_steps"] == 0
    start = result.series["center_error_px"][0]
    assert start > 15.0  # The dot starts 18.7 px off centre (7.2 cm at 0.8 m)...
    assert m["center_error_px_steady"] < 0.5  # ...and the camera centres it.
    assert m["velocity_limit_violations"] == 0


def test_the_registry_refuses_a_second_kind_of_the_same_name_or_descriptor(dot_scene):
    @dataclass(frozen=True)
    class Other(DotTarget):
        kind: ClassVar[str] = "dot"

    with pytest.raises(ValueError, match="registered already"):
        qs.register(Other)

    @dataclass(frozen=True)
    class Copy(DotTarget):
        kind: ClassVar[str] = "dot2"

    with pytest.raises(ValueError, match="'dot_centroid' of 'dot2' is already 'dot'"):
        qs.register(Copy)
