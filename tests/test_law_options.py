"""Tests of the typed law options (qp_servo.law_options)."""

from __future__ import annotations

import pytest

from qp_servo.exceptions import InvalidController, QpServoError, did_you_mean
from qp_servo.laws.options import (
    InvalidLawOption,
    OptionSpec,
    option_specs,
    parse_option,
    parse_options,
    split_option,
)
from qp_servo.laws.presets import LAWS
from qp_servo.laws.qp.law import QPLaw
from qp_servo.laws.resolved_rates import ResolvedRatesLaw


def _specs(cls) -> dict[str, OptionSpec]:
    return {s.name: s for s in option_specs(cls)}


def test_specs_come_from_the_signature() -> None:
    qp = _specs(QPLaw)
    assert qp["smoothness"] == OptionSpec("smoothness", "float", 400.0)
    assert qp["feedforward"] == OptionSpec("feedforward", "bool", True)
    assert qp["solver"].type_name == "str" and qp["solver"].default == "daqp"
    # float | np.ndarray | None: a number, or none.
    assert qp["acceleration_limit"].type_name == "float" and qp["acceleration_limit"].optional
    assert qp["interaction"].choices == ("current", "desired")
    assert list(qp)[-1] == "interaction"
    assert _specs(ResolvedRatesLaw)["reading"].choices == ("design", "literal")
    for cls in LAWS.values():  # Every law has the interaction option.
        assert "interaction" in _specs(cls)
    assert qp["visibility_margin_px"].describe() == "visibility_margin_px: float | none = 20.0"
    assert qp["feedforward"].describe() == "feedforward: bool = true"


@pytest.mark.parametrize(
    ("raw", "value"),
    [("true", True), ("YES", True), ("on", True), ("1", True)]
    + [("false", False), ("No", False), ("off", False), ("0", False)],
)
def test_booleans(raw, value) -> None:
    assert parse_option(QPLaw, "feedforward", raw) is value


@pytest.mark.parametrize("raw", ["maybe", "2", "", "none", "yess"])
def test_bad_boolean_is_an_error_naming_the_option_and_type(raw) -> None:
    with pytest.raises(InvalidLawOption) as info:
        parse_option(QPLaw, "feedforward", raw)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("--law-option feedforward: expected a boolean")
    assert repr(raw) in message


def test_numbers() -> None:
    assert parse_option(QPLaw, "smoothness", "100") == 100.0
    assert isinstance(parse_option(QPLaw, "smoothness", "100"), float)
    assert parse_option(QPLaw, "visibility_margin_px", "none") is None
    assert parse_option(QPLaw, "visibility_margin_px", " 12.5 ") == 12.5
    for raw in ("abc", "inf", "nan", "-inf", "1e999"):
        with pytest.raises(InvalidLawOption, match="smoothness: expected a finite number"):
            parse_option(QPLaw, "smoothness", raw)
    with pytest.raises(InvalidLawOption, match="expected a finite number, got 'none'"):
        parse_option(QPLaw, "smoothness", "none")  # Not optional.


def test_choices_and_words() -> None:
    assert parse_option(QPLaw, "interaction", "desired") == "desired"
    with pytest.raises(InvalidLawOption, match="interaction: expected one of current, desired"):
        parse_option(QPLaw, "interaction", "future")
    assert parse_option(QPLaw, "solver", "osqp") == "osqp"  # The law checks solver names.


def test_unknown_key_suggests_the_nearest() -> None:
    with pytest.raises(InvalidLawOption) as info:
        parse_option(QPLaw, "smoothnes", "1")
    message = str(info.value)
    assert "did you mean 'smoothness'?" in message and "\n" not in message
    with pytest.raises(InvalidLawOption) as info:
        parse_option(LAWS["pinv"], "zzz", "1")
    assert "did you mean" not in str(info.value) and "options: interaction" in str(info.value)


def test_errors_are_qp_servo_errors() -> None:
    assert issubclass(InvalidLawOption, InvalidController)
    assert issubclass(InvalidLawOption, QpServoError)


def test_did_you_mean() -> None:
    assert did_you_mean("qp-triangel", ["paper-a", "qp", "qp-triangle"]) == (
        "did you mean 'qp-triangle'?"
    )
    assert did_you_mean("PAPER-A", ["paper-a", "qp"]) == "did you mean 'paper-a'?"
    assert did_you_mean("xyz", ["paper-a", "qp"]) == ""


def test_parse_options_and_split() -> None:
    assert split_option(" feedforward = off ") == ("feedforward", "off")
    for bad in ("feedforward", "=1", "smoothness="):
        with pytest.raises(InvalidLawOption, match="needs KEY=VALUE"):
            split_option(bad)
    pairs = [split_option("feedforward=no"), split_option("smoothness=50")]
    assert parse_options(QPLaw, pairs) == {"feedforward": False, "smoothness": 50.0}
