"""Run folders: one run per folder, never overwritten without being asked (issue 22).

    new_folder(root, name)      root/<name>-<n> with the first n that is free, made at once (two
                                runs started together get two folders)
    holds_run(folder)           whether a folder holds a run's outputs
    clear(folder)               remove a run's outputs from it (`crushbed run --overwrite`)
    own_checkpoint(folder, ck)  whether checkpoint `ck` is one of that folder's own
    set_aside(folder, cycle, rows)  before a run continues in its own folder from its
                                checkpoint of `cycle`: move what lies past that checkpoint into
                                folder/before_restart_<n>/, where its checkpoints stay usable
    lock(folder)                one run at a time in a folder
    status(folder)              run.json's status, "running" read as interrupted when the
                                run's process is gone
    outputs(folder)             the output files a run left there, for run.json
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
from pathlib import Path

from crushbed.errors import SceneError

#: The files a run writes into its folder (the figures, psd and discharge only where they
#: apply), and its folders.
FILES = ("run.json", "history.csv", "events.csv", "discharge.csv", "bed_final.csv", "psd.csv",
         "force_curve.png", "energy.png", "bed_final.png", "cell_final.png", "psd.png")
FOLDERS = ("checkpoints", "vtk")
ASIDE = "before_restart_"


def new_folder(root: Path, name: str) -> Path:
    """`root`/`name`-n for the first n >= 1 that no folder has, made now (a name's characters
    other than letters, digits, '_', '.' and '-' made '_', so it stays one folder in root)."""
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", name).lstrip(".") or "scene"
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    pattern = re.compile(re.escape(name) + r"-(\d+)")
    taken = [int(m.group(1)) for p in root.iterdir() if (m := pattern.fullmatch(p.name))]
    n = max(taken, default=0) + 1
    while True:
        folder = root / f"{name}-{n}"
        try:
            folder.mkdir()
            return folder
        except FileExistsError:  # another run took it in the meantime
            n += 1


def holds_run(folder: Path) -> bool:
    """Whether `folder` holds a run (its run.json or history.csv)."""
    folder = Path(folder)
    return (folder / "run.json").exists() or (folder / "history.csv").exists()


def clear(folder: Path) -> None:
    """Remove a run's outputs (FILES, FOLDERS and what earlier restarts set aside) from
    `folder`; any other file there is kept. A folder a live run holds (its lock) is refused
    before anything is removed."""
    folder = Path(folder)
    _refuse_if_busy(folder)
    for name in FILES:
        (folder / name).unlink(missing_ok=True)
    for p in [*(folder / n for n in FOLDERS), *folder.glob(ASIDE + "*")]:
        if p.is_dir():
            shutil.rmtree(p)


def _busy(folder: Path) -> SceneError | None:
    """The error for a folder whose lock a live process other than this one holds."""
    pid = lock_owner(folder)
    if pid is not None and pid != os.getpid() and alive(pid):
        return SceneError(f"output folder {folder} is in use by another run (process {pid}); "
                          "wait for it to finish, or choose another --out")
    return None


def _refuse_if_busy(folder: Path) -> None:
    err = _busy(folder)
    if err is not None:
        raise err


def own_checkpoint(folder: Path, checkpoint: Path) -> bool:
    """Whether `checkpoint` (a path with or without its suffix) is in `folder`/checkpoints."""
    return Path(checkpoint).resolve().parent == (Path(folder) / "checkpoints").resolve()


def _data_rows(history: Path) -> int:
    """The data rows of a history.csv (its lines but the '#' notes and the header)."""
    with open(history, "rb") as f:
        lines = [ln for ln in f if ln.strip() and not ln.startswith(b"#")]
    return max(len(lines) - 1, 0)


def set_aside(folder: Path, cycle: int, rows: int) -> Path | None:
    """Ready `folder` for its run to continue from its own checkpoint of `cycle`, whose history
    has `rows` rows. When the folder holds more than that (later checkpoints, or history rows
    past it), its outputs and later checkpoints are moved into `folder`/before_restart_<n>/
    (a checkpoint there reads the history beside it, so it can still be restarted) and that
    folder is returned; else nothing moves and None is returned."""
    folder = Path(folder)
    _refuse_if_busy(folder)
    later = [p for p in (folder / "checkpoints").glob("cycle_*")
             if (m := re.match(r"cycle_(\d+)", p.name)) and int(m.group(1)) > cycle]
    history = folder / "history.csv"
    if not later and not (history.exists() and _data_rows(history) > rows):
        return None
    n = 1
    while (folder / f"{ASIDE}{n}").exists():
        n += 1
    aside = folder / f"{ASIDE}{n}"
    (aside / "checkpoints").mkdir(parents=True)
    for name in FILES:
        if (folder / name).exists():
            # copies of what the restart rewrites from its checkpoint; moved, so that a later
            # look at the folder cannot take the old file for the new run's
            os.replace(folder / name, aside / name)
    for p in later:
        os.replace(p, aside / "checkpoints" / p.name)
    return aside


def status(folder: Path) -> str:
    """What run.json says of the run in `folder`, read as a user should: a run it calls
    "running" whose process is gone (the lock names it, or there is no lock: killed, the
    machine stopped) was interrupted; "" where there is no readable run.json."""
    import json

    try:
        said = str(json.loads((Path(folder) / "run.json").read_text()).get("status", ""))
    except (OSError, ValueError, AttributeError):
        return ""
    if said == "running":
        pid = lock_owner(folder)
        if pid is None or not alive(pid):
            return ("interrupted: its process ended without a word (killed, or the machine "
                    "stopped); its last checkpoint is where it can go on")
    return said


def outputs(folder: Path) -> list[str]:
    """The outputs (FILES and FOLDERS, with a trailing /) present in `folder`."""
    folder = Path(folder)
    return ([n for n in FILES if (folder / n).exists()]
            + [n + "/" for n in FOLDERS if (folder / n).is_dir()])


@contextlib.contextmanager
def lock(folder: Path | None):
    """One run at a time in an output folder: `folder`/.lock holds the running process's id. A
    lock left by a process that no longer exists is taken over."""
    if folder is None:
        yield
        return
    path = folder / ".lock"
    folder.mkdir(parents=True, exist_ok=True)
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            break
        except FileExistsError:
            busy = _busy(folder)
            if busy is not None:
                raise busy from None
            path.unlink(missing_ok=True)  # stale: its process is gone
    else:
        raise SceneError(f"output folder {folder}: cannot take its lock {path}")
    try:
        os.write(fd, str(os.getpid()).encode())
        os.close(fd)
        yield
    finally:
        path.unlink(missing_ok=True)


def lock_owner(folder: Path) -> int | None:
    """The process id in `folder`/.lock, or None."""
    try:
        return int((Path(folder) / ".lock").read_text().strip() or "x")
    except (OSError, ValueError):
        return None


def alive(pid: int) -> bool:
    """Whether process `pid` exists."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
