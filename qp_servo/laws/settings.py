"""Typed law settings: one frozen dataclass per law, validated in one place.

A law's settings are a frozen dataclass (:class:`LawSettings` and its subclasses
:class:`PinvSettings`, :class:`ResolvedRatesSettings`,
:class:`~qp_servo.laws.qp.settings.QPSettings`). Each field is declared with
:func:`setting`: its type (``float``, ``int``, ``bool``, a ``Literal`` of choices, a
``tuple`` of floats, any of them ``| None``), its default, its valid range and a line
of help. The one check, :func:`validate`, runs in ``__post_init__``, so a settings
object that exists is valid, whether it was built in Python, by a preset, from
``--law-option KEY=VALUE`` (:func:`parse_text`) or from a sweep spec (:func:`coerce`).

Checks that need the robot or the camera (a joint-limit margin against the joints'
ranges, the gain against the control period) are the law's, when it is built.

No ``eval``: this module does not postpone annotations, so a field's ``type`` is the
type object itself.
"""

import dataclasses
import math
import numbers
import types
import typing
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, Self

import numpy as np

from ..exceptions import InvalidController, hint
from .gains import INTERACTION_CHOICES, AdaptiveGain

#: Words a boolean setting accepts on the command line, and their value.
BOOL_WORDS = {
    "true": True,
    "yes": True,
    "on": True,
    "1": True,
    "false": False,
    "no": False,
    "off": False,
    "0": False,
}
#: The word an optional setting takes for None.
NONE_WORD = "none"


class InvalidLawOption(InvalidController):
    """A law setting that does not exist, or a value of the wrong type or range (one
    line naming the setting)."""


def setting(
    default: Any,
    help: str,
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    open_minimum: bool = False,
    open_maximum: bool = False,
) -> Any:
    """A settings field: its default, a line of help, and its valid range (``minimum``
    and ``maximum`` included unless ``open_*``; None: unbounded)."""
    return dataclasses.field(
        default=default,
        metadata={
            "help": help,
            "minimum": minimum,
            "maximum": maximum,
            "open_minimum": open_minimum,
            "open_maximum": open_maximum,
        },
    )


