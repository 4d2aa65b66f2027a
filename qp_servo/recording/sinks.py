"""Where recordings go: opening, checking and closing streams and their sinks.

Sinks: :func:`open_stream` (file, spawned viewer, gRPC URL; validated before the run,
see :func:`validate_sinks`, :func:`check_rrd_path`, :func:`check_connect_url`),
:func:`close_stream`; :class:`RecordingError` for a sink that cannot be used.
"""

from __future__ import annotations

import os
import shutil
import socket
import sys
from collections.abc import Callable
from pathlib import Path
from urllib.parse import urlsplit

import rerun as rr
from rerun.chunk import RrdReader

from ..exceptions import QpServoError
from .streams import OPEN_RECORDERS, STREAMS, stream_state

#: Port of a viewer started by ``spawn``.
SPAWN_PORT = 9876

_CONNECT_SCHEMES = {"rerun": 443, "rerun+https": 443, "rerun+http": 80}
_CONNECT_TIMEOUT_S = 1.0
_FLUSH_TIMEOUT_S = 60.0


class RecordingError(QpServoError):
    """A recording sink that cannot be used (unwritable file, unreachable viewer...)."""


def check_rrd_path(rrd: str | os.PathLike, access: Callable[[Path, int], bool] = os.access) -> Path:
    """Check that a recording file can be written (without leaving a file behind).

    ``access`` is the permission check of the directory (``os.access``; a test passes
    one that refuses, as root passes every check).

    Raises:
        RecordingError: The path is a directory, its directory is missing or not
            writable, or the file cannot be opened for writing.
    """
    path = Path(rrd).expanduser()
    if path.is_dir():
        raise RecordingError(f"cannot write recording {path}: it is a directory")
    parent = path.parent
    if not parent.exists():
        raise RecordingError(f"cannot write recording {path}: directory {parent} does not exist")
    if not parent.is_dir():
        raise RecordingError(f"cannot write recording {path}: {parent} is not a directory")
    if not access(parent, os.W_OK | os.X_OK):
        raise RecordingError(f"cannot write recording {path}: directory {parent} is not writable")
    existed = path.exists()
    try:
        with path.open("ab"):
            pass
    except OSError as exc:
        raise RecordingError(f"cannot write recording {path}: {exc.strerror or exc}") from None
    if not existed:
        path.unlink(missing_ok=True)
    return path


def check_connect_url(url: str, timeout_s: float = _CONNECT_TIMEOUT_S) -> tuple[str, int]:
    """Check that a viewer/server URL (``rerun+http://HOST:PORT/proxy``) accepts TCP.

    Rerun connects lazily (a wrong URL only shows as warnings later), so this opens
    and closes a TCP connection to ``HOST:PORT`` with a short timeout. A URL without a
    port uses its scheme's standard port (443 for ``rerun://``/``rerun+https://``, 80 for
    ``rerun+http://``).

    Returns:
        ``(host, port)``.

    Raises:
        RecordingError: Malformed URL or nothing listening there.
    """
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError as exc:
        raise RecordingError(f"invalid viewer URL {url!r}: {exc}") from None
    if parts.scheme not in _CONNECT_SCHEMES or not parts.hostname:
        raise RecordingError(
            f"invalid viewer URL {url!r} (expected rerun+http://HOST:PORT/proxy, "
            "rerun+https://... or rerun://...)"
        )
    host = parts.hostname
    port = port if port is not None else _CONNECT_SCHEMES[parts.scheme]
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as exc:
        reason = exc.strerror or str(exc) or type(exc).__name__
        raise RecordingError(
            f"cannot reach a Rerun viewer at {url} ({host}:{port}: {reason})"
        ) from None
    return host, port


def port_open(host: str, port: int, timeout_s: float = 0.3) -> bool:
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return True
    except OSError:
        return False


def _rerun_executable() -> str | None:
    beside = Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun")
    return str(beside) if beside.is_file() else shutil.which("rerun")


