"""Control laws: the paper's pseudo-inverse (eq. 5) and resolved rates (eq. 6), and
the QP law; typed settings for each; presets bind a law to a descriptor and settings.

- :mod:`.base`: what every law shares (:class:`Observation`, :class:`Command`,
  :class:`FeatureState`, :class:`Law`);
- :mod:`.settings`: typed, validated settings (:class:`LawSettings` and the laws');
- :mod:`.pinv`, :mod:`.resolved_rates`: the paper's laws;
- :mod:`.qp`: the QP law, with its tasks, limits, estimators and backends;
- :mod:`.presets`: the named controllers;
- :mod:`.status`: the status word of each command.
"""

from .base import Command, FeatureState, Law, Observation
from .pinv import PseudoInverseLaw
from .presets import LAWS, PRESETS, LawFactory, Preset, check_preset_name, make_factory
from .qp.law import QPLaw
from .qp.settings import QPSettings
from .resolved_rates import ResolvedRatesLaw
from .settings import (
    InvalidLawOption,
    LawSettings,
    PinvSettings,
    ResolvedRatesSettings,
    SettingSpec,
)
from .status import LawStatus

__all__ = [
    "LAWS",
    "PRESETS",
    "Command",
    "FeatureState",
    "InvalidLawOption",
    "Law",
    "LawFactory",
    "LawSettings",
    "LawStatus",
    "Observation",
    "PinvSettings",
    "Preset",
    "PseudoInverseLaw",
    "QPLaw",
    "QPSettings",
    "ResolvedRatesLaw",
    "ResolvedRatesSettings",
    "SettingSpec",
    "check_preset_name",
    "make_factory",
]
