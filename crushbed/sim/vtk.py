"""ParaView files of a run: the discs, the contact forces, the walls, the rollers and the
periodic cell at chosen cycles.

`VTK` is a writer (crushbed.sim.operations): at each cycle of its trigger it writes VTK
unstructured-grid files into its folder,

    discs_CCCCCCC.vtu      one point (VTK_VERTEX cell) per disc, with the disc's data
    contacts_CCCCCCC.vtu   one line (VTK_LINE cell) per physical contact, with its forces
    walls_CCCCCCC.vtu      one line per wall, with the bed's force on it (a scene with walls)
    rollers_CCCCCCC.vtu    one 64-sided polygon (VTK_POLYGON) per roller, its rim (with rollers)
    cell_CCCCCCC.vtu       the periodic cell's four sides as lines, with its stress (with a cell)

(CCCCCCC: the cycle, zero-padded to 7 digits), and after each snapshot rewrites a time series
per kind, discs.pvd, contacts.pvd, ..., whose timesteps are the simulated time. ParaView opens
a .pvd and plays the run; docs/vtk.md says how to look at it. The .vtu files are written by
meshio (an optional dependency: pip install 'crushbed[vtk]'); the .pvd index is a small XML
file rewritten atomically (a temporary file, then os.replace), and so is each .vtu, so a run
stopped at any point leaves indexes that list exactly the files written before it stopped.

Sign convention, in every file: **compressive positive**, as history.csv (force_<wall>,
cell_sxx, ...) and the contact records' fn. crushbed.physics.stress computes the discs' stresses
compressive negative (SPEC 4); this writer flips them, and only them.

Discs (point data):
    radius; velocity (3-vector, z = 0); spin (rad/time); material (index into the scene's
    materials); generation (0: an original disc, k: a fragment of generation k); disc_id (ids
    only grow, a fragment gets a new one); strength (the criterion's unit); n_contacts;
    force and torque (the resultant of the disc's contact forces, 3-vector, and their moment
    about its centre, + anticlockwise, radius times the shear forces' sum, as BALL turns a
    disc: Contacts.resultants; the ball engine's records hold the springs, not the dashpots).
    The traction (Love-Weber) average stress of the disc, thesis Appendix A (eqs. A1-A7;
    crushbed.physics.stress.love_weber, whose sxx, syy, sxy, s1, s2 and mean are compressive
    negative), compressive positive: stress = -(love_weber's tensor) (9 components, row-major,
    z row and column zero), mean = -mean, s1 = -s2 and s2 = -s1 of love_weber, so s1 >= s2 and
    s1 is the major (most compressive) principal stress, the one that shows the load paths;
    max_shear = (s1 - s2) / 2 and angle_major (the direction of s1, degrees from +x in
    (-90, 90]; love_weber's angle_major, the direction of its s2) need no flip.
    With `sweep` (the default): s11_max = -S11MAX and s11_angle = ANGMAX of the thesis's plane
    sweep, Sec. 4.1.1 and Appendix B.3 subroutine STRESS2 (crushbed.physics.stress.plane_sweep,
    whose S11MAX is compressive negative; `sweep_mode` is its S11MAX test, the scene's
    breakage.s11_max, and the max_normal criterion tests |S11MAX|, which the flip keeps). All
    stresses are force/length (a 2-D bed).

Contacts (cell data), the lines of `Contacts.lines` (each disc-disc contact once, from the
lower-indexed disc to the other, centre to centre; a disc-wall or disc-roller contact from the
disc's centre to the contact point; a pair that meets across a periodic side as two half lines,
each from one disc's centre to the contact point on its side of the cell), every contact the
engine reports, whatever its force:
    fn (normal force, compressive positive), fs (shear force along the counter-clockwise
    tangent of the disc the line starts at), is_wall (1 for a wall contact), wall (the wall's
    index, -1 otherwise), roller (the roller's index, -1 otherwise), half (1 for each of the
    two half lines of a pair across a periodic side), disc_id (the disc the line starts at) and
    other_id (the other disc's id, -1 for a wall or a roller).
    With n the unit vector along the line from its start, and t = n rotated by +90 degrees, the
    contact's force on the start disc is -fn n + fs t (crushbed.physics.contacts), and the
    opposite on the other disc.

Walls (cell data): wall (its index in the scene), force (the bed's force on the wall,
3-vector), normal_force (its component along the wall's outward normal, compressive positive).

Rollers (cell data): roller (its index among the scene's [[roller]] tables, as the contacts'
roller), force (the bed's force on it, 3-vector) and torque (the bed's moment about its centre,
+ anticlockwise), velocity (3-vector), spin, angle (turned since the start, rad), power (what it
puts into the bed, crushbed.physics.walls.roller_power) and work (summed since the start): the
roller_<name>_ columns of history.csv.

Cell (cell data, the same on its four sides): sxx, syy, sxy (the cell's stress, contacts and
motion, compressive positive: history.csv's cell_sxx, ...), lx, ly (its sides) and periodic
(1 for a side that contacts go through).

A frame with nothing in it (the contacts before the bed touches anything) holds one VTK_POLYGON
of no points, since meshio reads no .vtu with zero cells (meshio 5.3, issue #1412): ParaView
draws nothing, meshio reads it back, and its cell data are one placeholder each (NaN, -1 for
the integer arrays), so that ParaView lists the arrays from the first frame on.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from crushbed.physics.contacts import Contacts
from crushbed.physics.stress import SWEEP_MODES, love_weber, plane_sweep
from crushbed.physics.walls import roller_power
from crushbed.sim.checkpoint import atomic
from crushbed.sim.operations import Writer
from crushbed.sim.state import Records, State
from crushbed.sim.triggers import Trigger

#: The series a VTK writer keeps, each a .pvd beside its .vtu files; walls, rollers and cell
#: only for a scene that has them.
KINDS = ("discs", "contacts", "walls", "rollers", "cell")

#: The sides of the polygon that draws a roller's rim.
ROLLER_SIDES = 64

INSTALL_HINT = "pip install 'crushbed[vtk]'"


def _meshio():
    try:
        import meshio
    except ImportError:
        raise ImportError(f"the VTK writer needs meshio: {INSTALL_HINT}") from None
    return meshio


def _xyz(p: np.ndarray) -> np.ndarray:
    """(K, 2) -> (K, 3) with z = 0."""
    p = np.asarray(p, float).reshape(-1, 2)
    return np.column_stack([p, np.zeros(len(p))])


def _flip(a: np.ndarray) -> np.ndarray:
    """-a, compressive negative to compressive positive (0, not -0, where a is 0)."""
    return 0.0 - np.asarray(a, float)


def file_name(kind: str, cycle: int) -> str:
    """discs_0012300.vtu and the like."""
    return f"{kind}_{int(cycle):07d}.vtu"


def disc_mesh(discs: dict[str, np.ndarray], records: Records, contacts: Contacts,
              sweep: bool = True, sweep_mode: str = "algebraic"):
    """The discs as a meshio.Mesh of vertices with their point data (see the module docstring).

    Args:
        discs: x, r, v, w, material as the engine gives them (State.discs).
        records: the bed's records in the same disc order (strength, generation, disc_id).
        contacts: the contact records, for the resultants and the stresses.
        sweep: add the plane sweep's S11MAX and ANGMAX (thesis 4.1.1).
        sweep_mode: the S11MAX test, "algebraic" or "absolute".
    """
    meshio = _meshio()
    x = np.asarray(discs["x"], float).reshape(-1, 2)
    r = np.asarray(discs["r"], float)
    n = len(r)
    lw = love_weber(contacts, x, r)
    force, torque = contacts.resultants(r)
    tensor = np.zeros((n, 9))
    tensor[:, 0], tensor[:, 1], tensor[:, 3], tensor[:, 4] = (
        _flip(lw.sxx), _flip(lw.sxy), _flip(lw.sxy), _flip(lw.syy))
    data = {
        "radius": r,
        "velocity": _xyz(discs["v"]),
        "spin": np.asarray(discs["w"], float),
        "material": np.asarray(discs["material"], np.int64),
        "generation": np.asarray(records.generation, np.int64),
        "disc_id": np.asarray(records.disc_id, np.int64),
        "strength": np.asarray(records.strength, float),
        "n_contacts": np.bincount(contacts.disc.astype(np.int64), minlength=n),
        "force": _xyz(force),
        "torque": torque,
        "stress": tensor,
        "mean": _flip(lw.mean),
        "s1": _flip(lw.s2),
        "s2": _flip(lw.s1),
        "max_shear": lw.max_shear,
        "angle_major": lw.angle_major,
    }
    if sweep:
        sw = plane_sweep(contacts, r, mode=sweep_mode)
        data["s11_max"] = _flip(sw.s11_max)
        data["s11_angle"] = sw.angle_max
    return meshio.Mesh(_xyz(x), [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))],
                       point_data=data)


def contact_mesh(x: np.ndarray, contacts: Contacts, disc_id: np.ndarray, n_walls: int):
    """The contacts as a meshio.Mesh of lines with their cell data (see the module docstring).

    Args:
        x: disc centres (N, 2): the lines start there, as the force network of the figures
            (`Contacts.lines`, crushbed.plot.network_segments).
        contacts: the contact records.
        disc_id: each disc's id (N,).
        n_walls: the scene's walls: a record's wall index past them is a roller's
            (crushbed.physics.contacts.Contacts).
    """
    meshio = _meshio()
    disc_id = np.asarray(disc_id, np.int64)
    rows, segments, half = contacts.lines(x)
    c = contacts.select(rows)
    bound = c.other < 0
    wall = np.where(bound & (c.wall < n_walls), c.wall, -1)
    roller = np.where(bound & (c.wall >= n_walls), c.wall - n_walls, -1)
    lines = np.arange(2 * len(c), dtype=np.int64).reshape(-1, 2)
    data = {
        "fn": np.asarray(c.fn, float),
        "fs": np.asarray(c.fs, float),
        "is_wall": (wall >= 0).astype(np.int8),
        "wall": wall.astype(np.int64),
        "roller": roller.astype(np.int64),
        "half": half.astype(np.int8),
        "disc_id": disc_id[c.disc],
        "other_id": np.where(bound, -1, disc_id[np.where(bound, 0, c.other)]),
    }
    return meshio.Mesh(_xyz(segments.reshape(-1, 2)), [("line", lines)],
                       cell_data={k: [v] for k, v in data.items()})


def wall_mesh(walls: list[tuple[np.ndarray, np.ndarray]], forces: np.ndarray,
              normal_forces: np.ndarray):
    """The walls as a meshio.Mesh of lines: wall index, the bed's force on it (3-vector) and
    its normal component (compressive positive)."""
    meshio = _meshio()
    k = len(walls)
    pts = np.array([np.stack([p0, p1]) for p0, p1 in walls], float).reshape(-1, 2)
    data = {
        "wall": np.arange(k, dtype=np.int64),
        "force": _xyz(forces),
        "normal_force": np.asarray(normal_forces, float).reshape(-1) + 0.0,
    }
    return meshio.Mesh(_xyz(pts), [("line", np.arange(2 * k, dtype=np.int64).reshape(-1, 2))],
                       cell_data={n: [v] for n, v in data.items()})


def roller_mesh(rollers: list[dict], sides: int = ROLLER_SIDES):
    """The rollers as a meshio.Mesh of polygons, each its rim as `sides` points at its radius
    from its centre, with the bed's force and moment on it (see the module docstring).

    Args:
        rollers: each roller as the engine reports it (State.rollers, BallEngine.rollers).
        sides: the polygon's points per roller.
    """
    meshio = _meshio()
    k = len(rollers)
    theta = 2.0 * np.pi * np.arange(sides) / sides
    rim = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    pts = np.array([[ro["x"], ro["y"]] + ro["radius"] * rim for ro in rollers]).reshape(-1, 2)

    def column(*keys: str) -> np.ndarray:
        return np.array([[ro[key] for key in keys] for ro in rollers], float).reshape(k, -1)

    data = {
        "roller": np.arange(k, dtype=np.int64),
        "force": _xyz(column("fx", "fy")),
        "torque": column("torque")[:, 0],
        "velocity": _xyz(column("vx", "vy")),
        "spin": column("spin")[:, 0],
        "angle": column("angle")[:, 0],
        "power": np.array([roller_power(ro) for ro in rollers], float),
        "work": column("work")[:, 0],
    }
    cells = np.arange(k * sides, dtype=np.int64).reshape(k, sides)
    return meshio.Mesh(_xyz(pts), [("polygon", cells)],
                       cell_data={n: [v] for n, v in data.items()})


def cell_mesh(cell: dict):
    """The periodic cell (BallEngine.cell) as a meshio.Mesh of its four sides, bottom, right,
    top and left, each with the cell's stress (compressive positive) and sides."""
    meshio = _meshio()
    x0, y0, lx, ly = cell["x0"], cell["y0"], cell["lx"], cell["ly"]
    pts = np.array([[x0, y0], [x0 + lx, y0], [x0 + lx, y0 + ly], [x0, y0 + ly]])
    lines = np.array([[0, 1], [1, 2], [2, 3], [3, 0]], np.int64)
    # contacts go through the bottom and top sides when y is periodic, the others with x
    periodic = np.array([cell["py"], cell["px"], cell["py"], cell["px"]], np.int8)
    data = {key: np.full(4, float(cell[key])) for key in ("sxx", "syy", "sxy", "lx", "ly")}
    data["periodic"] = periodic
    return meshio.Mesh(_xyz(pts), [("line", lines)],
                       cell_data={n: [v] for n, v in data.items()})


