"""Scene files: TOML -> `Scene` (BALL's command file, thesis Appendix C, made safe; SPEC 1, 8).

A scene file is checked against a strict schema before anything is built: every table and key
is known and typed, so a typo is an error naming the dotted key with the nearest known key,
never a silently ignored setting. The format is documented in docs/scene-format.md and, card by
card against Appendix C, in the packaged crushbed/data/standard.toml.

    load_scene("standard")                       # the packaged thesis scene
    load_scene("scenarios/standard.toml", {"materials.disc.friction": 1.0})

Bed files are CSV with a header `x,y,r` (optional columns `material` (a name), `vx`, `vy`, `w`;
other columns are ignored), written by `write_bed_csv` and read by `read_bed_csv`.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import difflib
import importlib.resources
import math
import re
import tomllib
import typing
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from crushbed.engines import ENGINES
from crushbed.errors import SceneError
from crushbed.model import (
    Bed,
    Breakage,
    Cell,
    Damping,
    Inlet,
    LoadStep,
    Material,
    Outlet,
    Platen,
    Range,
    Roller,
    Scene,
    Strength,
    Timestep,
    Wall,
)
from crushbed.physics.contact_laws import LAWS
from crushbed.physics.failure import CRITERIA
from crushbed.scenes.checks import (
    check_bed_in_walls,
    check_overlaps,
    check_overlaps_across,
    check_scales,
)
from crushbed.scenes.generate import box_walls, place_discs

_EXPECTED = {
    "int": "an integer",
    "float": "a number",
    "str": "a string",
    "bool": "a boolean (true or false)",
    "vec2": "a list of 2 numbers",
    "vec4": "a list of 4 numbers [x0, x1, y0, y1]",
    "sizes": "a list of [radius, count] pairs",
    "discs": "a list of [x, y, r] rows",
    "dt": '"auto" or a positive number',
    "scalar": "a string, number or boolean",
}

# ---------------------------------------------------------------------------------------------
# Schema
#
# Defaults, ranges and choices are not written here: every key that is a field of a model
# dataclass (crushbed.model, the one place they live) takes them from the field (`_from_model`).
# What the schema adds is the file's layout: which table a field sits in, and the TOML type
# of each key. Only the keys that are no model field ([box], [bed]) are spelled out.

_REQUIRED = object()


@dataclass(frozen=True)
class _Key:
    """A value. kind: int, float, str, bool, vec2, vec4, sizes, discs, dt, scalar.

    range: the Range a number must lie in; note: added to its error (e.g. "0: no cap");
    choices: the strings allowed, read at each check (so a registry, CRITERIA, stays live).
    """

    kind: str
    default: Any = _REQUIRED
    choices: Collection[str] = ()
    range: Range | None = None
    note: str = ""


@dataclass(frozen=True)
class _Table:
    """A table of known keys. optional: absent -> None; otherwise absent -> all defaults."""

    keys: dict[str, Any]
    optional: bool = False
    required: bool = False


@dataclass(frozen=True)
class _Map:
    """A table of named sub-tables, e.g. [materials.<name>]."""

    item: _Table
    required: bool = False


@dataclass(frozen=True)
class _Array:
    """An array of tables, e.g. [[wall]]."""

    item: _Table


@dataclass(frozen=True)
class _Free:
    """A free-form table of scalar values ([engine]); when `nested`, it may also hold one
    sub-table of scalars per engine ([engine.ball], [engine.pymunk]) that only that engine
    reads."""

    nested: bool = False



_KINDS = {float: "float", int: "int", str: "str", bool: "bool", tuple[float, float]: "vec2"}


def _kind_of(tp: Any) -> str | None:
    """The TOML kind of a field annotation (float | None: float); None when there is none."""
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if len(args) == 1 and type(None) in typing.get_args(tp):
        tp = args[0]
    return _KINDS.get(tp)


def _model_default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
        return tuple(float(v) for v in value) if isinstance(value, np.ndarray) else value
    return _REQUIRED


def _from_model(model: type, *names: str, skip: Sequence[str] = (),
                **override: dict) -> dict[str, Any]:
    """The schema keys of a model dataclass's fields, in field order (or the order of `names`,
    default every field but `skip`), keyed by the file's name for each (the field's name
    without a trailing underscore: Damping.global_ is `global`). Each key's default, Range,
    note and choices are the field's (crushbed.model.setting); its kind follows from the
    annotation. A field that is itself a dataclass is a sub-table, placed after the keys.

    override: file key -> _Key fields to replace, where the file differs from the model:
    {"kind": "str"} for a material given by name, {"default": None} for a default the loader
    fills in, {"choices": CRITERIA} for names the model cannot see.
    """
    hints = typing.get_type_hints(model)
    known = {f.name: f for f in dataclasses.fields(model)}
    keys: dict[str, Any] = {}
    tables: dict[str, Any] = {}
    for name in names or [n for n in known if n not in skip]:
        f, key = known[name], name.rstrip("_")
        tp = hints[name]
        if dataclasses.is_dataclass(tp):
            tables[key] = _Table(_from_model(tp))
            continue
        node = _Key(_kind_of(tp) or "", _model_default(f), f.metadata.get("choices", ()),
                    f.metadata.get("range"), f.metadata.get("note", ""))
        node = dataclasses.replace(node, **override.pop(key, {}))
        if node.kind not in _EXPECTED:  # pragma: no cover - schema error
            raise AssertionError(f"{model.__name__}.{name}: no TOML kind for {tp!r}")
        keys[key] = node
    if override:  # pragma: no cover - schema error
        raise AssertionError(f"{model.__name__}: overrides of unknown keys {sorted(override)}")
    return {**keys, **tables}


_SCHEMA = _Table(
    {
        "scene": _Table(_from_model(
            Scene, "name", "seed", "cycles", "sample_interval", "checkpoint_interval", "top_wall",
            "engine", "contact_law", "rolling_model", "open",
            name={"default": None},  # None: the file's stem
            engine={"choices": ENGINES}, contact_law={"choices": LAWS})),
        "materials": _Map(_Table(_from_model(Material, skip=("name",))), required=True),
        "box": _Table(
            {
                "x0": _Key("float"),
                "x1": _Key("float"),
                "y0": _Key("float"),
                "y1": _Key("float"),
                "material": _Key("str"),
            },
            optional=True,
        ),
        "wall": _Array(_Table(_from_model(
            Wall, point={"kind": "vec2"}, material={"kind": "str"}, velocity={"kind": "vec2"}))),
        "roller": _Array(_Table(_from_model(
            Roller, centre={"kind": "vec2"}, material={"kind": "str"},
            velocity={"kind": "vec2"}, force={"kind": "vec2"}))),
        "inlet": _Array(_Table(_from_model(
            Inlet, region={"kind": "vec4"}, sizes={"kind": "sizes"}, material={"kind": "str"},
            velocity={"kind": "vec2"}))),
        "outlet": _Array(_Table(_from_model(Outlet, region={"kind": "vec4"}))),
        "bed": _Table(
            {
                "material": _Key("str"),
                "region": _Key("vec4", None),
                "sizes": _Key("sizes", None),
                "file": _Key("str", None),
                "discs": _Key("discs", None),
            },
            required=True,
        ),
        "loading": _Array(_Table(_from_model(LoadStep))),
        "timestep": _Table(_from_model(Timestep, dt={"kind": "dt"})),  # None: "auto"
        "damping": _Table(_from_model(Damping)),
        "breakage": _Table(_from_model(Breakage, criterion={"choices": CRITERIA})),
        "motion": _Table(_from_model(Scene, "velocity_cap", "gravity")),
        "platen": _Table(_from_model(Platen)),
        "cell": _Table(_from_model(Cell), optional=True),
        "engine": _Free(nested=True),
    }
)



# ---------------------------------------------------------------------------------------------
# Errors and key names


@dataclass
class _Ctx:
    source: str
    overridden: set[str] = field(default_factory=set)

    def error(self, key: str | None, problem: str) -> SceneError:
        if key is None:
            return SceneError(f"{self.source}: {problem}")
        via = " (set by override)" if key in self.overridden else ""
        return SceneError(f"{self.source}: key '{key}'{via}: {problem}")


def _dotted(parts: Sequence[str | int]) -> str:
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + p
    return out


def _all_leaf_paths(node: Any, prefix: str = "") -> list[str]:
    """Every known dotted key, with <name> and [i] placeholders, for suggestions."""
    if isinstance(node, _Table):
        out = []
        for k, sub in node.keys.items():
            path = f"{prefix}.{k}" if prefix else k
            out.append(path)
            out += _all_leaf_paths(sub, path)
        return out
    if isinstance(node, _Map):
        return _all_leaf_paths(node.item, f"{prefix}.<name>")
    if isinstance(node, _Array):
        return _all_leaf_paths(node.item, f"{prefix}[i]")
    return []


def _unknown_key(ctx: _Ctx, parts: Sequence[str | int], table: _Table, how: str = "") -> SceneError:
    leaf = str(parts[-1])
    dotted = _dotted(parts)
    close = difflib.get_close_matches(leaf, list(table.keys), n=1, cutoff=0.6)
    if close:
        hint = f" (did you mean '{_dotted([*parts[:-1], close[0]])}'?)"
    else:
        elsewhere = [p for p in _all_leaf_paths(_SCHEMA) if p.rsplit(".", 1)[-1] == leaf]
        if elsewhere:
            hint = f" ('{leaf}' belongs in {' or '.join(repr(p) for p in elsewhere)})"
        else:
            where = f"'{_dotted(parts[:-1])}'" if len(parts) > 1 else "the top level"
            hint = f"; known keys in {where}: {', '.join(table.keys)}"
    return SceneError(f"{ctx.source}: unknown {how}key '{dotted}'{hint}")


def _describe(value: Any) -> str:
    kind = {bool: "boolean", int: "integer", float: "float", str: "string", list: "array",
            tuple: "array", dict: "table"}.get(type(value), type(value).__name__)
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{kind} {text}"


def _suggest(value: str, options: Sequence[str]) -> str:
    close = difflib.get_close_matches(value, list(options), n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else ""


# ---------------------------------------------------------------------------------------------
# Validation: raw TOML data -> normalised nested dicts with defaults filled in


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_value(key: _Key, value: Any, parts: list, ctx: _Ctx) -> Any:
    dotted = _dotted(parts)

    def bad(extra: str = "") -> SceneError:
        return ctx.error(dotted, f"expected {_EXPECTED[key.kind]}, got {_describe(value)}{extra}")

    def number(v: Any) -> float:
        if not _is_num(v):
            raise bad()
        if not math.isfinite(v):
            raise ctx.error(dotted, f"must be a finite number, got {v}")
        return float(v)

    kind = key.kind
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad()
        out: Any = int(value)
    elif kind == "float":
        out = number(value)
    elif kind == "str":
        if not isinstance(value, str):
            raise bad()
        out = value
    elif kind == "bool":
        if not isinstance(value, bool):
            raise bad()
        out = value
    elif kind in ("vec2", "vec4"):
        size = 2 if kind == "vec2" else 4
        if not isinstance(value, (list, tuple)) or len(value) != size:
            raise bad()
        out = tuple(number(v) for v in value)
    elif kind == "sizes":
        if not isinstance(value, (list, tuple)) or not value:
            raise bad()
        out = []
        for k, row in enumerate(value):
            ok = (isinstance(row, (list, tuple)) and len(row) == 2 and _is_num(row[0])
                  and isinstance(row[1], int) and not isinstance(row[1], bool))
            if not ok:
                raise ctx.error(
                    f"{dotted}[{k}]",
                    f"expected a [radius, count] pair (count an integer), got {_describe(row)}",
                )
            out.append((number(row[0]), int(row[1])))
    elif kind == "discs":
        if not isinstance(value, (list, tuple)) or not value:
            raise bad()
        for k, row in enumerate(value):
            if not (isinstance(row, (list, tuple)) and len(row) == 3 and all(map(_is_num, row))):
                raise ctx.error(
                    f"{dotted}[{k}]", f"expected [x, y, r] numbers, got {_describe(row)}"
                )
        out = np.asarray(value, dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(out)):
            raise ctx.error(dotted, "all values must be finite")
    elif kind == "dt":
        if value == "auto":
            return None
        out = number(value)
        if not out > 0:
            raise ctx.error(dotted, f"must be \"auto\" or a positive number, got {value!r}")
        return out
    elif kind == "scalar":
        if isinstance(value, (str, bool)) or (_is_num(value) and math.isfinite(value)):
            return value
        raise bad()
    else:  # pragma: no cover - schema error
        raise AssertionError(kind)

    if key.choices and out not in key.choices:
        options = ", ".join(f"'{c}'" for c in key.choices)
        hint = _suggest(out, key.choices)
        raise ctx.error(dotted, f"must be one of {options}; got '{out}'{hint}")
    if _is_num(out) and key.range is not None and out not in key.range:
        note = f" ({key.note})" if key.note else ""
        raise ctx.error(dotted, f"must be {key.range}{note}, got {out}")
    return out


def _validate(node: Any, value: Any, parts: list, ctx: _Ctx) -> Any:
    dotted = _dotted(parts)
    if isinstance(node, _Key):
        return _check_value(node, value, parts, ctx)
    if isinstance(node, _Array):
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise ctx.error(dotted, f"expected an array of tables ([[{dotted}]]), got "
                            f"{_describe(value)}")
        return [_validate(node.item, v, [*parts, k], ctx) for k, v in enumerate(value)]
    if not isinstance(value, dict):
        raise ctx.error(dotted, f"expected a table ([{dotted}]), got {_describe(value)}")
    if isinstance(node, _Free):
        out_free: dict[str, Any] = {}
        for k, v in value.items():
            if isinstance(v, dict) and node.nested:
                if k not in ENGINES:
                    raise ctx.error(_dotted([*parts, k]), "engine option tables are named "
                                    f"after an engine ({', '.join(ENGINES)})"
                                    f"{_suggest(k, list(ENGINES))}")
                out_free[k] = _validate(_Free(), v, [*parts, k], ctx)
            else:
                out_free[k] = _check_value(_Key("scalar"), v, [*parts, k], ctx)
        return out_free
    if isinstance(node, _Map):
        if node.required and not value:
            raise ctx.error(None, f"[{dotted}] defines nothing: add at least one [{dotted}.<name>]")
        return {k: _validate(node.item, v, [*parts, k], ctx) for k, v in value.items()}
    out: dict[str, Any] = {}
    for k in value:
        if k not in node.keys:
            raise _unknown_key(ctx, [*parts, k], node)
    for k, sub in node.keys.items():
        here = [*parts, k]
        if k in value:
            out[k] = _validate(sub, value[k], here, ctx)
        elif isinstance(sub, _Key):
            if sub.default is _REQUIRED:
                raise ctx.error(None, f"missing required key '{_dotted(here)}'")
            out[k] = sub.default
        elif isinstance(sub, _Array):
            out[k] = []
        elif isinstance(sub, _Free):
            out[k] = {}
        elif isinstance(sub, _Map) and sub.required or isinstance(sub, _Table) and sub.required:
            raise ctx.error(None, f"missing required table [{_dotted(here)}]")
        elif isinstance(sub, _Table) and sub.optional:
            out[k] = None
        else:
            out[k] = _validate(sub, {}, here, ctx)
    return out


# ---------------------------------------------------------------------------------------------
# Overrides


def _split_key(dotted: str) -> list[str | int]:
    parts: list[str | int] = []
    for piece in re.sub(r"\[(\d+)\]", r".\1", dotted).split("."):
        if piece == "":
            raise SceneError(f"override key {dotted!r} is malformed")
        parts.append(int(piece) if piece.isdigit() else piece)
    return parts


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _apply_overrides(data: dict, overrides: dict, ctx: _Ctx) -> dict:
    data = copy.deepcopy(data)
    for dotted, value in overrides.items():
        if not isinstance(dotted, str):
            raise SceneError(f"override keys must be dotted strings, got {dotted!r}")
        parts = _split_key(dotted)
        node: Any = _SCHEMA
        target: Any = data
        for depth, part in enumerate(parts):
            last = depth == len(parts) - 1
            here = parts[: depth + 1]
            if isinstance(node, _Key):
                raise ctx.error(_dotted(parts[:depth]), f"is a value, not a table "
                                f"(override '{dotted}')")
            if isinstance(node, _Table):
                if not isinstance(part, str) or part not in node.keys:
                    raise _unknown_key(ctx, [*parts[:depth], str(part)], node, "override ")
                child = node.keys[part]
            elif isinstance(node, _Map):
                child = node.item
            elif isinstance(node, _Free):
                if not last and node.nested and part in ENGINES:
                    child = _Free()
                elif not last:
                    raise ctx.error(_dotted(here), "engine options are values, or tables "
                                    f"named after an engine ({', '.join(ENGINES)})")
                else:
                    child = _Key("scalar")
            else:  # _Array
                if not isinstance(part, int):
                    raise ctx.error(_dotted(parts[:depth]), f"is an array of tables: use "
                                    f"'{_dotted(parts[:depth])}.<index>.<key>'")
                child = node.item
            if isinstance(node, _Array):
                if not isinstance(target, list) or part >= len(target):
                    count = len(target) if isinstance(target, list) else 0
                    raise ctx.error(_dotted(here), f"override index {part} out of range: the "
                                    f"scene has {count} such entries")
                if last:
                    target[part] = _plain(value)
                else:
                    target = target[part]
            else:
                if not isinstance(target, dict):
                    raise ctx.error(_dotted(parts[:depth]), "is not a table")
                if last and value is None:
                    target.pop(part, None)  # None removes a key (its default applies)
                elif last:
                    target[part] = _plain(value)
                else:
                    if part not in target:
                        target[part] = [] if isinstance(child, _Array) else {}
                    target = target[part]
            node = child
        ctx.overridden.add(_dotted(parts))
    return data


# ---------------------------------------------------------------------------------------------
# Bed CSV


def _fmt(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(int(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return str(v)


def write_bed_csv(
    path: str | Path,
    bed: Bed,
    extra: dict[str, np.ndarray] | None = None,
    materials: Sequence[str] | None = None,
) -> None:
    """Write a bed as CSV: header `x,y,r`, then optional columns, then `extra` columns.

    A `material` column is written when `materials` (names in index order) is given (names) or
    when some disc's material is not 0 (indices); `vx,vy,w` when any disc moves. Floats are
    written exactly (shortest round-trip repr).
    """
    cols: dict[str, Sequence[Any]] = {"x": bed.x[:, 0], "y": bed.x[:, 1], "r": bed.r}
    if materials is not None:
        names = list(materials)
        if bed.material.max() >= len(names):
            raise SceneError(
                f"bed refers to material {bed.material.max()}; only {len(names)} are named"
            )
        cols["material"] = [names[m] for m in bed.material]
    elif np.any(bed.material != 0):
        cols["material"] = bed.material
    if np.any(bed.v != 0) or np.any(bed.w != 0):
        cols.update(vx=bed.v[:, 0], vy=bed.v[:, 1], w=bed.w)
    for name, values in (extra or {}).items():
        if name in cols or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
            raise SceneError(f"extra column name {name!r} is not allowed")
        values = np.asarray(values).reshape(-1)
        if len(values) != bed.n:
            raise SceneError(f"extra column {name!r} has {len(values)} values for {bed.n} discs")
        cols[name] = values
    with open(path, "w", newline="") as f:
        f.write(",".join(cols) + "\n")
        for row in zip(*cols.values(), strict=True):
            f.write(",".join(_fmt(v) for v in row) + "\n")


def read_bed_csv(
    path: str | Path,
    materials: Sequence[str] | None = None,
    default_material: int = 0,
) -> Bed:
    """Read a bed CSV (header `x,y,r`; optional `material`, `vx`, `vy`, `w`; others ignored).

    Blank lines and lines starting with '#' are skipped. `material` holds a name from
    `materials` (names in index order) or an index; an empty cell means `default_material`.

    Raises:
        SceneError: naming the file and line of a missing column, a non-number, a wrong number
            of fields, an unknown material or a radius that is not positive.
    """
    path = Path(path)
    where = f"bed file {path}"
    try:
        # utf-8-sig: a spreadsheet's byte-order mark is not part of the first column's name
        text = path.read_text(encoding="utf-8-sig")
    except OSError as e:
        raise SceneError(f"{where}: cannot read it ({e.strerror or e})") from None
    except UnicodeDecodeError as e:
        line = e.object[:e.start].count(b"\n") + 1
        raise SceneError(f"{where}, line {line}: not UTF-8 text (byte {e.object[e.start]:#04x}"
                         f" at offset {e.start}): a bed file is CSV text, header x,y,r") from None
    if "\0" in text:
        line = text[:text.index("\0")].count("\n") + 1
        raise SceneError(f"{where}, line {line}: a NUL byte: not CSV text (header x,y,r)")
    names = list(materials) if materials is not None else None
    header: list[str] | None = None
    rows: list[tuple[int, list[str]]] = []
    header_line = 0
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = [s.strip() for s in next(csv.reader([line]))]
        if header is None:
            header, header_line = fields, lineno
            continue
        rows.append((lineno, fields))
    if header is None:
        raise SceneError(f"{where}: empty file (no header line; need x,y,r)")
    for col in ("x", "y", "r"):
        if col not in header:
            raise SceneError(f"{where}, line {header_line}: header has no '{col}' column "
                             f"(header is {','.join(header)!r}; need x,y,r)")
    dup = [c for c in set(header) if header.count(c) > 1]
    if dup:
        raise SceneError(f"{where}, line {header_line}: column {dup[0]!r} appears twice")
    if not rows:
        raise SceneError(f"{where}: no discs after the header")
    idx = {c: header.index(c) for c in header}
    numeric = [c for c in ("x", "y", "r", "vx", "vy", "w") if c in idx]
    n = len(rows)
    vals = {c: np.zeros(n) for c in numeric}
    mat = np.full(n, default_material, dtype=np.int64)
    for k, (lineno, fields) in enumerate(rows):
        if len(fields) != len(header):
            raise SceneError(f"{where}, line {lineno}: expected {len(header)} fields "
                             f"({','.join(header)}), got {len(fields)}")
        for c in numeric:
            s = fields[idx[c]]
            try:
                v = float(s)
            except ValueError:
                raise SceneError(f"{where}, line {lineno}: column '{c}': {s!r} is not a "
                                 f"number") from None
            if not math.isfinite(v):
                raise SceneError(f"{where}, line {lineno}: column '{c}': {s!r} is not finite")
            vals[c][k] = v
        if not vals["r"][k] > 0:
            raise SceneError(f"{where}, line {lineno}: radius must be positive, got "
                             f"{fields[idx['r']]}")
        if "material" in idx and fields[idx["material"]]:
            s = fields[idx["material"]]
            if names is not None and s in names:
                mat[k] = names.index(s)
            elif s.isdigit() and (names is None or int(s) < len(names)):
                mat[k] = int(s)
            else:
                known = f" (materials are {', '.join(names)}{_suggest(s, names)})" if names else ""
                raise SceneError(f"{where}, line {lineno}: unknown material {s!r}{known}")
    v = np.stack([vals.get("vx", np.zeros(n)), vals.get("vy", np.zeros(n))], axis=1)
    return Bed(np.stack([vals["x"], vals["y"]], axis=1), vals["r"], mat, v, vals.get("w"))


# ---------------------------------------------------------------------------------------------
# Checks of the built scene


def _check_bed_in_walls(bed: Bed, walls: list[Wall], ctx: _Ctx) -> None:
    try:
        check_bed_in_walls(bed, walls)
    except SceneError as e:
        raise ctx.error(None, str(e)) from None


def _check_overlaps(bed: Bed, ctx: _Ctx) -> None:
    try:
        check_overlaps(bed)
    except SceneError as e:
        raise ctx.error(None, str(e)) from None


def _check_overlaps_across(bed: Bed, cell: Cell, ctx: _Ctx) -> None:
    try:
        check_overlaps_across(bed, cell)
    except SceneError as e:
        raise ctx.error(None, str(e)) from None


# ---------------------------------------------------------------------------------------------
# Building


def material_index(name: str, names: Sequence[str]) -> int:
    """The index of material `name` among `names` (the materials' names in order).

    Raises:
        SceneError: no material of that name; the message lists the names and suggests the
            nearest.
    """
    names = list(names)
    if name not in names:
        raise SceneError(f"no material named '{name}' (materials are {', '.join(names)})"
                         f"{_suggest(name, names)}")
    return names.index(name)


def _material_index(name: str, key: str, names: list[str], ctx: _Ctx) -> int:
    try:
        return material_index(name, names)
    except SceneError as e:
        raise ctx.error(key, str(e)) from None


def _wrap(ctx: _Ctx, what: str, fn, *args, **kwargs):
    try:
        return fn(*args, **kwargs)
    except SceneError as e:
        raise ctx.error(None, f"{what}: {e}") from None


def _build(cfg: dict, base_dir: Path, ctx: _Ctx, default_name: str) -> Scene:
    sc = cfg["scene"]
    names = list(cfg["materials"])
    materials = [
        _wrap(ctx, f"[materials.{name}]", Material, name=name, **m)
        for name, m in cfg["materials"].items()
    ]

    walls: list[Wall] = []
    if cfg["box"] is not None:
        b = cfg["box"]
        mat = _material_index(b["material"], "box.material", names, ctx)
        walls += _wrap(ctx, "[box]", box_walls, b["x0"], b["x1"], b["y0"], b["y1"], mat)
    for k, w in enumerate(cfg["wall"]):
        key = f"wall[{k}]"
        if w["name"] in [v.name for v in walls]:
            raise ctx.error(f"{key}.name", f"a wall named '{w['name']}' already exists "
                            f"(the walls are {', '.join(v.name for v in walls)})")
        mat = _material_index(w["material"], f"{key}.material", names, ctx)
        walls.append(Wall(w["name"], np.array(w["point"]), w["angle"], w["length"], mat,
                          np.array(w["velocity"]), w["spin"]))
    wall_names = [w.name for w in walls]
    rollers: list[Roller] = []
    for k, ro in enumerate(cfg["roller"]):
        key = f"roller[{k}]"
        if ro["name"] in wall_names + [v.name for v in rollers]:
            raise ctx.error(f"{key}.name", f"a wall or roller named '{ro['name']}' already "
                            "exists")
        mat = _material_index(ro["material"], f"{key}.material", names, ctx)
        rollers.append(_wrap(ctx, "[[roller]]", Roller,
                             **{**ro, "material": mat}))

    inlets = [_wrap(ctx, "[[inlet]]", Inlet, **{
        **v, "material": _material_index(v["material"], f"inlet[{k}].material", names, ctx)})
        for k, v in enumerate(cfg["inlet"])]
    outlets = [_wrap(ctx, "[[outlet]]", Outlet, **v) for v in cfg["outlet"]]

    bed_cfg = cfg["bed"]
    bed_mat = _material_index(bed_cfg["material"], "bed.material", names, ctx)
    given = [k for k in ("region", "file", "discs") if bed_cfg[k] is not None]
    if bed_cfg["sizes"] is not None and "region" not in given:
        raise ctx.error(None, "bed.sizes needs bed.region (where to place the discs)")
    if len(given) != 1:
        raise ctx.error(None, "[bed] needs exactly one of region (with sizes), file or discs; "
                        + (f"got {' and '.join(given)}" if given else "got none"))
    explicit = given[0] != "region"
    if given[0] == "region":
        if bed_cfg["sizes"] is None:
            raise ctx.error(None, "missing required key 'bed.sizes' (bed.region needs it)")
        x, r = _wrap(ctx, "[bed]", place_discs, bed_cfg["sizes"], bed_cfg["region"], sc["seed"])
        bed = Bed(x, r, bed_mat, source={"region": list(bed_cfg["region"]),
                                         "sizes": [list(p) for p in bed_cfg["sizes"]]})
    elif given[0] == "file":
        path = Path(bed_cfg["file"])
        if not path.is_absolute():
            path = base_dir / path
        bed = _wrap(ctx, "bed.file", read_bed_csv, path, materials=names,
                    default_material=bed_mat)
        bed.source = {"file": str(path.resolve())}
    else:
        d = bed_cfg["discs"]
        bed = _wrap(ctx, "bed.discs", Bed, d[:, :2], d[:, 2], bed_mat)

    loading = []
    movable = wall_names + [ro.name for ro in rollers]
    for k, step in enumerate(cfg["loading"]):
        if step["wall"] not in movable:
            hint = _suggest(step["wall"], movable)
            raise ctx.error(f"loading[{k}].wall", f"no wall or roller named '{step['wall']}' "
                            f"(walls and rollers are {', '.join(movable) or 'none'}){hint}")
        loading.append(LoadStep(step["cycle"], step["wall"], tuple(step["velocity"]), step["spin"]))
    loading.sort(key=lambda s: s.cycle)
    if walls and sc["top_wall"] not in wall_names:
        raise ctx.error("scene.top_wall", f"no wall named '{sc['top_wall']}' (walls are "
                        f"{', '.join(wall_names)}){_suggest(sc['top_wall'], wall_names)}")

    _check_bed_in_walls(bed, walls, ctx)
    if explicit:
        _check_overlaps(bed, ctx)

    ts, dm, br, mo = cfg["timestep"], cfg["damping"], cfg["breakage"], cfg["motion"]
    timestep = _wrap(ctx, "[timestep]", Timestep, ts["frac"], ts["dt"], ts["after_breakage"])
    damping = _wrap(ctx, "[damping]", Damping, dm["global"], dm["contact"], dm["local"])
    strength = _wrap(ctx, "[breakage.strength]", Strength, **br["strength"])
    platen = _wrap(ctx, "[platen]", Platen, **cfg["platen"])
    cell = _wrap(ctx, "[cell]", Cell, **cfg["cell"]) if cfg["cell"] is not None else None
    if cell is not None and explicit:
        _check_overlaps_across(bed, cell, ctx)
    breakage = _wrap(ctx, "[breakage]", Breakage, **{**br, "strength": strength})
    scene = _wrap(
        ctx,
        "scene",
        Scene,
        name=sc["name"] if sc["name"] is not None else default_name,
        bed=bed,
        walls=walls,
        materials=materials,
        timestep=timestep,
        damping=damping,
        breakage=breakage,
        velocity_cap=mo["velocity_cap"] or None,
        gravity=tuple(mo["gravity"]),
        loading=loading,
        cycles=sc["cycles"],
        sample_interval=sc["sample_interval"],
        checkpoint_interval=sc["checkpoint_interval"],
        seed=sc["seed"],
        engine=sc["engine"],
        engine_options=dict(cfg["engine"]),
        contact_law=sc["contact_law"],
        rolling_model=sc["rolling_model"],
        top_wall=sc["top_wall"],
        platen=platen,
        cell=cell,
        rollers=rollers,
        inlets=inlets,
        outlets=outlets,
        open=sc["open"],
    )
    try:
        check_scales(scene)
    except SceneError as e:
        raise ctx.error(None, str(e)) from None
    return scene


# ---------------------------------------------------------------------------------------------
# Public API


def parse_scene(
    data: dict,
    base_dir: Path | str = ".",
    overrides: dict | None = None,
    *,
    source: str = "scene",
    default_name: str = "scene",
) -> Scene:
    """Build a Scene from already-parsed TOML data.

    Args:
        data: the TOML document as a dict (tomllib.load's result).
        base_dir: directory that relative paths (bed.file) are relative to.
        overrides: dotted keys -> values, applied before validation (see load_scene).
        source: label that starts every error message, e.g. "scene file bad.toml".
        default_name: the scene name when scene.name is not given.
    """
    ctx = _Ctx(source)
    if not isinstance(data, dict):
        raise ctx.error(None, f"expected a table of settings, got {_describe(data)}")
    if overrides:
        data = _apply_overrides(data, overrides, ctx)
    cfg = _validate(_SCHEMA, data, [], ctx)
    return _build(cfg, Path(base_dir), ctx, default_name)


def scene_data(scene: Scene, bed: bool = True) -> dict:
    """The scene as a scene file's keys (a dict `parse_scene` builds the same scene from, and
    tomllib could have read): run.json's record of the scene that ran. Walls are written as
    [[wall]] tables (a [box] is its four walls), materials by name, `dt` "auto" for None, and
    the bed as the file gave it (Bed.source: region and sizes, placed again from the seed, or
    the file's absolute path), else as `discs` [[x, y, r], ...]; `bed` False leaves the
    discs out (its material alone), for a summary that needs the rest."""
    def plain(v: Any) -> Any:
        if isinstance(v, np.ndarray):
            return v.tolist()
        if isinstance(v, (tuple, list)):
            return [plain(u) for u in v]
        if isinstance(v, dict):
            return {k: plain(u) for k, u in v.items()}
        if isinstance(v, np.generic):
            return v.item()
        if dataclasses.is_dataclass(v):  # a sub-table ([breakage.strength])
            return table(v)
        return v

    names = [m.name for m in scene.materials]

    def table(obj: Any, **replace: Any) -> dict:
        d = {f.name.rstrip("_"): plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
        d.update(replace)
        return d

    given = (dict(scene.bed.source) if scene.bed.source else
             {"discs": np.column_stack([scene.bed.x, scene.bed.r]).tolist()} if bed else {})
    data = {
        "scene": {"name": scene.name, "seed": scene.seed, "cycles": scene.cycles,
                  "sample_interval": scene.sample_interval,
                  "checkpoint_interval": scene.checkpoint_interval,
                  "top_wall": scene.top_wall, "engine": scene.engine,
                  "contact_law": scene.contact_law, "rolling_model": scene.rolling_model,
                  "open": scene.open},
        "materials": {m.name: {k: v for k, v in table(m).items() if k != "name"}
                      for m in scene.materials},
        "wall": [table(w, material=names[w.material]) for w in scene.walls],
        "roller": [table(ro, material=names[ro.material]) for ro in scene.rollers],
        "inlet": [table(v, material=names[v.material]) for v in scene.inlets],
        "outlet": [table(v) for v in scene.outlets],
        "bed": {"material": names[int(scene.bed.material[0])], **plain(given)},
        "loading": [table(st) for st in scene.loading],
        "timestep": table(scene.timestep, dt="auto" if scene.timestep.dt is None
                          else scene.timestep.dt),
        "damping": table(scene.damping),
        "breakage": table(scene.breakage),
        "motion": {"velocity_cap": scene.velocity_cap or 0.0, "gravity": plain(scene.gravity)},
        "platen": table(scene.platen),
        "engine": plain(scene.engine_options),
    }
    if scene.cell is not None:
        data["cell"] = table(scene.cell)
    return data


def check_table(table: str, values: dict, source: str, *,
                skip: Collection[str] = ()) -> dict[str, Any]:
    """One table of a scene file (`[cell]`, or one `[[roller]]`, `[[inlet]]`, `[[outlet]]`)
    checked exactly as the loader checks it: each key typed and in its range or choices, the
    missing ones given the model's defaults. The builder takes the same settings as keyword
    arguments and checks them here, so that a script and a file share one validator.

    Args:
        table: the table's name in a scene file ("roller", "cell", ...).
        values: its keys and values (tuples and numpy values are read as TOML lists and
            numbers).
        source: what starts every error message, e.g. "scene 'rolls': roller 'left'".
        skip: keys the caller resolves itself (a material given by name or index).

    Raises:
        SceneError: "<source>: key '<key>': <problem>", one line.
    """
    node = _SCHEMA.keys[table]
    if isinstance(node, _Array):
        node = node.item
    if skip:
        node = dataclasses.replace(node, keys={k: v for k, v in node.keys.items()
                                               if k not in skip})
    return _validate(node, _plain(dict(values)), [], _Ctx(source))


def packaged_scenes() -> list[str]:
    """Names of the scene files shipped in crushbed/data (load them by name)."""
    return sorted(p.name[: -len(".toml")] for p in _data_dir().iterdir()
                  if p.name.endswith(".toml"))


def _data_dir():
    try:
        return importlib.resources.files("crushbed") / "data"
    except (ModuleNotFoundError, TypeError):  # pragma: no cover
        return Path(__file__).parent / "data"


def load_scene(path_or_name: str | Path, overrides: dict | None = None) -> Scene:
    """Load a scene file, or a packaged scene by name ("standard": the thesis's conditions).

    Args:
        path_or_name: a path to a .toml file, or the name of a packaged scene.
        overrides: dotted keys -> values applied on top of the file before it is checked and
            built, e.g. {"scene.seed": 3, "materials.disc.friction": 1.0,
            "breakage.criterion": "max_shear", "wall.0.angle": 5.0}. Unknown keys are errors.
            None removes a key, e.g. {"bed.region": None, "bed.sizes": None,
            "bed.file": "bed.csv"} swaps a generated bed for a file.

    Raises:
        SceneError: the file is missing, is not valid TOML (file and line named), or fails
            the schema or the build checks (the key or disc named).
    """
    data, base, source, default_name = _read(path_or_name)
    return parse_scene(data, base, overrides, source=source, default_name=default_name)


def load_scene_config(path_or_name: str | Path, overrides: dict | None = None) -> dict:
    """A scene file's settings, checked against the schema (every key known and typed, the
    defaults filled in) but nothing built: no bed placed, no walls made. For tools that need a
    scene's [box] or [bed] sizes without its bed (`crushbed bed --dense`).

    Returns:
        {"source": the label errors start with, "scene", "materials", "box" (None if
        absent), "wall", "bed", ...: the tables as the schema reads them}.

    Raises:
        SceneError: as `load_scene`, for what the schema checks.
    """
    data, _, source, _ = _read(path_or_name)
    ctx = _Ctx(source)
    if not isinstance(data, dict):
        raise ctx.error(None, f"expected a table of settings, got {_describe(data)}")
    if overrides:
        data = _apply_overrides(data, overrides, ctx)
    return {"source": source, **_validate(_SCHEMA, data, [], ctx)}


def _read(path_or_name: str | Path) -> tuple[Any, Path, str, str]:
    """A scene file's TOML data, the folder its relative paths start from, the label of its
    errors and its default name."""
    if isinstance(path_or_name, str) and re.fullmatch(r"[A-Za-z0-9_\-]+", path_or_name):
        resource = _data_dir() / f"{path_or_name}.toml"
        if resource.is_file():
            source = f"scene '{path_or_name}' (crushbed/data/{path_or_name}.toml)"
            text = resource.read_text()
            try:
                data = tomllib.loads(text)
            except tomllib.TOMLDecodeError as e:  # pragma: no cover - packaged files are valid
                raise SceneError(f"{source}: TOML syntax error: {e}") from None
            return data, Path(str(resource)).parent, source, path_or_name
    path = Path(path_or_name)
    source = f"scene file {path}"
    if not path.is_file():
        hint = ""
        if path.suffix == "":
            hint = f"; packaged scenes are {', '.join(packaged_scenes())}"
        raise SceneError(f"{source}: not found{hint}")
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"{source}: TOML syntax error: {e}") from None
    except UnicodeDecodeError as e:
        raise SceneError(f"{source}: not UTF-8 text ({e})") from None
    return data, path.parent, source, path.stem
