"""Where numba keeps crushbed's compiled kernels: a user cache folder, not the package.

    folder()              the folder used: $NUMBA_CACHE_DIR when set, else
                          $CRUSHBED_CACHE_DIR/numba, else the platform's cache folder
                          (~/.cache/crushbed/numba on Linux, ~/Library/Caches/crushbed/numba
                          on macOS, %LOCALAPPDATA%/crushbed/cache/numba on Windows)
    compiled_before()     whether this installation's kernels were compiled there already,
                          so a run can say before it compiles that it will

numba writes its cache beside a function's source file (__pycache__) unless NUMBA_CACHE_DIR is
set; inside site-packages those files belong to no package and outlive `pip uninstall`
(issue 22). Setting NUMBA_CACHE_DIR also moves the caches of other numba code in the same
process there, which is harmless: entries are keyed by each source file's full path.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

__all__ = ["compiled_before", "folder", "mark_compiled", "use_user_cache"]


def _platform_cache() -> Path:
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local"
        return Path(base) / "crushbed" / "cache"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "crushbed"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "crushbed"


def folder() -> Path:
    """The folder numba's cache of crushbed's kernels lives in."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    if os.environ.get("CRUSHBED_CACHE_DIR"):
        return Path(os.environ["CRUSHBED_CACHE_DIR"]) / "numba"
    return _platform_cache() / "numba"


def use_user_cache() -> None:
    """Point numba's cache at `folder()` (called when crushbed is imported, before numba is).
    If numba was imported first, its configuration is updated in place."""
    path = str(folder())
    os.environ["NUMBA_CACHE_DIR"] = path
    config = sys.modules.get("numba.core.config")
    if config is not None:
        config.CACHE_DIR = path


def _stamp(variant: str) -> Path:
    """A marker for this installation's kernel sources and one engine (`variant`): the
    sources' paths and modification times, which are also what numba's cache index checks."""
    import numba

    root = Path(__file__).parent
    sources = sorted([*(root / "engines" / "ball").glob("*.py"), root / "engines" / "lammps.py",
                      root / "build" / "dense.py"])
    key = "\n".join([variant, numba.__version__, sys.version]
                    + [f"{p}:{p.stat().st_mtime_ns}" for p in sources])
    return folder() / "crushbed-compiled" / hashlib.sha256(key.encode()).hexdigest()[:20]


def compiled_before(variant: str) -> bool:
    """Whether `mark_compiled(variant)` ran for these kernel sources (so loading them will be
    quick)."""
    try:
        return _stamp(variant).exists()
    except OSError:
        return False


def mark_compiled(variant: str) -> None:
    """Note that the kernels of these sources for `variant` are in the cache (after a
    warm-up)."""
    try:
        stamp = _stamp(variant)
        stamp.parent.mkdir(parents=True, exist_ok=True)
        stamp.touch()
    except OSError:  # a read-only cache folder: the next run announces compiling again
        pass