def _placeholder(mesh):
    """A mesh of no cells as one VTK_POLYGON of no points, which meshio reads back (it reads
    no .vtu of zero cells, issue #1412) and ParaView draws as nothing; each cell array gets
    one placeholder value, NaN (-1 for integer arrays)."""
    meshio = _meshio()
    data = {}
    for name, (v,) in mesh.cell_data.items():
        fill = -1 if np.issubdtype(v.dtype, np.integer) else np.nan
        data[name] = [np.full((1,) + v.shape[1:], fill, v.dtype)]
    return meshio.Mesh(mesh.points, [("polygon", np.zeros((1, 0), np.int64))],
                       point_data=mesh.point_data, cell_data=data)


def write_vtu(path: Path, mesh) -> Path:
    """`mesh` as `path` (.vtu, zlib-compressed binary), atomically: a reader never sees a
    half-written file. A mesh of no cells is written as `_placeholder`, uncompressed (VTK's
    own empty arrays)."""
    meshio = _meshio()
    tmp = path.with_name(path.name + ".tmp")
    empty = sum(len(block.data) for block in mesh.cells) == 0
    if empty:
        mesh = _placeholder(mesh)
    meshio.write(tmp, mesh, file_format="vtu", binary=True,
                 compression=None if empty else "zlib")
    os.replace(tmp, path)
    return path


