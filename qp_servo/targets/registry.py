r"""The target kinds qp_servo knows, and finding a scene's target among them.

One registry, filled once by :mod:`qp_servo.targets` (as qpsolvers fills its list of
backends): each kind is a :class:`~qp_servo.targets.base.Target` subclass, asked in
registration order whether a scene declares it on the target body
(:meth:`~qp_servo.targets.base.Target.from_model`). A new kind is one package and one
:func:`register` call.
"""

from __future__ import annotations

import mujoco

from ..exceptions import InvalidDescriptor, InvalidScenario, SceneError, hint
from .base import Target

#: Kind name -> Target subclass, in registration order.
_KINDS: dict[str, type[Target]] = {}


def register(kind: type[Target]) -> type[Target]:
    """Add a target kind (usable as a class decorator); returns it.

    Raises:
        ValueError: Another kind of the same name is registered, or a descriptor name
            is already another kind's (descriptor names choose the kind).
    """
    name = kind.kind
    if name in _KINDS and _KINDS[name] is not kind:
        raise ValueError(f"a target kind {name!r} is registered already")
    taken = {d: k for k, cls in _KINDS.items() if k != name for d in cls.descriptor_names}
    clash = [d for d in kind.descriptor_names if d in taken]
    if clash:
        raise ValueError(f"descriptor {clash[0]!r} of {name!r} is already {taken[clash[0]]!r}'s")
    _KINDS[name] = kind
    return kind


def unregister(name: str) -> None:
    """Remove the kind called ``name`` (e.g. one a test registered); no error if absent."""
    _KINDS.pop(name, None)


def target_kinds() -> tuple[str, ...]:
    """The registered kinds' names."""
    return tuple(_KINDS)


def target_kind(name: str) -> type[Target]:
    """The kind called ``name``.

    Raises:
        InvalidScenario: No such kind (with the nearest name).
    """
    if name not in _KINDS:
        raise InvalidScenario(
            f"unknown target kind {name!r} (choose from: {', '.join(_KINDS)}){hint(name, _KINDS)}"
        )
    return _KINDS[name]


def all_descriptor_names() -> tuple[str, ...]:
    """Every descriptor name of every kind."""
    return tuple(d for kind in _KINDS.values() for d in kind.descriptor_names)


def check_descriptor_name(name: str) -> None:
    """Raise :class:`InvalidDescriptor` (with a hint) unless ``name`` is a descriptor
    of some kind."""
    names = all_descriptor_names()
    if name not in names:
        raise InvalidDescriptor(
            f"unknown descriptor {name!r} (choose from: {', '.join(names)}){hint(name, names)}"
        )


def target_from_model(model: mujoco.MjModel, body: str, scene: str) -> Target:
    """The scene's target on the mocap body ``body``: the first registered kind whose
    :meth:`~qp_servo.targets.base.Target.from_model` finds one.

    Raises:
        SceneError: No such body, not a mocap body, a kind declared badly, or no kind
            found; one line.
    """
    body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if body_id < 0:
        raise SceneError(f"scene {scene}: no target body {body!r} (--target-body names it)")
    if model.body_mocapid[body_id] < 0:
        raise SceneError(f"scene {scene}: target body {body!r} is not a mocap body")
    for kind in _KINDS.values():
        target = kind.from_model(model, body_id, scene)
        if target is not None:
            return target
    ways = "; ".join(f"a {name}: {kind.declared_by}" for name, kind in _KINDS.items())
    raise SceneError(f"scene {scene}: target body {body!r} is no target ({ways})")
