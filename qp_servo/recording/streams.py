"""What the recording package knows about each stream: its sinks and recorders.

Shared by :mod:`.sinks` (which opens and closes the streams) and :mod:`.recorder`
(which records to them): the prefixes recorded to each stream, whether it feeds a
viewer, which file to check on close, and the recorders not closed yet.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import rerun as rr

if TYPE_CHECKING:
    from .recorder import Recorder


@dataclass
class _StreamState:
    """What this module knows about a stream it opened or recorded to."""

    rrd: Path | None = None
    live: bool = True  # False for a stream that only writes a file (no viewer).
    prefixes: list[str] = field(default_factory=list)
    # (camera_xyz, target_xyz) at the first recorded step: what the 3-D views frame.
    frame: tuple | None = None
    # The controlled joints of the recorded robot (the joint plots of the layout).
    joint_names: tuple[str, ...] = ()


# Keyed by the stream itself (weakly): which prefixes record to it, so that each new
# Recorder re-sends a blueprint with all of them, and which file to check on close.
STREAMS: weakref.WeakKeyDictionary[rr.RecordingStream, _StreamState] = weakref.WeakKeyDictionary()


# Recorders not closed yet: close_stream closes those of its stream, and the rest are
# closed at exit (before Rerun's own exit handler flushes the streams).
OPEN_RECORDERS: weakref.WeakSet[Recorder] = weakref.WeakSet()


def stream_state(stream: rr.RecordingStream) -> _StreamState:
    state = STREAMS.get(stream)
    if state is None:
        state = STREAMS[stream] = _StreamState()
    return state