def write_pvd(path: Path, entries: list[tuple[int, float, str]]) -> Path:
    """A ParaView time series (VTKFile type="Collection") listing `entries` (cycle, time, file
    relative to the .pvd), atomically."""
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for _, t, name in entries:
        ET.SubElement(coll, "DataSet", timestep=repr(float(t)), group="", part="0", file=name)
    tree = ET.ElementTree(root)
    ET.indent(tree)
    with atomic(path) as f:
        tree.write(f, encoding="utf-8", xml_declaration=True)
    return path


def read_pvd(path: str | Path) -> list[tuple[float, str]]:
    """The (timestep, file) entries of a .pvd, in file order."""
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


class VTK(Writer):
    """Writes ParaView files at each cycle of `trigger` (see the module docstring).

    Args:
        folder: where the .vtu files and their .pvd series go (made if missing).
        trigger: when (an int n: every n cycles, cycle 0 included; crushbed.sim.triggers).
        sweep: add the plane sweep's S11MAX and its angle to the discs (thesis 4.1.1).
        sweep_mode: the S11MAX test of the sweep ("algebraic", the thesis's revision of
            10/16/86 and the standard scene's, or "absolute").

    A run that continues in the same folder (a restart from a checkpoint, or another `run`
    call) extends the series: at its first start the writer keeps the entries of an existing
    index from before the current cycle and replaces those from the current cycle on.

    Raises:
        ImportError: meshio is not installed (pip install 'crushbed[vtk]').
    """

    needs = frozenset({"discs", "contacts", "walls", "wall_forces", "rollers", "cell"})

    def __init__(self, folder: str | Path, trigger: Trigger | int, sweep: bool = True,
                 sweep_mode: str = "algebraic") -> None:
        _meshio()
        if sweep_mode not in SWEEP_MODES:
            raise ValueError(f"sweep_mode must be one of {', '.join(SWEEP_MODES)}; "
                             f"got {sweep_mode!r}")
        if trigger is None:
            raise ValueError("the VTK writer needs a trigger: every how many cycles to write")
        super().__init__(trigger)
        self.folder = Path(folder)
        self.sweep = sweep
        self.sweep_mode = sweep_mode
        #: per kind, the (cycle, time, file) entries of its .pvd, in cycle order
        self.series: dict[str, list[tuple[int, float, str]]] = {k: [] for k in KINDS}
        self._resumed = False

    def pvd(self, kind: str) -> Path:
        """The path of the `kind` series (discs.pvd, contacts.pvd, ...)."""
        return self.folder / f"{kind}.pvd"

    def start(self, state: State) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        if not self._resumed:
            self._resumed = True
            self._resume(state.cycle)
        if self.trigger(state.cycle) and not any(
                c == state.cycle for c, _, _ in self.series["discs"]):
            self.write(state)

    def _resume(self, cycle: int) -> None:
        """Keep an existing index's entries from before `cycle` (a continued run)."""
        for kind in KINDS:
            path = self.pvd(kind)
            if not path.exists() or self.series[kind]:
                continue
            pattern = re.compile(rf"{kind}_(\d+)\.vtu")
            kept = []
            for t, name in read_pvd(path):
                m = pattern.fullmatch(name or "")
                if m and int(m.group(1)) < cycle and (self.folder / name).exists():
                    kept.append((int(m.group(1)), t, name))
            self.series[kind] = kept
            write_pvd(path, kept)

    def write(self, state: State) -> None:
        d, rec, c, walls = state.discs, state.records, state.contacts, state.walls
        meshes = {
            "discs": disc_mesh(d, rec, c, self.sweep, self.sweep_mode),
            "contacts": contact_mesh(d["x"], c, rec.disc_id, len(walls)),
        }
        if walls:
            meshes["walls"] = wall_mesh(walls, state.wall_forces, state.wall_normal_forces)
        if state.rollers:
            meshes["rollers"] = roller_mesh(state.rollers)
        if state.cell is not None:
            meshes["cell"] = cell_mesh(state.cell)
        names = {}
        for kind, mesh in meshes.items():
            names[kind] = file_name(kind, state.cycle)
            write_vtu(self.folder / names[kind], mesh)
        for kind, name in names.items():
            entries = [e for e in self.series[kind] if e[0] < state.cycle]
            entries.append((int(state.cycle), float(state.time), name))
            self.series[kind] = entries
            write_pvd(self.pvd(kind), entries)

    def files(self, kind: str = "discs") -> list[Path]:
        """The files of the `kind` series written so far, in cycle order."""
        return [self.folder / name for _, _, name in self.series[kind]]

    def kinds(self) -> list[str]:
        """The series written so far (the scene's: walls, rollers and cell only if it has
        them)."""
        return [kind for kind in KINDS if self.series[kind]]
