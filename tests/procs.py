"""The processes of this machine as the tests look at them (Linux /proc): one reader of
``/proc/PID/stat``, shared by the tests that check which processes a command leaves behind."""

from __future__ import annotations

import os
from pathlib import Path


def process_stats() -> dict[int, list[str]]:
    """pid -> the fields of ``/proc/PID/stat`` after the command name (state first, then the
    parent's pid, ...), for every process readable now."""
    out = {}
    for entry in os.scandir("/proc"):
        if entry.name.isdigit():
            try:
                stat = Path(f"/proc/{entry.name}/stat").read_text()
            except OSError:
                continue
            out[int(entry.name)] = stat[stat.rfind(")") + 2 :].split()
    return out


def children() -> set[int]:
    """The live child processes of this one, less multiprocessing's resource tracker."""
    me = os.getpid()
    return {pid for pid, fields in process_stats().items()
            if int(fields[1]) == me and fields[0] != "Z" and not _tracker(pid)}  # fmt: skip


def _tracker(pid: int) -> bool:
    """multiprocessing's resource tracker, which its first spawned process starts for good."""
    try:
        return b"resource_tracker" in Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False
