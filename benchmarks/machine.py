"""What a benchmark ran on: the machine and the code state, shared by the benchmark scripts.

The scripts are run as ``python benchmarks/NAME.py``, which puts ``benchmarks/`` on
``sys.path``, so they import this as ``from machine import ...``.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import subprocess
import sys
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path

#: The repository root (this file is ``benchmarks/machine.py``).
ROOT = Path(__file__).resolve().parents[1]


def cpu_model() -> str:
    """The CPU model name from ``/proc/cpuinfo``, else :func:`platform.processor`."""
    with contextlib.suppress(OSError):
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def package_versions(names: Iterable[str]) -> dict[str, str | None]:
    """The installed version of each distribution, ``None`` if it is not installed."""
    versions = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def code_state() -> dict:
    """The git commit measured and the files of ``qp_servo/`` and ``scenes/`` modified since."""

    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(
                ["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=10
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout if out.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--", "qp_servo", "scenes")
    return {
        "commit": None if commit is None else commit.strip(),
        "modified": None if status is None else [line[3:] for line in status.splitlines()],
    }


def machine_info(**extra) -> dict:
    """CPU, logical CPUs, OS, Python and load average, then the script's ``extra`` fields."""
    return {
        "cpu": cpu_model(),
        "logical_cpus": os.cpu_count(),
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        **extra,
    }


def write_json(path: str | os.PathLike, report: dict) -> None:
    """Write a benchmark's report as indented JSON (the scripts' ``--json``)."""
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(report, fh, indent=2)
        fh.write("\n")
