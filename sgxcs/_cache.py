"""Keep numba's on-disk cache of the compiled XCS honest.

numba keys a cached routine on its *own* source file only: a routine of ``xcs.py`` compiled
with an older ``ga.py`` (``run_ga`` inlined) is reused after ``ga.py`` changed, silently running
the old GA. Before anything compiled is loaded, the cache of this package is dropped whenever
any of its compiled modules differs from the sources it was written for.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from pathlib import Path

#: The modules with compiled routines (any of them may be inlined into another).
COMPILED = (
    "population.py", "ga.py", "update.py", "cycle.py", "guided.py", "xcs.py", "random.py",
)
STAMP = "sgxcs-compiled-sources.sha256"


def sources_digest(here: Path) -> str:
    h = hashlib.sha256()
    for name in COMPILED:
        h.update((here / name).read_bytes())
    return h.hexdigest()


def drop_stale_cache() -> None:
    """Remove ``__pycache__/*.nbi|*.nbc`` of this package when the compiled sources changed
    since they were cached (a read-only install keeps its cache: nothing can be written)."""
    here = Path(__file__).resolve().parent
    cache = here / "__pycache__"
    try:
        digest = sources_digest(here)
    except OSError:
        return
    stamp = cache / STAMP
    with contextlib.suppress(OSError):
        if stamp.read_text() == digest:
            return
    for p in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]:
        with contextlib.suppress(OSError):
            p.unlink()
    with contextlib.suppress(OSError):
        cache.mkdir(exist_ok=True)
        tmp = cache / f".{STAMP}.{os.getpid()}.tmp"
        tmp.write_text(digest)
        os.replace(tmp, stamp)
