"""Typed law settings (qp_servo.laws.settings): declared once, validated in one place,
parsed from the command line and from sweep specs with the same checks."""

from __future__ import annotations

import dataclasses

import pytest

from qp_servo.camera import CameraIntrinsics
from qp_servo.exceptions import InvalidController, QpServoError, did_you_mean
from qp_servo.laws import LAWS, PRESETS, InvalidLawOption, PinvSettings, QPSettings
from qp_servo.laws.settings import ResolvedRatesSettings
from qp_servo.scene import load_scene


def _specs(cls):
    return {s.name: s for s in cls.specs()}


def test_declarations_give_types_defaults_and_ranges() -> None:
    qp = _specs(QPSettings)
    assert (qp["smoothness"].kind, qp["smoothness"].default, qp["smoothness"].minimum) == (
        "float",
        400.0,
        0.0,
    )
    assert qp["feedforward"].kind == "bool" and qp["feedforward"].default is True
    assert qp["acceleration_limit"].optional and qp["acceleration_limit"].open_minimum
    assert qp["interaction"].choices == ("current", "desired", "mean")
    assert qp["target_model"].choices == (1, 2)
    assert _specs(ResolvedRatesSettings)["reading"].choices == ("design", "literal")
    for law in LAWS.values():  # Every law has the gain and the interaction choice.
        assert {"gain", "interaction"} <= set(_specs(law.SETTINGS))
    assert (
        qp["visibility_margin_px"]
        .describe()
        .startswith("visibility_margin_px: float | none = 20 >= 0")
    )
    assert qp["feedforward"].describe().startswith("feedforward: bool = true")


def test_settings_are_frozen_and_valid_on_construction() -> None:
    s = QPSettings()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.gain = 1.0  # type: ignore[misc]
    assert QPSettings(smoothness=100).smoothness == 100.0  # An int is a number.
    assert isinstance(QPSettings(smoothness=100).smoothness, float)
    for bad in (
        {"smoothness": "abc"},
        {"smoothness": -1.0},
        {"limit_margin": -0.5},
        {"acceleration_limit": 0.0},
        {"acceleration_limit": -1.0},
        {"visibility_margin_px": -10.0},
        {"gain": 0.0},
        {"gain": float("nan")},
        {"feedforward": "yes"},
        {"target_model": 3},
        {"target_model": 2.0},
        {"estimator": "kalman"},
        {"damping": True},
    ):
        with pytest.raises(InvalidLawOption) as info:
            QPSettings(**bad)
        key = next(iter(bad))
        assert str(info.value).startswith(f"--law-option {key}: expected "), info.value
        assert "\n" not in str(info.value)
    with pytest.raises(InvalidController, match="unknown or uninstalled solver 'nope'"):
        QPSettings(solver="nope")


@pytest.mark.parametrize(
    ("raw", "value"),
    [("true", True), ("YES", True), ("on", True), ("1", True)]
    + [("false", False), ("No", False), ("off", False), ("0", False)],
)
def test_booleans_from_text(raw, value) -> None:
    assert QPSettings.parse_text([("feedforward", raw)]) == {"feedforward": value}


@pytest.mark.parametrize("raw", ["maybe", "2", "", "none", "yess"])
def test_bad_boolean_text_names_the_option_and_type(raw) -> None:
    with pytest.raises(InvalidLawOption) as info:
        QPSettings.parse_text([("feedforward", raw)])
    message = str(info.value)
    assert message.startswith("--law-option feedforward: expected a boolean")
    assert repr(raw) in message and "\n" not in message


def test_numbers_and_none_from_text() -> None:
    parse = QPSettings.parse_text
    assert parse([("smoothness", "100")]) == {"smoothness": 100.0}
    assert parse([("visibility_margin_px", "none")]) == {"visibility_margin_px": None}
    assert parse([("visibility_margin_px", " 12.5 ")]) == {"visibility_margin_px": 12.5}
    assert parse([("target_model", "1")]) == {"target_model": 1}
    for raw in ("abc", "inf", "nan", "-inf", "1e999", "-3"):
        with pytest.raises(InvalidLawOption, match="smoothness: expected a finite number >= 0"):
            parse([("smoothness", raw)])
    with pytest.raises(InvalidLawOption, match="expected a finite number >= 0, got 'none'"):
        parse([("smoothness", "none")])  # Not optional.
    assert parse([("gain", "1"), ("gain", "3")]) == {"gain": 3.0}  # The later wins.


