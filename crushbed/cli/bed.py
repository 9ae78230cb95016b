"""`crushbed bed`: write a generated bed as CSV."""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from crushbed.cli import common


def parser() -> argparse.ArgumentParser:
    b = argparse.ArgumentParser(prog="crushbed bed",
                                description="Generate a bed as BALL's AUTO does and write it as "
                                            "CSV (x,y,r). Run it with: crushbed run standard "
                                            "--bed FILE")
    b.add_argument("--seed", type=int, default=0, help="placement seed (default 0)")
    b.add_argument("--out", type=Path, required=True, help="CSV file to write")
    b.add_argument("--scene", default="standard", help="scene whose bed to generate")
    b.add_argument("--dense", type=float, default=None, metavar="FRACTION",
                   help="pack the scene's discs (bed.sizes) to this packing fraction instead "
                        "of placing them loose: the box keeps its floor and sides and its top "
                        "comes down to where the discs cover FRACTION of it (up to about 0.82 "
                        "for the standard sizes from 1,000 discs, 0.78 for the standard 100; "
                        "docs/dense-beds.md). Prints the command that runs it: the box cut "
                        "to the bed (--set box.y1=...) and the --cycles that bring the top "
                        "wall, starting on the bed, down to the compaction the scene's own "
                        "run ends at")
    b.add_argument("--discs", type=common.positive_int, default=None, metavar="N",
                   help="with --dense: N discs in the scene's size proportions, the box's "
                        "width scaled with the square root of their area (a box 30x larger "
                        "for 30x the discs)")
    return b


