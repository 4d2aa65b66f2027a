"""Typed law options (``--law-option KEY=VALUE``), read from the laws' signatures.

A law's options are the keyword-only parameters of its ``__init__`` (with their
annotations and defaults, e.g. :class:`~qp_servo.controllers.qp.QPLaw`'s
``smoothness: float = 400.0``) and the ``interaction`` choice every law has.
:func:`option_specs` lists them with a type name and default (for ``qp-servo list``),
:func:`parse_option` turns the text of one value into that type, or raises
:class:`InvalidLawOption` with one line naming the option and the expected type:

- ``bool``: true/false, yes/no, on/off, 1/0 (any case); anything else is an error
  (``feedforward=maybe`` no longer leaves the feed-forward on);
- ``int``, ``float``: a finite number (an ``int`` has no fractional part);
- ``str``: any word, or one of the option's choices when it has some (``interaction``);
- optional ones (``float | None``) also take ``none``.

An unknown key is an error that proposes the nearest name
(:func:`qp_servo.exceptions.did_you_mean`).
"""

from __future__ import annotations

import inspect
import math
import types
import typing
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from ..exceptions import InvalidController, hint
from .base import INTERACTION_CHOICES
from .qp.law import ESTIMATORS
from .resolved_rates import READINGS

#: Words a boolean option accepts, and their value.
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
#: The word an optional option takes for None.
NONE_WORD = "none"

#: Choices of the string options that have a fixed set.
_CHOICES: dict[str, tuple[str, ...]] = {
    "interaction": tuple(INTERACTION_CHOICES),
    "reading": tuple(READINGS),
    "estimator": tuple(ESTIMATORS),
}
#: Types an option value can be parsed to, by annotation.
_SCALARS = {bool: "bool", int: "int", float: "float", str: "str"}


class InvalidLawOption(InvalidController):
    """A law option that does not exist or a value of the wrong type (one line)."""


@dataclass(frozen=True)
class OptionSpec:
    """One law option: its name, value type, default, whether ``none`` is accepted and
    its choices (for a string option with a fixed set)."""

    name: str
    type_name: str
    default: object
    optional: bool = False
    choices: tuple[str, ...] = ()

    @property
    def expected(self) -> str:
        """What a value must be, in words (for error messages)."""
        if self.choices:
            text = "one of " + ", ".join(self.choices)
        else:
            text = {
                "bool": "a boolean (true/false, yes/no, on/off, 1/0)",
                "int": "an integer",
                "float": "a finite number",
                "str": "a word",
            }[self.type_name]
        return f"{text} or none" if self.optional else text

    def describe(self) -> str:
        """``name: type = default`` (as ``qp-servo list`` shows it)."""
        kind = "|".join(self.choices) if self.choices else self.type_name
        if self.optional:
            kind += " | none"
        default = NONE_WORD if self.default is None else _show(self.default)
        return f"{self.name}: {kind} = {default}"


def _show(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def _resolve(annotation: object, module_globals: dict) -> object:
    """An annotation as an object (postponed annotations are strings)."""
    if isinstance(annotation, str):
        try:
            return eval(annotation, dict(module_globals))  # noqa: S307 - our own source
        except Exception:
            return annotation
    return annotation


def _kind(annotation: object, default: object) -> tuple[str, bool]:
    """(type name, accepts none) of an annotation; the default's type if unannotated."""
    optional = default is None
    if annotation is inspect.Parameter.empty:
        return _SCALARS.get(type(default), "str"), optional
    args: Sequence[object] = ()
    if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
        args = typing.get_args(annotation)
    if args:
        optional = optional or type(None) in args
        for candidate in (bool, int, float, str):  # The first scalar of the union.
            if candidate in args:
                return _SCALARS[candidate], optional
        return "float", optional  # e.g. float | np.ndarray: a number from the CLI.
    if isinstance(annotation, type) and annotation in _SCALARS:
        return _SCALARS[annotation], optional
    return _SCALARS.get(type(default), "str"), optional


def option_specs(law_cls: type) -> list[OptionSpec]:
    """The options of a law class: its keyword-only ``__init__`` parameters and
    ``interaction``, in signature order."""
    init = law_cls.__init__
    module_globals = getattr(init, "__globals__", {})
    specs = []
    for p in inspect.signature(init).parameters.values():
        if p.kind is not p.KEYWORD_ONLY:
            continue
        type_name, optional = _kind(_resolve(p.annotation, module_globals), p.default)
        default = None if p.default is inspect.Parameter.empty else p.default
        specs.append(OptionSpec(p.name, type_name, default, optional, _CHOICES.get(p.name, ())))
    if not any(s.name == "interaction" for s in specs):
        specs.append(
            OptionSpec("interaction", "str", INTERACTION_CHOICES[0], False, _CHOICES["interaction"])
        )
    return specs


def spec_for(law_cls: type, key: str, law_name: str | None = None) -> OptionSpec:
    """The option ``key`` of a law.

    Raises:
        InvalidLawOption: No such option (with the nearest name, and the list).
    """
    specs = {s.name: s for s in option_specs(law_cls)}
    if key in specs:
        return specs[key]
    law = law_name or getattr(law_cls, "law", law_cls.__name__)
    raise InvalidLawOption(
        f"--law-option {key}: {law} has no such option{hint(key, specs)}"
        f" (options: {', '.join(specs)})"
    )


def parse_value(spec: OptionSpec, raw: str) -> object:
    """The text of a value as ``spec``'s type.

    Raises:
        InvalidLawOption: ``--law-option NAME: expected TYPE, got 'RAW'``.
    """
    text = str(raw).strip()
    word = text.lower()

    def bad() -> InvalidLawOption:
        return InvalidLawOption(f"--law-option {spec.name}: expected {spec.expected}, got {raw!r}")

    if spec.optional and word == NONE_WORD:
        return None
    if spec.type_name == "bool":
        if word in BOOL_WORDS:
            return BOOL_WORDS[word]
        raise bad()
    if spec.type_name in ("int", "float"):
        try:
            value = float(text)
        except ValueError:
            raise bad() from None
        if not math.isfinite(value):
            raise bad()
        if spec.type_name == "int":
            if value != int(value):
                raise bad()
            return int(value)
        return value
    if spec.choices and text not in spec.choices:
        raise bad()
    if not text:
        raise bad()
    return text


def parse_option(law_cls: type, key: str, raw: str, law_name: str | None = None) -> object:
    """The value of ``--law-option key=raw`` for a law class, in the option's type.

    Raises:
        InvalidLawOption: An unknown key (with "did you mean"), or a value that is not
            of the option's type (one line naming the option and the expected type).
    """
    return parse_value(spec_for(law_cls, key.strip(), law_name), raw)


def parse_options(
    law_cls: type, pairs: Iterable[tuple[str, str]], law_name: str | None = None
) -> dict[str, object]:
    """Several ``(key, raw)`` pairs parsed with :func:`parse_option` (later keys win)."""
    return {key.strip(): parse_option(law_cls, key, raw, law_name) for key, raw in pairs}


def split_option(text: str) -> tuple[str, str]:
    """``KEY=VALUE`` as ``(key, raw value)``, both stripped.

    Raises:
        InvalidLawOption: No ``=``, or an empty key or value.
    """
    key, sep, raw = text.partition("=")
    if not sep or not key.strip() or not raw.strip():
        raise InvalidLawOption(f"--law-option needs KEY=VALUE, got {text!r}")
    return key.strip(), raw.strip()