@dataclass(frozen=True)
class SettingSpec:
    """What one settings field accepts (read from its declaration).

    Attributes:
        name: The field's name (the ``--law-option`` key).
        kind: ``float``, ``int``, ``bool``, ``str``, ``choice`` or ``floats`` (a tuple
            of ``count`` floats, each in the range; written ``a,b,c``).
        default: Its default value.
        optional: Whether None (``none``) is accepted.
        choices: The accepted values of a ``choice``.
        minimum, maximum: The range (None: unbounded), ``open_*``: bound excluded.
        help: One line.
    """

    name: str
    kind: str
    default: Any
    optional: bool
    choices: tuple[Any, ...]
    minimum: float | None
    maximum: float | None
    open_minimum: bool
    open_maximum: bool
    help: str
    count: int = 0

    @property
    def expected(self) -> str:
        """What a value must be, in words (for error messages)."""
        if self.kind == "choice":
            text = "one of " + ", ".join(str(c) for c in self.choices)
        elif self.kind == "bool":
            text = "a boolean (true/false, yes/no, on/off, 1/0)"
        elif self.kind == "str":
            text = "a word"
        elif self.kind == "floats":
            text = f"{self.count} finite numbers, comma-separated, each{self.range_text()}"
        else:
            text = "an integer" if self.kind == "int" else "a finite number"
            text += self.range_text()
        return f"{text} or none" if self.optional else text

    def range_text(self) -> str:
        """`` in [a, b)`` / `` >= a`` ..., or ``""`` when unbounded."""
        lo, hi = self.minimum, self.maximum
        if lo is not None and hi is not None:
            left, right = "(" if self.open_minimum else "[", ")" if self.open_maximum else "]"
            return f" in {left}{lo:g}, {hi:g}{right}"
        if lo is not None:
            return f" {'>' if self.open_minimum else '>='} {lo:g}"
        if hi is not None:
            return f" {'<' if self.open_maximum else '<='} {hi:g}"
        return ""

    def describe(self) -> str:
        """``name: type = default`` and the range (as ``qp-servo list`` shows it)."""
        kind = "|".join(str(c) for c in self.choices) if self.kind == "choice" else self.kind
        if self.kind == "floats":
            kind = ",".join(["float"] * self.count)
        if self.optional:
            kind += " | none"
        return f"{self.name}: {kind} = {show(self.default)}{self.range_text()}  ({self.help})"

    def check(self, value: Any) -> Any:
        """``value`` (a Python value: a TOML value, an argument) as this setting's type,
        checked against its range.

        Raises:
            InvalidLawOption: ``--law-option NAME: expected ..., got ...``.
        """
        if value is None or (isinstance(value, str) and value.strip().lower() == NONE_WORD):
            if self.optional:
                return None
            raise self.bad(value)
        if self.kind == "bool":
            if isinstance(value, bool | np.bool_):
                return bool(value)
            raise self.bad(value)
        if self.kind == "choice":
            for choice in self.choices:
                if value == choice and type(value) is type(choice):
                    return choice
            raise self.bad(value)
        if self.kind == "str":
            if isinstance(value, str) and value.strip():
                return value.strip()
            raise self.bad(value)
        if self.kind == "floats":
            if not isinstance(value, list | tuple) or len(value) != self.count:
                raise self.bad(value)
            try:
                return tuple(self._number(v) for v in value)
            except InvalidLawOption:
                raise self.bad(value) from None
        return self._number(value)

    def _number(self, value: Any) -> float | int:
        """A number of this setting's kind, within its range."""
        if not isinstance(value, numbers.Real) or isinstance(value, bool | np.bool_):
            raise self.bad(value)
        number = float(value)
        if not math.isfinite(number):
            raise self.bad(value)
        if self.kind == "int":
            if number != int(number):
                raise self.bad(value)
            number = int(number)
        lo, hi = self.minimum, self.maximum
        if lo is not None and (number <= lo if self.open_minimum else number < lo):
            raise self.bad(value)
        if hi is not None and (number >= hi if self.open_maximum else number > hi):
            raise self.bad(value)
        return number

    def parse(self, raw: str) -> Any:
        """The text of a value (``--law-option KEY=VALUE``) as this setting's value.

        Raises:
            InvalidLawOption: Not of the type, or out of range.
        """
        text = str(raw).strip()
        word = text.lower()
        if self.optional and word == NONE_WORD:
            return None
        if self.kind == "bool":
            if word in BOOL_WORDS:
                return BOOL_WORDS[word]
            raise self.bad(raw)
        if self.kind == "choice":
            for choice in self.choices:
                if text == str(choice):
                    return choice
            raise self.bad(raw)
        if self.kind == "str":
            return self.check(text)
        if self.kind == "floats":
            try:
                return self.check([float(part) for part in text.split(",")])
            except (ValueError, InvalidLawOption):
                raise self.bad(raw) from None
        try:
            number = float(text)
        except ValueError:
            raise self.bad(raw) from None
        if self.kind == "int" and math.isfinite(number) and number == int(number):
            return self.check(int(number))
        return self.check(number)

    def bad(self, value: Any) -> InvalidLawOption:
        return InvalidLawOption(
            f"--law-option {self.name}: expected {self.expected}, got {value!r}"
        )