def validate_sinks(
    *, rrd: str | os.PathLike | None = None, spawn: bool = False, connect: str | None = None
) -> None:
    """Check the sinks of :func:`open_stream` without opening anything.

    For a spawned viewer, checks that the ``rerun`` executable exists and, unless a
    viewer already listens on :data:`SPAWN_PORT`, that there is a display (Linux).

    Raises:
        RecordingError: For the first unusable sink.
    """
    if rrd is not None:
        check_rrd_path(rrd)
    if connect is not None:
        check_connect_url(connect)
    if spawn and not port_open("127.0.0.1", SPAWN_PORT):
        if _rerun_executable() is None:
            raise RecordingError("cannot spawn a Rerun viewer: no `rerun` executable found")
        if sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        ):
            raise RecordingError(
                "cannot spawn a Rerun viewer: no display (DISPLAY/WAYLAND_DISPLAY unset); "
                "record to a file with --rrd or --connect to a running viewer"
            )


def open_stream(
    application_id: str,
    *,
    rrd: str | os.PathLike | None = None,
    spawn: bool = False,
    connect: str | None = None,
    recording_id: str | None = None,
) -> rr.RecordingStream | None:
    """A recording stream writing to the given sinks, or None when there is none.

    Every sink is checked first (:func:`validate_sinks`), so a bad one fails before
    any run. Several sinks may be combined (e.g. a file and a viewer).

    Args:
        application_id: Rerun application id (the viewer groups blueprints by it).
        rrd: Write an ``.rrd`` file here.
        spawn: Start a local viewer (port :data:`SPAWN_PORT`) and stream to it.
        connect: Stream to a viewer or server at this URL
            (``rerun+http://HOST:PORT/proxy``).
        recording_id: Optional recording id (default: a fresh one).

    Raises:
        RecordingError: An unwritable file, an unreachable URL, a viewer that cannot
            be spawned.
    """
    if rrd is None and not spawn and connect is None:
        return None
    validate_sinks(rrd=rrd, spawn=spawn, connect=connect)
    stream = rr.RecordingStream(application_id, recording_id=recording_id)
    sinks: list = []
    state = stream_state(stream)
    if rrd is not None:
        state.rrd = Path(rrd).expanduser()
        sinks.append(rr.FileSink(str(state.rrd)))
    if spawn:
        url = f"rerun+http://127.0.0.1:{SPAWN_PORT}/proxy"
        if not port_open("127.0.0.1", SPAWN_PORT):
            try:
                rr.spawn(
                    port=SPAWN_PORT,
                    connect=False,
                    executable_path=_rerun_executable(),
                    recording=stream,
                )
            except Exception as exc:  # The bindings raise plain RuntimeErrors.
                raise RecordingError(f"cannot spawn a Rerun viewer: {exc}") from None
            if not port_open("127.0.0.1", SPAWN_PORT, timeout_s=1.0):
                raise RecordingError(
                    f"cannot spawn a Rerun viewer: nothing listens on port {SPAWN_PORT}"
                )
        if url != connect:
            sinks.append(rr.GrpcSink(url))
    if connect is not None:
        sinks.append(rr.GrpcSink(connect))
    state.live = spawn or connect is not None
    try:
        stream.set_sinks(*sinks)
    except (RuntimeError, ValueError) as exc:
        raise RecordingError(f"cannot open the recording sinks: {exc}") from None
    return stream


def close_stream(stream: rr.RecordingStream | None) -> None:
    """Flush and close a stream from :func:`open_stream`; None is a no-op.

    First closes the stream's recorders that are still open (:meth:`Recorder.close`:
    their last rows and images). For a file sink, waits until the file is complete
    (footer written) and checks that it reads back.

    Raises:
        RecordingError: A recorder failed, or the file is missing or incomplete after
            closing (the stream is closed in any case).
    """
    if stream is None:
        return
    failure: RecordingError | None = None
    for recorder in [r for r in list(OPEN_RECORDERS) if r.stream is stream]:
        try:
            recorder.close()  # Reads the stream's state (its layouts): popped after.
        except RecordingError as exc:
            failure = failure or exc
    state = STREAMS.pop(stream, None)
    stream.flush(timeout_sec=_FLUSH_TIMEOUT_S)
    stream.disconnect()  # Closes the sinks; the file sink writes its footer.
    if failure is not None:
        raise failure
    if state is not None and state.rrd is not None:
        try:
            reader = RrdReader(state.rrd)
            if not reader.recordings():
                raise ValueError("no recording in the file")
            reader.store()  # Needs the footer/manifest: fails on a truncated file.
        except (OSError, ValueError, RuntimeError) as exc:
            raise RecordingError(f"recording {state.rrd} is incomplete: {exc}") from None
