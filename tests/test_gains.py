"""ViSP's servo options (qp_servo/laws/gains.py): the adaptive gain, continuous
sequencing and the mean interaction matrix, in the pseudo-inverse law, resolved rates
and the QP; and ViSP's published iteration counts reproduced (benchmarks/visp_gains.py).
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from qp_servo.exceptions import InvalidController
from qp_servo.laws import Observation
from qp_servo.laws.gains import AdaptiveGain
from qp_servo.laws.pinv import PseudoInverseLaw
from qp_servo.laws.qp.law import QPLaw
from qp_servo.laws.qp.settings import QPSettings
from qp_servo.laws.resolved_rates import ResolvedRatesLaw
from qp_servo.laws.settings import InvalidLawOption, PinvSettings, ResolvedRatesSettings
from qp_servo.robots import FreeCameraKinematics
from qp_servo.robots.free_camera import twist_matrix
from qp_servo.targets.marker.descriptors import MarkerPointsDescriptor, make_marker_descriptor
from qp_servo.targets.marker.detection import MarkerDetection
from qp_servo.targets.marker.geometry import marker_corners

BENCHMARK = Path(__file__).resolve().parents[1] / "benchmarks" / "visp_gains.py"


def _benchmark():
    spec = importlib.util.spec_from_file_location("visp_gains", BENCHMARK)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


VISP = _benchmark()
K = VISP.INTRINSICS


def _start_detection(world_T_camera: np.ndarray | None = None) -> MarkerDetection:
    """The corners of ViSP's square seen from its start pose (or from ``world_T_camera``)."""
    world_T_marker = np.eye(4)
    world_T_marker[:3, :3] = Rotation.from_rotvec(np.radians(VISP.START_THETA_U_DEG)).as_matrix()
    world_T_marker[:3, 3] = VISP.START_TRANSLATION_M
    camera = np.eye(4) if world_T_camera is None else world_T_camera
    camera_T_marker = np.linalg.inv(camera) @ world_T_marker
    corners = marker_corners(0.2) @ camera_T_marker[:3, :3].T + camera_T_marker[:3, 3]
    return MarkerDetection(0, K.project(corners))


def _law(cls, settings):
    return cls(
        FreeCameraKinematics(1.0, math.radians(90.0)),
        MarkerPointsDescriptor(0.2, 0.75, "points"),
        K,
        0.04,
        settings,
    )


def test_adaptive_gain_is_visps_curve():
    gain = AdaptiveGain(4.0, 0.4, 30.0)
    assert gain(0.0) == pytest.approx(4.0, abs=1e-15)
    assert gain(1e3) == pytest.approx(0.4, abs=1e-12)
    h = 1e-7  # lambda'(0) = -slope: ViSP's "slope at 0".
    assert (gain(h) - gain(0.0)) / h == pytest.approx(-30.0, rel=1e-5)
    xs = np.linspace(0.0, 1.0, 50)
    assert np.all(np.diff([gain(x) for x in xs]) < 0.0)  # Falls from lambda_0 to lambda_inf.


def test_adaptive_gain_acts_on_the_infinity_norm_of_the_gain_free_twist():
    law = _law(PseudoInverseLaw, PinvSettings(adaptive_gain=(4.0, 0.4, 30.0)))
    state = law.feature_state(_start_detection())
    x = float(np.max(np.abs(np.linalg.pinv(state.interaction) @ state.error)))
    expected = AdaptiveGain(4.0, 0.4, 30.0)(x)
    command = law.compute(Observation(0.0, np.zeros(6), np.zeros(6), _start_detection()))
    twist = np.linalg.pinv(state.interaction) @ (-expected * state.error)
    np.testing.assert_allclose(command.qdot, twist, rtol=1e-12, atol=1e-15)


def test_settings_parse_and_refuse():
    parsed = PinvSettings.parse_text(
        [("adaptive_gain", "4,0.4,30"), ("sequencing_mu", "4"), ("interaction", "mean")]
    )
    assert parsed == {
        "adaptive_gain": (4.0, 0.4, 30.0),
        "sequencing_mu": 4.0,
        "interaction": "mean",
    }
    assert PinvSettings(**parsed).peak_gain == 4.0
    assert PinvSettings().replace(adaptive_gain=[4, 0.4, 30]).adaptive_gain == (4.0, 0.4, 30.0)
    for text in ("4,0.4", "4,-1,30", "a,b,c", "4,0.4,30,1", "4,0.4,inf"):
        with pytest.raises(InvalidLawOption, match="adaptive_gain"):
            PinvSettings.parse_text([("adaptive_gain", text)])
    with pytest.raises(InvalidLawOption, match="must exceed"):
        PinvSettings(adaptive_gain=(0.4, 4.0, 30.0))
    with pytest.raises(InvalidLawOption, match="sequencing_mu"):
        PinvSettings.parse_text([("sequencing_mu", "-1")])
    # The sampled loop's bound applies to the largest gain, lambda_0.
    with pytest.raises(InvalidController, match="adaptive_gain lambda_0 60"):
        _law(PseudoInverseLaw, PinvSettings(gain=0.5, adaptive_gain=(60.0, 0.4, 30.0)))
    assert (
        "adaptive_gain: float,float,float | none" in PinvSettings.spec("adaptive_gain").describe()
    )