def test_unknown_key_suggests_the_nearest() -> None:
    with pytest.raises(InvalidLawOption) as info:
        QPSettings.parse_text([("smoothnes", "1")], law="qp")
    message = str(info.value)
    assert "qp has no such option; did you mean 'smoothness'?" in message
    with pytest.raises(InvalidLawOption) as info:
        PinvSettings().replace("paper-a", zzz=1)
    options = "(options: gain, interaction, adaptive_gain, sequencing_mu)"
    assert "did you mean" not in str(info.value) and options in str(info.value)


def test_presets_hold_only_their_changes_and_validate() -> None:
    assert PRESETS["qp"].changes == {} and PRESETS["qp"].settings == QPSettings()
    assert PRESETS["qp-points"].settings.gain == 8.0
    assert PRESETS["qp-points"].settings.smoothness == 200.0
    assert PRESETS["paper-a"].settings == PinvSettings()
    for preset in PRESETS.values():
        assert type(preset.settings) is LAWS[preset.law].SETTINGS
    changed = PRESETS["qp"].with_changes(2.5, smoothness=10)
    assert changed.gain == 2.5 and changed.changed() == {"gain": 2.5, "smoothness": 10.0}
    with pytest.raises(InvalidLawOption, match="max_twist"):
        PRESETS["paper-a"].with_changes(max_twist=1.0)  # A resolved-rates setting.


def _law(cls, period=0.02, **settings):
    scene = load_scene("sphere_tracking")
    k = CameraIntrinsics.from_model(scene.model, scene.camera, 640, 480)
    s = cls.SETTINGS(**settings)
    return cls(scene.kinematics(kinematic=True), scene.target.descriptor("sphere"), k, period, s)


def test_a_rate_gain_past_the_sampled_stability_bound_is_refused() -> None:
    """lambda T >= 2 makes e(k+1) = (1 - lambda T) e(k) diverge: refused, saying why."""
    assert _law(LAWS["pinv"], gain=99.0).gain == 99.0  # lambda T = 1.98.
    for gain, period in ((100.0, 0.02), (60.0, 1 / 30)):
        with pytest.raises(InvalidController) as info:
            _law(LAWS["pinv"], period=period, gain=gain)
        message = str(info.value)
        assert "lambda T = 2 >= 2" in message and "diverges" in message and "\n" not in message
    with pytest.raises(InvalidController, match="lambda T"):
        _law(LAWS["qp"], gain=100.0)
    # Resolved rates' gain is k_rr, not a rate: no such bound.
    assert _law(LAWS["resolved_rates"], gain=200.0).gain == 200.0


def test_settings_that_do_not_fit_the_robot_or_camera_are_refused() -> None:
    with pytest.raises(InvalidController, match="limit_margin: 10 leaves no room"):
        _law(LAWS["qp"], limit_margin=10.0)
    with pytest.raises(InvalidController, match="visibility_margin_px: 240 px leaves no room"):
        _law(LAWS["qp"], visibility_margin_px=240.0)
    with pytest.raises(InvalidController, match="control period must be a positive number"):
        _law(LAWS["qp"], period=0.0)
    assert _law(LAWS["qp"], limit_margin=0.2).settings.limit_margin == 0.2


def test_errors_are_qp_servo_errors() -> None:
    assert issubclass(InvalidLawOption, InvalidController)
    assert issubclass(InvalidLawOption, QpServoError)


def test_did_you_mean() -> None:
    assert did_you_mean("qp-triangel", ["paper-a", "qp", "qp-triangle"]) == (
        "did you mean 'qp-triangle'?"
    )
    assert did_you_mean("PAPER-A", ["paper-a", "qp"]) == "did you mean 'paper-a'?"
    assert did_you_mean("xyz", ["paper-a", "qp"]) == ""
