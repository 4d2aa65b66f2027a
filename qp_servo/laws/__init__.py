"""Control laws: the paper's pseudo-inverse (eq. 5) and resolved rates (eq. 6), and
the QP controller; presets bind a law to a descriptor and gains."""

from .base import Command, Controller, FeatureState, Observation
from .pinv import PseudoInverseLaw
from .presets import PRESETS, make_factory
from .qp.law import QPLaw
from .resolved_rates import ResolvedRatesLaw

__all__ = [
    "PRESETS",
    "Command",
    "Controller",
    "FeatureState",
    "Observation",
    "PseudoInverseLaw",
    "QPLaw",
    "ResolvedRatesLaw",
    "make_factory",
]
