"""Merging per-process recordings into one.

Parallel runs write one temporary ``.rrd`` each (``open_stream(rrd=tmp)`` in the
worker) and :func:`merge_recordings` joins them into one recording.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import LazyChunkStream, RrdReader

from .blueprints import _layout
from .sinks import RecordingError, close_stream, open_stream

_IMAGE_SUFFIX = "/world/camera/image"


def merge_recordings(
    parts: Sequence[str | os.PathLike],
    out: str | os.PathLike | rr.RecordingStream,
    application_id: str,
    blueprint: rrb.Blueprint | None = None,
) -> list[str]:
    """Merge several ``.rrd`` files (e.g. one per worker process) into one recording.

    The recording data of every part (its first recording store) is re-sent to one
    stream, with the parts' own blueprints and recording properties left out, then
    ``blueprint`` is sent (by default the layout of :func:`blueprint` for the prefixes
    found in the parts). The parts should use distinct prefixes. Uses
    ``rerun.chunk.RrdReader`` and ``RecordingStream.send_chunks``.

    Args:
        parts: The part files.
        out: Output ``.rrd`` path (written and closed here), or an open stream (e.g.
            from :func:`open_stream`, left open: close it with :func:`close_stream`).
        application_id: Application id of the merged recording (for a path ``out``).
        blueprint: The layout to send with the merged recording.

    Returns:
        The run prefixes found in the parts, in order.

    Raises:
        RecordingError: A missing/unreadable part or an unwritable output.
    """
    readers = []
    for part in parts:
        try:
            reader = RrdReader(part)
            if not reader.recordings():
                raise ValueError("no recording in the file")
        except (OSError, ValueError, RuntimeError) as exc:
            raise RecordingError(f"cannot read recording part {part}: {exc}") from None
        readers.append(reader)
    if isinstance(out, rr.RecordingStream):
        stream, own = out, False
    else:
        stream, own = open_stream(application_id, rrd=out), True
    assert stream is not None
    prefixes = list(dict.fromkeys(p for reader in readers for p in _recorded_prefixes(reader)))
    stream.send_blueprint(blueprint if blueprint is not None else _layout(prefixes))
    streams = [reader.stream().drop(content="/__properties/**") for reader in readers]
    if streams:
        stream.send_chunks(LazyChunkStream.merge(*streams) if len(streams) > 1 else streams[0])
    if own:
        close_stream(stream)
    return prefixes


def _recorded_prefixes(reader: RrdReader) -> list[str]:
    """Prefixes of the runs in a recording, from its manifest (their camera image paths)."""
    try:
        lines = reader.store().summary().splitlines()
    except (OSError, ValueError, RuntimeError):
        return []
    prefixes = []
    for line in lines:
        path = line.split()[0] if line.strip() else ""
        if path.endswith(_IMAGE_SUFFIX):
            prefixes.append(path[: -len(_IMAGE_SUFFIX)].lstrip("/").replace("\\", ""))
    return list(dict.fromkeys(prefixes))
