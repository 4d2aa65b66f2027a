"""Where the MJCF scene files live, and loading them with clear errors.

The scene files sit in the top-level ``scenes/`` folder of the source tree; a wheel
carries them as ``qp_servo/scenes`` (see ``pyproject.toml``). Both layouts are
searched, so regular and editable installs find them.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import mujoco

from ..exceptions import SceneError

_PACKAGE_DIR = Path(__file__).resolve().parents[1]  # qp_servo/


def scenes_dir() -> Path:
    """The folder that holds ``puma560.xml``, ``sphere_tracking.xml`` and ``scenarios/``.

    Raises:
        SceneError: If neither the installed nor the source-tree folder exists.
    """
    for candidate in (_PACKAGE_DIR / "scenes", _PACKAGE_DIR.parent / "scenes"):
        if (candidate / "sphere_tracking.xml").is_file():
            return candidate
    raise SceneError("scene folder not found: the qp_servo installation is incomplete")


def is_path(name: str | Path) -> bool:
    """Whether a scene argument is a file path rather than a built-in scene's name: it
    has a directory separator or ends in ``.xml`` (or is a :class:`~pathlib.Path`)."""
    text = str(name)
    return isinstance(name, Path) or "/" in text or "\\" in text or text.endswith(".xml")


def scene_path(name: str | Path = "sphere_tracking") -> Path:
    """The MJCF file of a scene: a path (:func:`is_path`) as given, resolved against the
    working directory; else the built-in scene ``name`` (``sphere_tracking``,
    ``puma560``)."""
    if is_path(name):
        return Path(name).expanduser().resolve()
    return scenes_dir() / f"{name}.xml"


def available_scenes() -> list[str]:
    """Names of the scene files shipped with qp_servo (not the ``*_world.xml``
    fragments that scenes include)."""
    return sorted(p.stem for p in scenes_dir().glob("*.xml") if not p.stem.endswith("_world"))


def load_model(name: str = "sphere_tracking") -> mujoco.MjModel:
    """Load a scene as a MuJoCo model.

    Args:
        name: A shipped scene name or a path to an MJCF file.

    Raises:
        SceneError: If the file is missing, MuJoCo cannot parse it, or its path or a
            name in it (or in a file it includes) is not UTF-8 text. (The scene contract, a
            camera, a target and joints, is checked by :func:`qp_servo.scene.load_scene`.)
    """
    path = scene_path(name)
    if not path.is_file():
        raise SceneError(f"scene file not found: {path}")
    try:
        str(path).encode("utf-8")
    except UnicodeEncodeError:  # A name's bytes undecodable here: MuJoCo takes UTF-8.
        shown = os.fsencode(path).decode("utf-8", "backslashreplace")
        raise SceneError(
            f"scene path {shown} is not UTF-8 text (MuJoCo opens UTF-8 paths only): rename the file"
        ) from None
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:  # MuJoCo reports parse errors as ValueError.
        # Its message spans lines (the error, then the element, file and line): all of
        # it, on one line.
        message = " ".join(str(exc).split()) or "parse error"
        raise SceneError(f"cannot load scene {path}: {_unopened_file(message, path)}") from None
    check_names(model, path)
    return model


def check_names(model: mujoco.MjModel, path: Path) -> None:
    """Refuse a model with a name that is not UTF-8 text.

    MuJoCo keeps a name's bytes as they are in the file (a Latin-1 ``é``, say), and its
    Python bindings cannot decode them: the first ``model.body(i).name`` (a recording,
    a joint lookup) would fail deep in a run.

    Raises:
        SceneError: Naming the first such name (its bytes escaped) and the file.
    """
    for name in bytes(model.names).split(b"\0"):
        try:
            name.decode("utf-8")
        except UnicodeDecodeError:
            shown = name.decode("utf-8", "backslashreplace")
            raise SceneError(
                f"scene {path}: the name '{shown}' is not UTF-8 text (MuJoCo's names must "
                "be): save the file, and the files it includes, as UTF-8"
            ) from None


def _unopened_file(message: str, path: Path) -> str:
    """MuJoCo's one-line parse error, explained when it is a file the scene names
    (``<include file>``, a texture, a mesh) that is not where MuJoCo looked: relative
    to the scene's folder, as the shipped scenes name their neighbours."""
    found = re.search(r"Error opening file '([^']*)'(.*)", message)
    if found is None:
        return message
    missing, where = found.group(1), found.group(2).strip()
    try:
        shipped = f" (the shipped scenes' are in {scenes_dir()})"
    except SceneError:
        shipped = ""
    return (
        f"MuJoCo cannot open {missing!r}{f' ({where})' if where else ''}: a scene names its "
        f"files (includes, textures, meshes) by paths relative to its own folder, and "
        f"{path.parent / missing} does not exist; copy the files it names along with the "
        f"scene{shipped} or write their paths absolute"
    )
