"""Sweep specs: a TOML grid of controllers x scenarios x parameter lists x seeds.

::

    description = "optional, for humans"
    controllers = ["paper-c", "qp"]      # presets (qp_servo.laws.presets.PRESETS)
    scenarios = ["circle"]               # shipped names, or TOML paths (relative to the spec)
    seeds = 5                            # 0..4, or a list such as [3, 7, 11]
    robot = "arm"                        # or "free-camera" (the robot kind; default arm)
    [set]                                # fixed overrides, one value each
    duration_s = 6.0
    [grid]                               # lists; the sweep is their cartesian product
    pixel_noise_px = [0.0, 0.5, 1.0]
    "law.smoothness" = [100.0, 200.0]    # a law option, as --law-option smoothness=

A key of ``[set]`` or ``[grid]`` is a scenario field (any but ``name`` and ``seed``),
``law.OPTION`` (a law option, for every controller of the sweep), ``gain`` or
``descriptor`` (the preset's overrides). Everything a spec names is checked by
:func:`load_spec` before any run: unknown keys, controllers, scenarios or law option
names, empty lists, scenario values (each cell's scenario is built), and every law
setting's value with the typed checks of ``--law-option`` (one value of an axis at a
time).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..exceptions import QpServoError
from ..laws.presets import PRESETS, check_preset_name
from ..runs.episode import ControllerSpec
from ..scenario import Scenario, load_scenario
from ..scene.contract import ROBOT_KINDS, load_scene
from ..targets.registry import check_descriptor_name, target_kind
from ..toml_files import read_toml

LAW_PREFIX = "law."
#: Keys of a spec's top level.
TOP_KEYS = ("description", "controllers", "scenarios", "seeds", "robot", "set", "grid")
#: Most cells a spec may have unless the caller allows more (``qp-servo sweep --yes``):
#: 100 000 runs of a 20 s scenario take about four days on 2 cores.
MAX_CELLS = 100_000
#: Controller overrides allowed in [set] and [grid] besides ``law.*``.
CONTROLLER_KEYS = ("gain", "descriptor")


class InvalidSweep(QpServoError):
    """A sweep spec or sweep option that cannot be run (one line, naming the problem)."""


@dataclass(frozen=True)
class Cell:
    """One closed-loop run of a sweep.

    Attributes:
        controller: Preset name.
        scenario: The scenario's name (the ``scenario`` column).
        seed: The run's seed.
        params: ``(key, value)`` of the grid, in the spec's order (one column each).
        controller_spec: What :func:`qp_servo.runs.episode.run_controller` runs.
        scenario_obj: The scenario with every override and the seed applied.
        index: Position in the sweep's order.
        robot: The robot kind (``arm``, ``free-camera``): its default scene for the
            scenario's target unless the scenario names one.
    """

    controller: str
    scenario: str
    seed: int
    params: tuple[tuple[str, Any], ...]
    controller_spec: ControllerSpec
    scenario_obj: Scenario
    index: int = 0
    robot: str = "arm"

    @property
    def cell_id(self) -> str:
        """A stable id of everything that defines the run (controller and full scenario):
        two cells with the same id give the same metrics."""
        spec = self.controller_spec
        payload = {
            "controller": [spec.name, spec.descriptor, spec.gain, sorted(map(list, spec.options))],
            "scenario": self.scenario_obj.to_dict(),
        }
        if self.robot != "arm":  # An arm cell's id is what it was before the key existed.
            payload["robot"] = self.robot
        text = json.dumps(payload, sort_keys=True, default=str)
        return hashlib.sha1(text.encode()).hexdigest()[:16]

    def labels(self) -> dict[str, Any]:
        """The row's identifying columns: controller, scenario, seed, one per grid key."""
        return {"controller": self.controller, "scenario": self.scenario, "seed": self.seed} | dict(
            self.params
        )


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep (see the module docstring); :meth:`cells` expands it."""

    controllers: tuple[str, ...]
    scenarios: tuple[Scenario, ...]
    seeds: tuple[int, ...]
    fixed: tuple[tuple[str, Any], ...] = ()
    grid: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    description: str = ""
    source: str | None = None
    robot: str = "arm"
    _cells: tuple[Cell, ...] = field(default=(), repr=False, compare=False)

    @property
    def grid_keys(self) -> tuple[str, ...]:
        return tuple(k for k, _ in self.grid)

    def cells(self) -> tuple[Cell, ...]:
        """Every run, in order: controller, scenario, grid values (last key fastest), seed."""
        return self._cells

    def to_dict(self) -> dict[str, Any]:
        return {
            "description": self.description,
            "controllers": list(self.controllers),
            "scenarios": [s.name for s in self.scenarios],
            "seeds": list(self.seeds),
            "robot": self.robot,
            "set": dict(self.fixed),
            "grid": {k: list(v) for k, v in self.grid},
            "source": self.source,
        }


def load_spec(path: str | Path, max_cells: int | None = MAX_CELLS) -> SweepSpec:
    """Read and validate a sweep spec file (see :func:`parse_spec`).

    Raises:
        InvalidSweep: Missing or unparsable file, or any invalid content (one line).
    """
    p = Path(path)
    data = read_toml(p, InvalidSweep, "sweep spec")
    try:
        return parse_spec(data, base_dir=p.parent, source=str(p), max_cells=max_cells)
    except InvalidSweep as exc:
        raise InvalidSweep(f"{p}: {exc}") from None


def parse_spec(
    data: Mapping[str, Any],
    base_dir: str | Path | None = None,
    source: str | None = None,
    max_cells: int | None = MAX_CELLS,
) -> SweepSpec:
    """Validate a spec given as a mapping (a parsed TOML file) and expand its cells.

    The grid's axes are validated one value at a time, and the number of cells (their
    product) is checked against ``max_cells`` before any cell is built.

    Args:
        data: The spec's tables and keys.
        base_dir: Folder that relative scenario paths are resolved against.
        source: Where the spec came from (kept in ``summary.json``).
        max_cells: Refuse a spec of more cells (None: no limit).

    Raises:
        InvalidSweep: Any invalid content, or too many cells (one line).
    """
    if not isinstance(data, Mapping):
        raise InvalidSweep("a sweep spec must be a table")
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        raise InvalidSweep(f"unknown key {unknown[0]!r} (valid: {', '.join(TOP_KEYS)})")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise InvalidSweep("description must be a string")
    controllers = _names(data, "controllers")
    bad = [c for c in controllers if c not in PRESETS]
    if bad:
        raise InvalidSweep(f"unknown controller {bad[0]!r} (choose from: {', '.join(PRESETS)})")
    scenarios = tuple(_scenario(s, base_dir) for s in _names(data, "scenarios"))
    names = [s.name for s in scenarios]
    if len(set(names)) != len(names):
        raise InvalidSweep("two scenarios have the same name")
    seeds = _seeds(data.get("seeds", 1))
    robot = data.get("robot", "arm")
    if robot not in ROBOT_KINDS:
        raise InvalidSweep(f"robot must be one of {', '.join(ROBOT_KINDS)} (got {robot!r})")
    fixed = _table(data, "set")
    grid = _table(data, "grid")
    for key in fixed:
        _check_key(key, "set")
        if isinstance(fixed[key], list | Mapping):
            raise InvalidSweep(f"[set] {key} must be one value (lists go in [grid])")
    for key, values in grid.items():
        _check_key(key, "grid")
        if key in fixed:
            raise InvalidSweep(f"{key} is both in [set] and in [grid]")
        if not isinstance(values, list):
            raise InvalidSweep(f"[grid] {key} must be a list of values (got {values!r})")
        if not values:
            raise InvalidSweep(f"[grid] {key} is an empty list: the sweep would have no cell")
        if any(isinstance(v, list | Mapping) for v in values):
            raise InvalidSweep(f"[grid] {key} must hold single values")
        if len({json.dumps(v, sort_keys=True, default=str) for v in values}) != len(values):
            raise InvalidSweep(f"[grid] {key} lists a value twice")
    grid_items = tuple((k, tuple(v)) for k, v in grid.items())
    count = len(controllers) * len(scenarios) * len(seeds)
    count *= math.prod(len(v) for v in grid.values())
    if max_cells is not None and count > max_cells:
        raise InvalidSweep(
            f"the sweep has {count} cells, more than {max_cells}: shrink the grid, or pass "
            "--yes to run them all"
        )
    _check_controllers(controllers, fixed, grid)
    _check_scenario_axes(scenarios, fixed, grid)
    cells = _expand(controllers, scenarios, seeds, fixed, grid_items, robot)
    _check_target_kinds(cells)
    return SweepSpec(
        controllers=controllers,
        scenarios=scenarios,
        seeds=seeds,
        fixed=tuple(fixed.items()),
        grid=grid_items,
        description=description,
        source=source,
        robot=robot,
        _cells=cells,
    )


# --------------------------------------------------------------------------- helpers


def _names(data: Mapping, key: str) -> tuple[str, ...]:
    if key not in data:
        raise InvalidSweep(f"missing key {key!r} (a list of names)")
    value = data[key]
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise InvalidSweep(f"{key} must be a list of names (got {value!r})")
    if not value:
        raise InvalidSweep(f"{key} is an empty list: the sweep would have no cell")
    if len(set(value)) != len(value):
        raise InvalidSweep(f"{key} names {next(v for v in value if value.count(v) > 1)!r} twice")
    return tuple(value)


def _scenario(name: str, base_dir) -> Scenario:
    ref: str | Path = name
    if ("/" in name or name.endswith(".toml")) and base_dir is not None:
        path = Path(name)
        ref = path if path.is_absolute() else Path(base_dir) / path
    try:
        return load_scenario(ref)
    except QpServoError as exc:
        raise InvalidSweep(str(exc)) from None


def _seeds(value) -> tuple[int, ...]:
    def is_int(v) -> bool:
        return isinstance(v, numbers.Integral) and not isinstance(v, bool)

    if is_int(value):
        if value < 1:
            raise InvalidSweep(f"seeds must be >= 1 (a count) or a list (got {value})")
        return tuple(range(int(value)))
    if isinstance(value, list):
        if not value:
            raise InvalidSweep("seeds is an empty list: the sweep would have no cell")
        if not all(is_int(v) and v >= 0 for v in value):
            raise InvalidSweep(f"seeds must be non-negative integers (got {value!r})")
        if len(set(value)) != len(value):
            raise InvalidSweep("seeds lists a seed twice")
        return tuple(int(v) for v in value)
    raise InvalidSweep(f"seeds must be a count or a list of integers (got {value!r})")


def _table(data: Mapping, key: str) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, Mapping):
        raise InvalidSweep(f"[{key}] must be a table")
    return dict(value)


_SCENARIO_KEYS = tuple(
    f for f in Scenario.__dataclass_fields__ if f not in ("name", "seed", "description")
)


def _check_key(key: str, table: str) -> None:
    if key.startswith(LAW_PREFIX):
        if not key[len(LAW_PREFIX) :]:
            raise InvalidSweep(f"[{table}] {key!r} names no law option")
        return
    if key == "seed":
        raise InvalidSweep(f"[{table}] seed: use the top-level 'seeds' key")
    if key not in _SCENARIO_KEYS and key not in CONTROLLER_KEYS:
        valid = ", ".join(_SCENARIO_KEYS + CONTROLLER_KEYS)
        raise InvalidSweep(f"[{table}] unknown key {key!r} (valid: {valid}, law.OPTION)")


def _finite(value) -> bool:
    return not isinstance(value, float) or math.isfinite(value)


def _split(values: Mapping[str, Any]):
    """(scenario overrides, descriptor, gain, law options) of a set of keys."""
    scenario = {k: v for k, v in values.items() if k in _SCENARIO_KEYS}
    law = {k[len(LAW_PREFIX) :]: v for k, v in values.items() if k.startswith(LAW_PREFIX)}
    return scenario, values.get("descriptor"), values.get("gain"), law


def _check_controllers(controllers, fixed: Mapping, grid: Mapping) -> None:
    """Every controller takes every law setting named, and every value of it (the typed
    checks of ``--law-option``: :mod:`qp_servo.laws.settings`), and the gains and
    descriptors listed; the grid's axes are checked one value at a time, not their
    product."""
    _, descriptor, gain, law = _split(fixed)
    axes = {k: v for k, v in grid.items() if k.startswith(LAW_PREFIX) or k in CONTROLLER_KEYS}
    for name in controllers:
        preset = check_preset_name(name)
        for key, values in [(None, [None])] + list(axes.items()):
            for value in values:
                changes = dict(law)
                d, g = descriptor, gain
                if key == "descriptor":
                    d = value
                elif key == "gain":
                    g = value
                elif key is not None:
                    changes[key[len(LAW_PREFIX) :]] = value
                where = f"[grid] {key} = {value!r}" if key else "[set]"
                if d is not None and not isinstance(d, str):
                    raise InvalidSweep(f"{where}: descriptor must be a name (got {d!r})")
                if g is not None and (
                    not isinstance(g, numbers.Real) or isinstance(g, bool) or not _finite(g)
                ):
                    raise InvalidSweep(f"{where}: gain must be a number (got {g!r})")
                try:
                    if d is not None:
                        check_descriptor_name(d)
                    preset.with_changes(g, **changes)
                except QpServoError as exc:
                    raise InvalidSweep(f"{where}, controller {name}: {exc}") from None


def _check_target_kinds(cells) -> None:
    """Every cell's descriptor (its preset's, or the spec's) fits its scenario's target
    kind (the scene's, when a scenario or the grid names one), before any run: a sphere
    scenario cannot run PBVS. Each distinct scene is read once."""
    kinds: dict[str | None, str] = {}
    seen: set[tuple[str, str, str | None]] = set()
    for cell in cells:
        scenario = cell.scenario_obj
        descriptor = (
            cell.controller_spec.descriptor or check_preset_name(cell.controller).descriptor
        )
        key = (descriptor, scenario.target, scenario.scene)
        if key in seen:
            continue
        seen.add(key)
        if scenario.scene is None:
            kind = scenario.target
        else:
            if scenario.scene not in kinds:
                try:
                    kinds[scenario.scene] = load_scene(scenario.scene).target.kind
                except QpServoError as exc:
                    raise InvalidSweep(f"scenario {scenario.name}: {exc}") from None
            kind = kinds[scenario.scene]
        names = target_kind(kind).descriptor_names
        if descriptor not in names:
            where = f"scene {scenario.scene}" if scenario.scene else f"scenario {cell.scenario}"
            raise InvalidSweep(
                f"controller {cell.controller} (descriptor {descriptor}) cannot run "
                f"{where}: its target is a {kind} (descriptors: {', '.join(names)})"
            )


def _check_scenario_axes(scenarios, fixed: Mapping, grid: Mapping) -> None:
    """Each scenario value of the grid, checked once on every scenario (one axis at a
    time: a bad value names its key before the product is built)."""
    overrides, *_ = _split(fixed)
    for base in scenarios:
        try:
            base = base.with_overrides(**overrides)
        except QpServoError as exc:
            raise InvalidSweep(f"[set]: {exc}") from None
        for key, values in grid.items():
            if key not in _SCENARIO_KEYS:
                continue
            for value in values:
                try:
                    base.with_overrides(**{key: value})
                except QpServoError as exc:
                    raise InvalidSweep(f"[grid] {key} = {value!r}: {exc}") from None


def _expand(
    controllers, scenarios, seeds, fixed: Mapping, grid_items, robot: str = "arm"
) -> tuple[Cell, ...]:
    keys = [k for k, _ in grid_items]
    cells = []
    for controller in controllers:
        for base in scenarios:
            for values in itertools.product(*(v for _, v in grid_items)):
                params = tuple(zip(keys, values, strict=True))
                overrides, descriptor, gain, law = _split(dict(fixed) | dict(params))
                try:
                    scenario = base.with_overrides(**overrides)
                except QpServoError as exc:
                    raise InvalidSweep(str(exc)) from None
                cspec = ControllerSpec(
                    controller,
                    descriptor,
                    None if gain is None else float(gain),
                    tuple(sorted(law.items())),
                )
                for seed in seeds:
                    cells.append(
                        Cell(
                            controller,
                            base.name,
                            seed,
                            params,
                            cspec,
                            scenario.with_overrides(seed=seed),
                            len(cells),
                            robot,
                        )
                    )
    return tuple(cells)