def test_mean_interaction_is_the_mean_of_current_and_desired():
    detection = _start_detection()
    states = {
        choice: _law(PseudoInverseLaw, PinvSettings(interaction=choice)).feature_state(detection)
        for choice in ("current", "desired", "mean")
    }
    np.testing.assert_allclose(
        states["mean"].interaction,
        0.5 * (states["current"].interaction + states["desired"].interaction),
        rtol=1e-14,
    )
    assert not np.allclose(states["current"].interaction, states["desired"].interaction)


def _run(law, steps: int) -> list[np.ndarray]:
    """The commands of ``steps`` periods of ViSP's case (free camera, exact corners)."""
    camera = np.eye(4)
    commands = []
    qdot = np.zeros(6)
    for k in range(steps):
        q = np.concatenate([camera[:3, 3], Rotation.from_matrix(camera[:3, :3]).as_rotvec()])
        command = law.compute(Observation(0.04 * k, q, qdot, _start_detection(camera)))
        camera = camera @ expm(0.04 * twist_matrix(command.qdot))
        qdot = command.qdot
        commands.append(command.qdot)
    return commands


@pytest.mark.parametrize(
    ("cls", "settings"),
    [
        (PseudoInverseLaw, PinvSettings(gain=0.5, sequencing_mu=4.0)),
        (ResolvedRatesLaw, ResolvedRatesSettings(sequencing_mu=4.0)),
        (QPLaw, QPSettings(gain=0.5, sequencing_mu=4.0)),
    ],
)
def test_continuous_sequencing_starts_from_zero_and_fades(cls, settings):
    plain = _run(_law(cls, settings.replace(sequencing_mu=0.0)), 3)
    law = _law(cls, settings)
    sequenced = _run(law, 3)
    assert np.max(np.abs(plain[0])) > 0.05  # Without it the first command jumps...
    assert np.max(np.abs(sequenced[0])) < 1e-12  # ...with it, it starts at rest,
    assert 0.0 < np.linalg.norm(sequenced[1]) < np.linalg.norm(plain[1])  # and grows.
    law.reset()  # A reset starts the sequencing again.
    assert np.max(np.abs(_run(law, 1)[0])) < 1e-12


def test_qp_feedback_takes_the_adaptive_gain():
    """Near the goal the adaptive gain is near lambda_0: the QP's feature task uses it."""
    law = _law(QPLaw, QPSettings(gain=0.5, adaptive_gain=(4.0, 0.4, 30.0)))
    detection = _start_detection()
    law.compute(Observation(0.0, np.zeros(6), np.zeros(6), detection))
    state = law.feature_state(detection)
    expected = AdaptiveGain(4.0, 0.4, 30.0).of_error(state.error, state.interaction)
    assert law.parts.feature_task.gain_per_s == pytest.approx(expected, rel=1e-9)
    assert 0.4 < expected < 4.0


def test_visps_published_iteration_counts():
    """ViSP's tutorial-boost-vs: 191 iterations at the constant gain 0.5, 91 with the
    adaptive gain (4, 0.4, 30), 98 with continuous sequencing (mu = 4) too."""
    for settings, published in VISP.CASES.values():
        result = VISP.converge(settings)
        assert result["iterations"] == published, settings
        assert result["saturated_steps"] == 0
        assert result["final_translation_error_mm"] < 10.0


@pytest.mark.parametrize("estimator", ["world", "image"])
def test_qp_mean_interaction_in_both_estimators(estimator):
    """The world estimator's L is at its predicted features (2.5-D: it recovers the
    pose), the image estimator's at the measured ones (points)."""
    name = "2.5d" if estimator == "world" else "points"
    descriptor = make_marker_descriptor(name, 0.2, 0.75)
    law = QPLaw(
        FreeCameraKinematics(1.0, math.radians(90.0)),
        descriptor,
        K,
        0.04,
        QPSettings(interaction="mean", estimator=estimator),
    )
    command = law.compute(Observation(0.0, np.zeros(6), np.zeros(6), _start_detection()))
    state = command.features
    assert state.measured == (estimator == "image")
    current = descriptor.interaction_matrix(state.s, state.depth, K)
    desired = descriptor.interaction_matrix(law.s_star, descriptor.desired_depth, K)
    assert not np.allclose(current, desired)
    np.testing.assert_allclose(state.interaction, 0.5 * (current + desired), rtol=1e-12)
