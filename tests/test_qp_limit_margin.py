"""The QP's joint-limit margin stands for what its kinematic model leaves out: a servo
that carries out a command up to a period late moves a braking joint up to
T min(qdot_max, a T) further than planned. A margin below that is refused; at that
margin a dynamic run on joint_limit crosses no limit (with margin 0, qp and qp-image
crossed joint 1's limit on 18-40 steps by up to 0.57 mrad)."""

import pytest

from qp_servo.camera import CameraIntrinsics
from qp_servo.cli.main import main
from qp_servo.exceptions import InvalidController
from qp_servo.laws.presets import make_factory
from qp_servo.runs.episode import ControllerSpec, run_controller
from qp_servo.scenario import load_scenario
from qp_servo.scene.contract import load_scene
from qp_servo.targets.sphere.target import SphereTarget

K = CameraIntrinsics.from_fovy(640, 480, 60.0)
#: The Puma's bound at 50 Hz: T min(qdot_max, a T) = 0.02 min(1.5, 20 x 0.02) rad.
PUMA_MARGIN_50HZ = 0.008


@pytest.fixture(scope="module")
def kin():
    return load_scene("sphere_tracking").kinematics()


@pytest.mark.parametrize("preset", ["qp", "qp-image"])
@pytest.mark.parametrize("margin", [0.0, 0.0079])
def test_a_margin_below_a_periods_braking_overshoot_is_refused(kin, preset, margin):
    with pytest.raises(InvalidController, match=r"limit_margin: .* below 0\.008 rad"):
        make_factory(preset, limit_margin=margin)(kin, K, SphereTarget(0.05), 0.02)


def test_the_bound_follows_the_period_and_the_acceleration_limit(kin):
    """At 100 Hz the bound is 0.01 x 0.2 = 2 mrad; without an acceleration limit the
    velocity bound sets it (0.02 x 1.5 = 30 mrad at 50 Hz)."""
    make_factory("qp", limit_margin=0.002)(kin, K, SphereTarget(0.05), 0.01)
    with pytest.raises(InvalidController, match=r"below 0\.03 rad"):
        factory = make_factory("qp", limit_margin=0.02, acceleration_limit=None)
        factory(kin, K, SphereTarget(0.05), 0.02)


def test_at_the_bound_a_dynamic_run_crosses_no_joint_limit():
    """The first 3.2 s: joint 1 meets its limit at 1.7-2.9 s (margin 0 crossed it
    there, from step 91)."""
    scenario = load_scenario("joint_limit").with_overrides(vision="exact", duration_s=3.2)
    spec = ControllerSpec("qp", options={"solver": "quadprog", "limit_margin": PUMA_MARGIN_50HZ})
    metrics = run_controller(spec, scenario).metrics
    assert metrics["joint_limit_violations"] == 0


def test_the_probe_exits_2_with_one_line(capsys):
    code = main(
        ["run", "--scenario", "joint_limit", "--controller", "qp", "--quiet",
         "--law-option", "limit_margin=0", "--duration", "0.1"]
    )  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "limit_margin" in err, err
