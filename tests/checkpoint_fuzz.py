"""Broken copies of a real checkpoint, and a runner that restarts `crushbed run` from each.

tests/test_checkpoints.py writes the copies with `write_cases` and runs them in one child
process (`python checkpoint_fuzz.py CASES.json`), which calls `crushbed.cli.main` once per
case and prints one JSON line per case: {"case", "rc", "stderr"}. A case that crashes the
interpreter (a signal) ends the child, so the parent sees it too.

A case is a checkpoint `DIR/<name>.npz` + `.json` and what the restart must give: "error"
(exit 2, one line `crushbed: error: ...` naming the checkpoint and `names`) or "ok" (exit 0).
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import shutil
import sys
import traceback
import zipfile
from pathlib import Path

import numpy as np

SHIFT = 100_000  # index arrays shifted by this much (the 1e5)


def read(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    """The arrays and the JSON of the checkpoint at `path` (no suffix)."""
    with np.load(path.with_suffix(".npz"), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    return arrays, json.loads(path.with_suffix(".json").read_text())


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=-]+", "~", name)


class Cases:
    """Writes the cases of one source checkpoint into `out`."""

    def __init__(self, src: Path, out: Path, engine: str, other: str | None,
                 scene: str = "standard") -> None:
        self.arrays, self.meta = read(src)
        self.npz = src.with_suffix(".npz").read_bytes()
        self.json = src.with_suffix(".json").read_bytes()
        self.out, self.engine, self.other, self.scene = out, engine, other, scene
        self.cases: list[dict] = []

    def add(self, name, arrays=None, meta=None, npz=None, text=None, expect="error",
            names=(), engine=None):
        """One case: the arrays (or raw npz bytes) and meta (or raw JSON bytes); None keeps
        the source's. A missing file: npz or text = False."""
        name = _safe(f"{self.scene}-{self.engine}-{name}" if self.scene != "standard"
                     else f"{self.engine}-{name}")
        base = self.out / name
        if npz is None and arrays is not None:
            with open(base.with_suffix(".npz"), "wb") as f:
                np.savez(f, **arrays)
        elif npz is not False:
            base.with_suffix(".npz").write_bytes(self.npz if npz is None else npz)
        if text is None and meta is not None:
            text = json.dumps(meta).encode()
        if text is not False:
            base.with_suffix(".json").write_bytes(self.json if text is None else text)
        self.cases.append({"case": name, "path": str(base), "expect": expect,
                           "names": list(names), "engine": engine or self.engine,
                           "scene": self.scene})

    def with_array(self, key, value):
        a = dict(self.arrays)
        if value is None:
            del a[key]
        else:
            a[key] = value
        return a

    def with_meta(self, key, value, drop=False):
        m = json.loads(json.dumps(self.meta))
        if drop:
            del m[key]
        else:
            m[key] = value
        return m

    # ------------------------------------------------------------------ the mutations
    def array_cases(self, keys=None):
        """Every array (or `keys`): cut to 10 rows (and to half, for the short ones), index
        arrays shifted by +-1e5, the dtype changed (float <-> int, to strings), a NaN, a
        missing array, the other rank."""
        for key in keys or sorted(self.arrays):
            a = self.arrays[key]
            names = [key]
            # portable/ arrays matter to a restart on either engine
            engines = [None] + ([self.other] if key.startswith("engine/portable/")
                                and self.other else [])
            for eng in engines:
                tag = "" if eng is None else f"@{eng}"
                if a.ndim and len(a) > 10:
                    self.add(f"cut10:{key}{tag}", self.with_array(key, a[:10]), names=names,
                             engine=eng)
                elif a.ndim and len(a) > 1:
                    self.add(f"half:{key}{tag}", self.with_array(key, a[:len(a) // 2]),
                             names=names, engine=eng)
                if a.dtype.kind in "iu" and key != "sim/generation" and a.size:
                    self.add(f"shift:{key}{tag}", self.with_array(key, a + SHIFT), names=names,
                             engine=eng)
                if a.dtype.kind in "iu" and a.size:
                    self.add(f"negative:{key}{tag}", self.with_array(key, a - SHIFT),
                             names=names, engine=eng)
                if a.dtype.kind == "f":
                    self.add(f"toint:{key}{tag}", self.with_array(key, a.astype(np.int64)),
                             names=names, engine=eng)
                    if a.size:
                        b = a.copy()
                        b.flat[b.size // 2] = np.nan
                        self.add(f"nan:{key}{tag}", self.with_array(key, b), names=names,
                                 engine=eng)
                else:
                    self.add(f"tofloat:{key}{tag}", self.with_array(key, a.astype(float)),
                             names=names, engine=eng)
                self.add(f"tostr:{key}{tag}", self.with_array(key, a.astype(str)), names=names,
                         engine=eng)
                # the platen's driver may be absent: the spring then starts relaxed; so may the
                # parents (a checkpoint from before they were kept: none known) and local
                # damping's loss (one from before there was local damping: 0), and the rolling
                # torques and their loss (one from before rolling resistance: none)
                optional = key in ("engine/driver", "sim/parent", "engine/energy_local",
                                   "engine/energy_rolling", "engine/pmr", "engine/wmr",
                                   "engine/rmr")
                self.add(f"missing:{key}{tag}", self.with_array(key, None),
                         names=[] if optional else names, engine=eng,
                         expect="ok" if optional else "error")
                other_rank = a.reshape(-1) if a.ndim > 1 else a.reshape(-1, 1)
                self.add(f"rank:{key}{tag}", self.with_array(key, other_rank), names=names,
                         engine=eng)

    def special_cases(self):
        """The issue's two crashes, pair lists out of order, zero radii, absurd values, bad
        timesteps, repeated ids; and conversions that must work (int32, float32, inf xref)."""
        a = self.arrays
        if "engine/wfs" in a:  # the glibc abort
            b = dict(a, **{"engine/wfs": a["engine/wfs"][:10], "engine/wfn": a["engine/wfn"][:10]})
            self.add("cut10:engine/wfs+wfn", b, names=["engine/wf"])
        if "engine/pi" in a and len(a["engine/pi"]) > 2:
            pi, pj = a["engine/pi"], a["engine/pj"]
            self.add("pairs-swapped", dict(a, **{"engine/pi": pj, "engine/pj": pi}),
                     names=["engine/p"])
            self.add("pairs-reversed", dict(a, **{"engine/pi": pi[::-1].copy(),
                                                  "engine/pj": pj[::-1].copy()}),
                     names=["engine/pi"])
            rep_i, rep_j = pi.copy(), pj.copy()
            rep_i[1], rep_j[1] = rep_i[0], rep_j[0]
            self.add("pairs-repeated", dict(a, **{"engine/pi": rep_i, "engine/pj": rep_j}),
                     names=["engine/pi"])
            self.add("ok-int32-pairs", dict(a, **{"engine/pi": pi.astype(np.int32),
                                                  "engine/pj": pj.astype(np.int32)}),
                     expect="ok")
        if "engine/xref" in a:
            self.add("ok-xref-inf", self.with_array("engine/xref",
                                                    np.full_like(a["engine/xref"], np.inf)),
                     expect="ok")
        self.add("ok-float32-x", self.with_array("engine/x", a["engine/x"].astype(np.float32)),
                 expect="ok")
        for k, v in enumerate([0.0, -1.0, 1e-200]):
            r = a["engine/r"].copy()
            r[3] = v
            self.add(f"radius{k}", self.with_array("engine/r", r), names=["engine/r"])
        for key in ("engine/x", "engine/v"):
            b = a[key].copy()
            b[0, 0] = 1e300
            self.add(f"huge:{key}", self.with_array(key, b), names=[key])
            b[0, 0] = np.inf
            self.add(f"inf:{key}", self.with_array(key, b), names=[key])
        ts = a["engine/timestep"]
        for k, (i, v) in enumerate([(0, 0.0), (0, -1.0), (0, np.inf), (1, 1.5), (1, 0.0),
                                    (1, 1e12)]):
            t = ts.copy()
            t[i] = v
            self.add(f"timestep{k}", self.with_array("engine/timestep", t),
                     names=["engine/timestep"])
        s = a["sim/strength"].copy()
        s[0] = np.inf
        self.add("inf:sim/strength", self.with_array("sim/strength", s), names=["sim/strength"])
        ids = a["sim/disc_id"].copy()
        ids[1] = ids[0]
        self.add("repeated:sim/disc_id", self.with_array("sim/disc_id", ids),
                 names=["sim/disc_id"])

    def file_cases(self, seed=0, damage=24):
        """The files: truncated, empty, random bytes, missing, not UTF-8; and `damage` npz
        files with a few bits flipped or cut at a random length, which may restart (a flip in
        a field zipfile ignores changes nothing: "any")."""
        rng = np.random.default_rng(seed)
        n, t = self.npz, self.json
        self.add("npz-truncated-half", npz=n[:len(n) // 2])
        self.add("npz-truncated-end", npz=n[:-10])
        self.add("npz-empty", npz=b"")
        self.add("npz-random", npz=rng.bytes(len(n)))
        self.add("npz-npy-magic", npz=b"\x93NUMPY" + rng.bytes(200))
        self.add("npz-missing", npz=False)
        for k in range(damage):
            b = bytearray(n)
            if k % 4 == 3:
                b = b[:int(rng.integers(len(b)))]
            else:
                for pos in rng.integers(0, len(b), size=1 + k % 4):
                    b[pos] ^= 1 << int(rng.integers(8))
            self.add(f"npz-damage{k}", npz=bytes(b), expect="any")
        # a zip that holds other members
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as z:
            z.writestr("hello.txt", "not arrays")
        self.add("npz-foreign-zip", npz=buf.getvalue())
        self.add("json-truncated", text=t[:len(t) // 2])
        self.add("json-empty", text=b"")
        self.add("json-random", text=rng.bytes(len(t)))
        self.add("json-not-utf8", text=b"\xff\xfe" + t)
        self.add("json-list", text=b"[]")
        self.add("json-deep", text=b"[" * 100_000 + b"]" * 100_000)
        self.add("json-missing", text=False)

    def meta_cases(self):
        """Every key of the JSON removed, and bad values."""
        for key in sorted(self.meta):
            # a checkpoint written before these keys existed still loads
            optional = key in ("scene", "breakage_energy", "fines_energy", "feed_energy",
                               "n_fed", "n_discharged", "discharges")
            self.add(f"nokey:{key}", meta=self.with_meta(key, None, drop=True),
                     expect="ok" if optional else "error", names=[] if optional else [key])
        n = len(self.arrays["sim/disc_id"])
        bad = {
            "cycle": [-100, 1.5, "300", True, None],
            "time": [float("nan"), float("inf"), -1.0, "0"],
            "breakage_energy": [float("nan"), "0", None],
            "format": [3, "2"],
            "engine": ["nope", 3],
            "next_id": [n - 1, -1, 2.5],
            "n_broken": [-1, "0"],
            "fines_area": [float("nan"), -1.0],
            "initial_area": [float("inf"), -5.0, None],
            "rng": [{}, "PCG64", {"bit_generator": "MT19937"},
                    {"bit_generator": "PCG64", "state": {"state": -1, "inc": 1},
                     "has_uint32": 0, "uinteger": 0},
                    {"bit_generator": "PCG64", "state": {"state": 2**200, "inc": 1},
                     "has_uint32": 0, "uinteger": 0},
                    {"bit_generator": "PCG64", "state": {"state": "x", "inc": 1},
                     "has_uint32": 0, "uinteger": 0},
                    {"bit_generator": "NoSuchGenerator", "state": {}}],
            "events": [{}, [1], [{"cycle": "a"}], [{}]],
            "history": [{}, "x", {"file": 1, "rows": 1, "sha256": "x"},
                        {"file": "nope.csv", "rows": 3, "sha256": "x"},
                        {**self.meta["history"], "rows": 10**6},
                        {**self.meta["history"], "sha256": "0" * 64}],
            "scene": [[], 3],
        }
        for key, values in bad.items():
            for k, v in enumerate(values):
                self.add(f"bad{k}:{key}", meta=self.with_meta(key, v), names=[key])
        # a cross-engine claim: the arrays are not that engine's
        if self.other:
            self.add(f"claims:{self.other}", meta=self.with_meta("engine", self.other),
                     names=[])

    def chapter7_cases(self):
        """The feed's and the outlets' keys of the JSON (issue 23): removed (an older
        checkpoint: the feed starts afresh, nothing discharged before), and bad values."""
        m = self.meta
        if "feed" in m:
            self.add("nokey:feed", meta=self.with_meta("feed", None, drop=True), expect="ok")
            inlet = m["feed"]["inlets"][0]
            bad = [{}, "x", [], {"rng": {}, "inlets": []},
                   {"rng": m["rng"], "inlets": "x"},
                   {"rng": m["rng"], "inlets": [{**inlet, "owed": -1.0}]},
                   {"rng": m["rng"], "inlets": [{**inlet, "owed": float("nan")}]},
                   {"rng": m["rng"], "inlets": [{**inlet, "owed": "1"}]},
                   {"rng": m["rng"], "inlets": [{**inlet, "last_time": -5.0}]},
                   {"rng": m["rng"], "inlets": [{**inlet, "last_time": "now"}]},
                   {"rng": m["rng"], "inlets": [{"owed": 0.0}]},
                   {"rng": {"bit_generator": "MT19937"}, "inlets": m["feed"]["inlets"]}]
            for k, v in enumerate(bad):
                self.add(f"bad{k}:feed", meta=self.with_meta("feed", v), names=["feed"])
        if m.get("discharged"):
            ref = m["discharged"]
            bad = [{}, "x", [], {**ref, "rows": -1}, {**ref, "rows": 10**6},
                   {**ref, "sha256": "0" * 64}, {**ref, "file": "nope.csv"},
                   {**ref, "file": 3}]
            for k, v in enumerate(bad):
                self.add(f"bad{k}:discharged", meta=self.with_meta("discharged", v),
                         names=["discharge"])
        if m.get("discharges"):
            row = m["discharges"][0]
            bad = [[{**row, "r": -1.0}], [{**row, "r": float("nan")}], [{**row, "r": "x"}],
                   [{**row, "outlet": 7}], [{**row, "outlet": -1}], [{**row, "outlet": 0.5}],
                   [{k: v for k, v in row.items() if k != "disc_id"}], [3], "x"]
            for k, v in enumerate(bad):
                self.add(f"bad{k}:discharges", meta=self.with_meta("discharges", v),
                         names=["discharges"])

    def controls(self):
        """Restarts that must work: the checkpoint as written, and on the other engine."""
        self.add("ok", expect="ok")
        if self.other:
            self.add(f"ok@{self.other}", expect="ok", engine=self.other)


def write_cases(src: Path, out: Path, engine: str, other: str | None = None,
                keys=None, seed=0, scene: str = "standard", new_only: bool = False) -> list[dict]:
    """All the cases of checkpoint `src` (no suffix) of packaged scene `scene`, written into
    `out` (with the history file the checkpoint's JSON names beside it, as the copies name the
    same one). `new_only`: the arrays `keys` and the feed's and outlets' keys alone (what a
    standard scene's checkpoint has not: rollers, cell, feed, discharges)."""
    for log in (".history.csv", ".discharge.csv"):  # the logs the checkpoint's JSON names
        path = src.with_name(src.name + log)
        if path.exists():
            shutil.copyfile(path, out / path.name)
    c = Cases(src, out, engine, other, scene)
    c.controls()
    c.array_cases(keys)
    if not new_only:
        c.special_cases()
        c.file_cases(seed)
        c.meta_cases()
    c.chapter7_cases()
    return c.cases


def argv(case: dict, out: Path, cycles: int = 300) -> list[str]:
    """The `crushbed` command line that restarts from `case`."""
    return ["run", case.get("scene", "standard"), "--restart", case["path"], "--cycles",
            str(cycles),
            "--out", str(out), "--quiet", "--no-figures", "--engine", case["engine"]]


def run_in_process(cases: list[dict], out: Path, cycles: int) -> None:
    """Restart from each case in this process; one JSON line per case on stdout."""
    from crushbed.cli import main

    for case in cases:
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                rc = main(argv(case, out / case["case"], cycles))
            except SystemExit as exc:
                rc = exc.code if isinstance(exc.code, int) else 1
            except BaseException:
                traceback.print_exc()
                rc = 1
        print(json.dumps({"case": case["case"], "rc": rc, "stderr": err.getvalue()}),
              flush=True)


if __name__ == "__main__":
    spec = json.loads(Path(sys.argv[1]).read_text())
    run_in_process(spec["cases"], Path(spec["out"]), spec.get("cycles", 300))