def main(argv: Sequence[str] | None = None) -> int:
    """`crushbed bed --out FILE [--seed N] [--scene SCENE] [--dense FRACTION [--discs N]]`;
    0 done, 2 bad input."""
    return common.guarded(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    from crushbed.scenes.scene import load_scene, write_bed_csv

    args = parser().parse_args(argv)
    if args.dense is not None:
        return _dense(args)
    if args.discs is not None:
        return common.error("--discs needs --dense (a loose bed is the scene's own: set its "
                            "bed.sizes and bed.region)")
    scene = load_scene(args.scene, {"scene.seed": args.seed})
    write_bed_csv(args.out, scene.bed)
    print(f"crushbed: wrote {scene.bed.n} discs (seed {args.seed}) to {args.out}")
    return 0


def _dense(args: argparse.Namespace) -> int:
    import numpy as np

    from crushbed.errors import SceneError
    from crushbed.model import Bed
    from crushbed.scenes.dense import pack_box
    from crushbed.scenes.scene import load_scene_config, material_index, write_bed_csv

    cfg = load_scene_config(args.scene, {"scene.seed": args.seed})
    box, bed = cfg["box"], cfg["bed"]
    if box is None:
        raise SceneError(f"{cfg['source']}: --dense packs the bed into the scene's [box], and "
                         "this scene has none")
    if bed["sizes"] is None:
        raise SceneError(f"{cfg['source']}: --dense packs the discs of bed.sizes, and this "
                         "scene's bed is " + ("a file" if bed["file"] else "a list of discs"))
    x0, y0 = box["x0"], box["y0"]
    t = time.perf_counter()
    packing = pack_box(bed["sizes"], args.dense, x0, box["x1"], y0, args.seed,
                       discs=args.discs)
    seconds = time.perf_counter() - t
    region = packing.region
    mat = material_index(bed["material"], list(cfg["materials"]))
    write_bed_csv(args.out, Bed(packing.x, packing.r, mat))
    sets = (f" --set box.x1={region[1]!r}" if args.discs is not None else "") + \
        f" --set box.y1={region[3]!r}"
    gap = region[3] - float(np.max(packing.x[:, 1] + packing.r))
    cycles, how = _cycles(cfg, packing, mat)
    print(f"crushbed: wrote {len(packing.r)} discs packed to {packing.fraction:.4f} of the box "
          f"x {x0:g}..{region[1]:.6g}, y {y0:g}..{region[3]:.6g} (seed {args.seed}, "
          f"{packing.iterations} iterations, {seconds:.2f} s, no overlap) to {args.out}; its "
          f"top wall stands on the bed, {gap:.2g} above the highest disc")
    print(f"crushbed: {how}")
    print(f"crushbed: run it with: crushbed run {args.scene} --bed {args.out}{sets}"
          + (f" --cycles {cycles}" if cycles else ""))
    return 0


def _cycles(cfg: dict, packing, material: int) -> tuple[int | None, str]:
    """The run length for the packed bed, and why: its top wall, starting on the bed, comes
    down to the compaction the scene's own run ends at (the same nominal packing fraction,
    the discs' area over the box's under the wall), which its loose bed reaches only after
    most of the run's travel (the standard's wall jams that bed near 19,000 of its 23,000
    cycles). The scene's cycles would drive the wall that much further into the packed bed.
    None, and what to set instead, when the scene's top wall is not driven down at one
    speed."""
    import numpy as np

    from crushbed.model import Material, Timestep, disc_masses
    from crushbed.scenes.checks import cycle_length

    sc, box, sizes = cfg["scene"], cfg["box"], cfg["bed"]["sizes"]
    steps = [s for s in cfg["loading"] if s["wall"] == "top"]
    if len(steps) != 1 or steps[0]["cycle"] != 0 or not steps[0]["velocity"][1] < 0:
        return None, ("the scene's top wall is not driven down at one speed from the start, "
                      "so no run length is suggested: give --cycles for the travel you want "
                      "(the wall starts on the bed)")
    mats = [Material(name=n, **m) for n, m in cfg["materials"].items()]
    mass = disc_masses(mats, packing.r, np.full(len(packing.r), material))
    dt, _ = cycle_length(mats, mass, np.full(len(packing.r), material),
                         Timestep(**cfg["timestep"]))
    speed = -steps[0]["velocity"][1]
    end = box["y1"] - speed * dt * sc["cycles"]  # where the scene's own run leaves its wall
    area = math.pi * sum(r * r * c for r, c in sizes)
    if not end > box["y0"] or area / ((box["x1"] - box["x0"]) * (end - box["y0"])) >= 1.0:
        return None, (f"the scene's own run drives its top wall to y = {end:.4g}, past its "
                      "bed: give --cycles for the travel you want (the wall starts on the bed)")
    fraction = area / ((box["x1"] - box["x0"]) * (end - box["y0"]))
    x0, x1, y0, y1 = packing.region
    per_cycle = speed * dt
    whole = f"{sc['cycles']} cycles would drive it {per_cycle * sc['cycles']:.4g}, " \
        f"{100.0 * per_cycle * sc['cycles'] / (y1 - y0):.0f} % of the bed's height, into it"
    if fraction <= packing.fraction:
        return None, (f"the scene's own {sc['cycles']}-cycle run ends at a nominal packing "
                      f"fraction of {fraction:.3f}, looser than this bed: give --cycles for the "
                      f"travel you want (the wall starts on the bed and comes down "
                      f"{per_cycle:.3g} a cycle; the scene's {whole})")
    low = y0 + float(np.pi * np.sum(packing.r**2)) / (fraction * (x1 - x0))
    every = sc["sample_interval"]
    cycles = max(every, math.ceil((y1 - low) / per_cycle / every) * every)
    return cycles, (
        f"--cycles {cycles} brings the top wall, at {speed:g} a unit of time, down "
        f"{per_cycle * cycles:.4g} to y = {y1 - per_cycle * cycles:.5g}: the nominal packing "
        f"fraction {fraction:.3f} at which the scene's own {sc['cycles']}-cycle run ends (its "
        f"{whole})")

if __name__ == "__main__":
    sys.exit(main())
