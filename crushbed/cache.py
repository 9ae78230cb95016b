"""Where numba keeps crushbed's compiled kernels: a user cache folder, not the package.

    folder()              the folder used: $NUMBA_CACHE_DIR when you set it, else a folder
                          named by the kernel sources' contents under $CRUSHBED_CACHE_DIR/numba
                          or the platform's cache folder (~/.cache/crushbed/numba on Linux,
                          ~/Library/Caches/crushbed/numba on macOS,
                          %LOCALAPPDATA%/crushbed/cache/numba on Windows)
    compiled_before()     whether this installation's kernels were compiled there already,
                          so a run can say before it compiles that it will

numba writes its cache beside a function's source file (__pycache__) unless NUMBA_CACHE_DIR is
set; inside site-packages those files belong to no package and outlive `pip uninstall`
(issue 22). Setting NUMBA_CACHE_DIR also moves the caches of other numba code in the same
process there, which is harmless: entries are keyed by each source file's full path.

The folder is named by a hash of every file that holds compiled code (KERNEL_SOURCES), so an
edit to any of them compiles anew: numba's own index checks only the file of the function it
compiled, not the files whose functions it inlined (issue 24: no more "touch kernel.py").
Folders of sources no longer in use can be deleted at will.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

__all__ = ["KERNEL_SOURCES", "compiled_before", "folder", "mark_compiled", "use_user_cache"]

_ROOT = Path(__file__).parent
#: The files whose functions numba compiles, inlines into each other, or whose constants it
#: freezes into them (roller_kernel's column indices, the records' fields, the contact laws'
#: kernel functions): every file of the ball kernel but engine.py and kernel_choice.py, whose
#: edits compile nothing.
KERNEL_SOURCES = ("engines/ball/*.py", "physics/contact_laws.py", "physics/*_law.py",
                  "engines/lammps/motion.py", "engines/lammps/bodies.py", "scenes/dense.py")
_NOT_COMPILED = ("engines/ball/engine.py", "engines/ball/kernel_choice.py")
#: Set to the folder use_user_cache chose, so that NUMBA_CACHE_DIR set by crushbed (and passed
#: on to child processes) is told from one a user set.
_OURS = "CRUSHBED_NUMBA_CACHE"


def _platform_cache() -> Path:
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local"
        return Path(base) / "crushbed" / "cache"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "crushbed"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "crushbed"


def _sources() -> list[Path]:
    return sorted(p for pattern in KERNEL_SOURCES for p in _ROOT.glob(pattern)
                  if p.relative_to(_ROOT).as_posix() not in _NOT_COMPILED)


def sources_digest() -> str:
    """A hash of the kernel sources' contents (KERNEL_SOURCES)."""
    h = hashlib.sha256()
    for p in _sources():
        h.update(p.relative_to(_ROOT).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def folder() -> Path:
    """The folder numba's cache of crushbed's kernels lives in."""
    given = os.environ.get("NUMBA_CACHE_DIR")
    if given and given != os.environ.get(_OURS):
        return Path(given)
    base = (Path(os.environ["CRUSHBED_CACHE_DIR"]) if os.environ.get("CRUSHBED_CACHE_DIR")
            else _platform_cache())
    return base / "numba" / sources_digest()


def use_user_cache() -> None:
    """Point numba's cache at `folder()` (called when crushbed is imported, before numba is).
    If numba was imported first, its configuration is updated in place."""
    given = os.environ.get("NUMBA_CACHE_DIR")
    if given and given != os.environ.get(_OURS):
        return  # the user's choice: numba reads it as it is
    path = str(folder())
    os.environ["NUMBA_CACHE_DIR"] = os.environ[_OURS] = path
    config = sys.modules.get("numba.core.config")
    if config is not None:
        config.CACHE_DIR = path


def _stamp(variant: str) -> Path:
    """A marker for this installation's kernel sources and one engine (`variant`): the
    sources' paths and modification times, which are also what numba's cache index checks."""
    import numba

    key = "\n".join([variant, numba.__version__, sys.version]
                    + [f"{p}:{p.stat().st_mtime_ns}" for p in _sources()])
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