def show(value: Any) -> str:
    """A value as the command line writes it (``true``, ``none``, ``0.5``)."""
    if value is None:
        return NONE_WORD
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple):
        return ",".join(show(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def _spec(field: dataclasses.Field) -> SettingSpec:
    annotation = field.type
    optional = False
    args: tuple[Any, ...] = ()
    if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
        args = tuple(a for a in typing.get_args(annotation) if a is not type(None))
        optional = len(args) < len(typing.get_args(annotation))
        if len(args) != 1:
            raise TypeError(f"setting {field.name}: one type (or None) only, got {annotation}")
        annotation = args[0]
    choices: tuple[Any, ...] = ()
    count = 0
    if typing.get_origin(annotation) is Literal:
        kind, choices = "choice", typing.get_args(annotation)
    elif typing.get_origin(annotation) is tuple and set(typing.get_args(annotation)) == {float}:
        kind, count = "floats", len(typing.get_args(annotation))
    elif annotation in (bool, int, float, str):
        kind = annotation.__name__
    else:
        raise TypeError(f"setting {field.name}: unsupported type {annotation!r}")
    meta = field.metadata
    return SettingSpec(
        name=field.name,
        kind=kind,
        default=field.default,
        optional=optional,
        choices=choices,
        minimum=meta.get("minimum"),
        maximum=meta.get("maximum"),
        open_minimum=bool(meta.get("open_minimum")),
        open_maximum=bool(meta.get("open_maximum")),
        help=meta.get("help", ""),
        count=count,
    )


@dataclass(frozen=True)
class LawSettings:
    """The settings every law has.

    Attributes:
        gain: The law's gain (for most laws lambda in 1/s: the ideal closed loop is
            de/dt = -lambda e).
        interaction: The interaction matrix at the ``current`` features and depth, at
            the ``desired`` ones, or their ``mean`` (ViSP's choices of the same names;
            :mod:`~qp_servo.laws.gains`).
        adaptive_gain: ViSP's adaptive gain ``(lambda_0, lambda_inf, slope)``, in the
            gain's units, with ``lambda_0 > lambda_inf``: when set it replaces ``gain``
            (:class:`~qp_servo.laws.gains.AdaptiveGain`); None: the constant ``gain``.
        sequencing_mu: Continuous sequencing's rate mu, 1/s: the command starts from
            zero (:class:`~qp_servo.laws.gains.Sequencing`); 0: off.
    """

    #: Whether ``gain`` is the rate lambda of de/dt = -lambda e (1/s): then the law
    #: refuses lambda T >= 2, where the discrete loop e_{k+1} = (1 - lambda T) e_k
    #: diverges (:meth:`check_gain`).
    gain_is_rate: ClassVar[bool] = True

    gain: float = setting(1.0, "lambda, 1/s", minimum=0.0, open_minimum=True)
    interaction: Literal[INTERACTION_CHOICES] = setting(
        "current", "interaction matrix at the current or desired features, or their mean"
    )
    adaptive_gain: tuple[float, float, float] | None = setting(
        None,
        "ViSP's adaptive gain l0,linf,slope; replaces gain",
        minimum=0.0,
        open_minimum=True,
    )
    sequencing_mu: float = setting(0.0, "continuous sequencing rate mu, 1/s; 0: off", minimum=0.0)

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            spec = _spec(field)
            object.__setattr__(self, field.name, spec.check(getattr(self, field.name)))
        if self.adaptive_gain is not None:
            zero, infinity, _ = self.adaptive_gain
            if not zero > infinity:
                raise InvalidLawOption(
                    f"--law-option adaptive_gain: lambda_0 ({zero:g}) must exceed "
                    f"lambda_inf ({infinity:g}): the gain falls from lambda_0 at the goal to "
                    "lambda_inf far from it (for a constant gain set gain instead)"
                )

    def adaptive(self) -> AdaptiveGain | None:
        """The adaptive gain of :attr:`adaptive_gain` (None: the constant gain)."""
        return None if self.adaptive_gain is None else AdaptiveGain(*self.adaptive_gain)

    @property
    def peak_gain(self) -> float:
        """The largest gain the law uses: ``gain``, or the adaptive gain's lambda_0."""
        return self.gain if self.adaptive_gain is None else self.adaptive_gain[0]

    @classmethod
    def specs(cls) -> list[SettingSpec]:
        """The settings' declarations, in field order."""
        return [_spec(f) for f in dataclasses.fields(cls)]

    @classmethod
    def spec(cls, name: str, law: str = "") -> SettingSpec:
        """The declaration of setting ``name``.

        Raises:
            InvalidLawOption: No such setting (with the nearest name, and the list).
        """
        specs = {s.name: s for s in cls.specs()}
        if name in specs:
            return specs[name]
        raise InvalidLawOption(
            f"--law-option {name}: {law or cls.__name__} has no such option{hint(name, specs)}"
            f" (options: {', '.join(specs)})"
        )

    @classmethod
    def parse_text(cls, pairs: Iterable[tuple[str, str]], law: str = "") -> dict[str, Any]:
        """``(key, text)`` pairs (``--law-option KEY=VALUE``) as typed values (later keys
        win); each checked against its type and range.

        Raises:
            InvalidLawOption: An unknown key (with "did you mean"), or a bad value.
        """
        return {key.strip(): cls.spec(key.strip(), law).parse(raw) for key, raw in pairs}

    def replace(self, law: str = "", **changes: Any) -> Self:
        """A copy with some settings changed, each checked (unknown names included).

        Raises:
            InvalidLawOption: An unknown setting or a bad value.
        """
        for key, value in changes.items():
            changes[key] = self.spec(key, law).check(value)
        return dataclasses.replace(self, **changes)

    def changed(self) -> dict[str, Any]:
        """The settings that differ from the class's defaults."""
        default = type(self)()
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if getattr(self, f.name) != getattr(default, f.name)
        }

    def as_dict(self) -> dict[str, Any]:
        """Every setting, JSON-ready."""
        return dataclasses.asdict(self)

    def check_gain(self, period: float) -> None:
        """Refuse a rate gain with lambda T >= 2 (the discrete loop diverges).

        Raises:
            InvalidController: One line saying why and what range works.
        """
        if not self.gain_is_rate:
            return
        product = self.peak_gain * period
        if product >= 2.0:
            what = "gain" if self.adaptive_gain is None else "adaptive_gain lambda_0"
            raise InvalidController(
                f"{what} {self.peak_gain:g} /s at a period of {period:g} s gives lambda T = "
                f"{product:g} >= 2: the sampled loop e(k+1) = (1 - lambda T) e(k) diverges; "
                f"use a gain below {2.0 / period:g} /s (below {1.0 / period:g} it does not "
                "overshoot)"
            )


@dataclass(frozen=True)
class PinvSettings(LawSettings):
    """The pseudo-inverse law's settings (eq. 5)."""

    gain: float = setting(2.0, "lambda, 1/s", minimum=0.0, open_minimum=True)


@dataclass(frozen=True)
class ResolvedRatesSettings(LawSettings):
    """The resolved-rates law's settings (eq. 6).

    Attributes:
        gain: k_rr, the twist magnitude (m/s or rad/s) per px of MAE.
        max_twist: The cap on the twist norm.
        reading: ``design`` (direction from eq. 5, magnitude from the error) or
            ``literal`` (eq. 6 as printed: eq. 5 with gain k_rr).
    """

    gain_is_rate: ClassVar[bool] = False

    gain: float = setting(0.004, "k_rr, twist per px of MAE", minimum=0.0, open_minimum=True)
    max_twist: float = setting(0.5, "cap on the twist norm", minimum=0.0, open_minimum=True)
    reading: Literal["design", "literal"] = setting("design", "reading of eq. 6")


def settings_of(values: Mapping[str, Any] | LawSettings | None, cls: type[LawSettings]):
    """``values`` as a ``cls`` (a mapping of changes to the defaults, or an instance)."""
    if values is None:
        return cls()
    if isinstance(values, cls):
        return values
    if isinstance(values, LawSettings):
        raise InvalidController(f"expected {cls.__name__}, got {type(values).__name__}")
    return cls().replace(**dict(values))
