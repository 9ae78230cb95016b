"""Checkpoints: the full state of a run as plain data, `path`.npz (arrays) + `path`.json (the
rest). Loading never executes code (allow_pickle=False)."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from crushbed.sim.history import read_rows, row_lines
from crushbed.sim.state import Records

#: 2: the history rows are not in the checkpoint but in a CSV beside it (the run's
#: history.csv, or `name`.history.csv), so a checkpoint's size does not grow with the run.
FORMAT = 2


@dataclass
class Checkpoint:
    """What a checkpoint holds.

    Attributes:
        engine: name of the engine that wrote it.
        engine_state: that engine's get_state() arrays.
        cycle, time: where the run was.
        records: the bed's bookkeeping (strengths, generations, ids, counters, events).
        rng: the strength stream's bit-generator state.
        rows: the history rows so far.
        history: the CSV log that holds `rows` as its first rows (the run's history.csv), or
            None: the checkpoint writes them beside itself.
        scene: the scene summary of the run that wrote it (for reading, not for restoring).
    """

    engine: str
    engine_state: dict[str, np.ndarray]
    cycle: int
    time: float
    records: Records
    rng: dict
    rows: list[dict]
    scene: dict
    history: Path | None = None


def save(path: str | Path, ck: Checkpoint) -> Path:
    """Write `ck` as `path`.npz + `path`.json; returns `path`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = ck.records
    arrays = {f"engine/{k}": v for k, v in ck.engine_state.items()}
    arrays.update({"sim/strength": rec.strength, "sim/generation": rec.generation,
                   "sim/disc_id": rec.disc_id})
    # each file is written whole under a temporary name, synced, then renamed; the JSON last,
    # so a checkpoint whose JSON exists is complete (load needs both)
    path.with_suffix(".json").unlink(missing_ok=True)
    with atomic(path.with_suffix(".npz")) as f:
        np.savez(f, **arrays)
    meta = {
        "format": FORMAT,
        "engine": ck.engine,
        "cycle": ck.cycle,
        "time": ck.time,
        "next_id": rec.next_id,
        "n_broken": rec.n_broken,
        "fines_area": rec.fines_area,
        "initial_area": rec.initial_area,
        "rng": ck.rng,
        "history": _save_history(path, ck),
        "events": rec.events,
        "scene": ck.scene,
    }
    with atomic(path.with_suffix(".json")) as f:
        f.write(json.dumps(meta, default=json_default).encode())
    return path


def _save_history(path: Path, ck: Checkpoint) -> dict:
    """Where the checkpoint's history rows are: the run's own log when it holds them, else a
    file `path`.history.csv written now; with a hash of their lines, so a log that another run
    has since rewritten is not taken for this one's."""
    lines = row_lines(ck.rows)
    if ck.history is not None and ck.history.exists():
        file = Path(os.path.relpath(ck.history, path.parent))
    else:
        file = Path(path.name + ".history.csv")
        with atomic(path.parent / file) as f:
            f.write("".join(ln + "\n" for ln in lines).encode())
    return {"file": str(file), "rows": len(ck.rows), "sha256": _digest(lines)}


def _digest(lines: list[str]) -> str:
    return hashlib.sha256("\n".join(lines).encode()).hexdigest()


def _load_history(path: Path, meta: dict) -> list[dict]:
    """The history rows of checkpoint `path` (format 1 kept them in its JSON)."""
    if meta["format"] == 1:
        return meta["rows"]
    h = meta["history"]
    file = path.parent / h["file"]
    if not file.exists():
        raise FileNotFoundError(f"checkpoint {path}: its history {file} is missing")
    rows = read_rows(file, int(h["rows"]))
    if _digest(row_lines(rows)) != h["sha256"]:
        raise ValueError(f"checkpoint {path}: {file} is not the history it was written with "
                         "(another run into the same folder has rewritten it)")
    return rows


@contextlib.contextmanager
def atomic(path: Path):
    """A binary file object whose contents replace `path` only when the block ends without an
    error (written to `path`.tmp, flushed to disk, renamed); on an error `path` is untouched
    and the temporary file removed."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def load(path: str | Path) -> Checkpoint:
    """Read the checkpoint at `path` (with or without its .npz / .json suffix)."""
    path = Path(path)
    if path.suffix in (".npz", ".json"):
        path = path.with_suffix("")
    meta_path = path.with_suffix(".json")
    if not meta_path.exists() or not path.with_suffix(".npz").exists():
        raise FileNotFoundError(f"checkpoint {path}: needs both {path}.npz and {path}.json")
    meta = json.loads(meta_path.read_text())
    if meta.get("format") not in (1, FORMAT):
        raise ValueError(f"checkpoint {path}: unknown format {meta.get('format')}")
    with np.load(path.with_suffix(".npz"), allow_pickle=False) as z:
        state = {k[len("engine/"):]: z[k] for k in z.files if k.startswith("engine/")}
        records = Records(
            strength=z["sim/strength"].copy(), generation=z["sim/generation"].copy(),
            disc_id=z["sim/disc_id"].copy(), next_id=int(meta["next_id"]),
            n_broken=int(meta["n_broken"]), fines_area=float(meta["fines_area"]),
            initial_area=float(meta["initial_area"]), events=meta["events"])
    return Checkpoint(meta["engine"], state, int(meta["cycle"]), float(meta["time"]), records,
                      meta["rng"], _load_history(path, meta), meta.get("scene", {}))


def json_default(o):
    """JSON for numpy scalars and arrays."""
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
