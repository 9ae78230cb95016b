"""ParaView files of a run: the discs, the contact forces and the walls at chosen cycles.

`VTK` is a writer (crushbed.sim.operations): at each cycle of its trigger it writes three VTK
unstructured-grid files into its folder,

    discs_CCCCCCC.vtu      one point (VTK_VERTEX cell) per disc, with the disc's data
    contacts_CCCCCCC.vtu   one line (VTK_LINE cell) per physical contact, with its forces
    walls_CCCCCCC.vtu      one line per wall, with the bed's force on it

(CCCCCCC: the cycle, zero-padded to 7 digits), and after each snapshot rewrites three time
series, discs.pvd, contacts.pvd and walls.pvd, whose timesteps are the simulated time. ParaView
opens a .pvd and plays the run; docs/vtk.md says how to look at it. The .vtu files are written
by meshio (an optional dependency: pip install 'crushbed[vtk]'); the .pvd index is a small XML
file rewritten atomically (a temporary file, then os.replace), and so is each .vtu, so a run
stopped at any point leaves indexes that list exactly the files written before it stopped.

Discs (point data):
    radius; velocity (3-vector, z = 0); spin (rad/time); material (index into the scene's
    materials); generation (0: an original disc, k: a fragment of generation k); disc_id (ids
    only grow, a fragment gets a new one); strength (the criterion's unit); n_contacts.
    The traction (Love-Weber) average stress of the disc, thesis Appendix A (eqs. A1-A7;
    crushbed.physics.stress.love_weber): stress (the tensor, 9 components, row-major, z row
    and column zero), s1 >= s2 (principal stresses; compressive is negative, so s2 is the most
    compressive, the major principal stress of a crushed disc), max_shear = (s1 - s2) / 2 and
    angle_major (direction of s2, degrees from +x in (-90, 90]).
    With `sweep` (the default): s11_max and s11_angle, the S11MAX and ANGMAX of the thesis's
    plane sweep, Sec. 4.1.1 and Appendix B.3 subroutine STRESS2
    (crushbed.physics.stress.plane_sweep; `sweep_mode` is its S11MAX test, the scene's
    breakage.s11_max). All stresses are force/length (a 2-D bed).

Contacts (cell data), one line per row of `Contacts.unique()` (each disc-disc contact once,
from the lower-indexed disc to the other, centre to centre; a disc-wall contact from the disc's
centre to the contact point), every contact the engine reports, whatever its force:
    fn (normal force, compressive positive), fs (shear force along the counter-clockwise
    tangent of the disc the line starts at), is_wall (1 for a wall contact), wall (the wall's
    index, -1 for disc-disc), disc_id and other_id (the discs' ids; other_id -1 for a wall).
    With n the unit vector along the line from its start, and t = n rotated by +90 degrees, the
    contact's force on the start disc is -fn n + fs t (crushbed.physics.contacts).

Walls (cell data): wall (its index in the scene), force (the bed's force on the wall,
3-vector), normal_force (its component along the wall's outward normal, compressive positive).

A frame with no contacts is an empty, valid file (ParaView shows nothing); note that meshio 5.3
cannot read an empty .vtu back (meshio issue #1412).
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from crushbed.physics.contacts import Contacts
from crushbed.physics.stress import SWEEP_MODES, love_weber, plane_sweep
from crushbed.sim.checkpoint import atomic
from crushbed.sim.operations import Writer
from crushbed.sim.state import Records, State
from crushbed.sim.triggers import Trigger

#: The three series a VTK writer keeps, each a .pvd beside its .vtu files.
KINDS = ("discs", "contacts", "walls")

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


def file_name(kind: str, cycle: int) -> str:
    """discs_0012300.vtu and the like."""
    return f"{kind}_{int(cycle):07d}.vtu"


def disc_mesh(discs: dict[str, np.ndarray], records: Records, contacts: Contacts,
              sweep: bool = True, sweep_mode: str = "algebraic"):
    """The discs as a meshio.Mesh of vertices with their point data (see the module docstring).

    Args:
        discs: x, r, v, w, material as the engine gives them (State.discs).
        records: the bed's records in the same disc order (strength, generation, disc_id).
        contacts: the contact records, for the stresses.
        sweep: add the plane sweep's S11MAX and ANGMAX (thesis 4.1.1).
        sweep_mode: the S11MAX test, "algebraic" or "absolute".
    """
    meshio = _meshio()
    x = np.asarray(discs["x"], float).reshape(-1, 2)
    r = np.asarray(discs["r"], float)
    n = len(r)
    lw = love_weber(contacts, x, r)
    tensor = np.zeros((n, 9))
    tensor[:, 0], tensor[:, 1], tensor[:, 3], tensor[:, 4] = lw.sxx, lw.sxy, lw.sxy, lw.syy
    data = {
        "radius": r,
        "velocity": _xyz(discs["v"]),
        "spin": np.asarray(discs["w"], float),
        "material": np.asarray(discs["material"], np.int64),
        "generation": np.asarray(records.generation, np.int64),
        "disc_id": np.asarray(records.disc_id, np.int64),
        "strength": np.asarray(records.strength, float),
        "n_contacts": np.bincount(contacts.disc.astype(np.int64), minlength=n),
        "stress": tensor,
        "s1": lw.s1,
        "s2": lw.s2,
        "max_shear": lw.max_shear,
        "angle_major": lw.angle_major,
    }
    if sweep:
        sw = plane_sweep(contacts, r, mode=sweep_mode)
        data["s11_max"] = sw.s11_max
        data["s11_angle"] = sw.angle_max
    return meshio.Mesh(_xyz(x), [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))],
                       point_data=data)


def contact_mesh(x: np.ndarray, contacts: Contacts, disc_id: np.ndarray):
    """The contacts as a meshio.Mesh of lines with their cell data (see the module docstring).

    Args:
        x: disc centres (N, 2): the lines start (and disc-disc lines end) there, as the force
            network of the figures (crushbed.plot.network_segments).
        contacts: the contact records; each physical contact is drawn once (`unique()`).
        disc_id: each disc's id (N,).
    """
    meshio = _meshio()
    x = np.asarray(x, float).reshape(-1, 2)
    disc_id = np.asarray(disc_id, np.int64)
    c = contacts.select(contacts.unique())
    wall = c.other < 0
    other = np.where(wall, 0, c.other)
    end = np.where(wall[:, None], c.point, x[other])
    pts = np.stack([x[c.disc], end], axis=1).reshape(-1, 2)
    lines = np.arange(2 * len(c), dtype=np.int64).reshape(-1, 2)
    data = {
        "fn": np.asarray(c.fn, float),
        "fs": np.asarray(c.fs, float),
        "is_wall": wall.astype(np.int8),
        "wall": c.wall.astype(np.int64),
        "disc_id": disc_id[c.disc],
        "other_id": np.where(wall, -1, disc_id[other]),
    }
    return meshio.Mesh(_xyz(pts), [("line", lines)],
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


def write_vtu(path: Path, mesh) -> Path:
    """`mesh` as `path` (.vtu, zlib-compressed binary), atomically: a reader never sees a
    half-written file. An empty mesh is written uncompressed (VTK's own empty arrays)."""
    meshio = _meshio()
    tmp = path.with_name(path.name + ".tmp")
    empty = len(mesh.points) == 0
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
        folder: where the .vtu files and the discs/contacts/walls .pvd series go (made if
            missing).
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

    needs = frozenset({"discs", "contacts", "walls", "wall_forces"})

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
        """The path of the `kind` series (discs.pvd, contacts.pvd, walls.pvd)."""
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
        d, rec, c = state.discs, state.records, state.contacts
        meshes = {
            "discs": disc_mesh(d, rec, c, self.sweep, self.sweep_mode),
            "contacts": contact_mesh(d["x"], c, rec.disc_id),
            "walls": wall_mesh(state.walls, state.wall_forces, state.wall_normal_forces),
        }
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
