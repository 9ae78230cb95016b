"""`crushbed bed`: write a generated bed as CSV."""

from __future__ import annotations

import argparse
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
                        "docs/dense-beds.md). Prints the --set box.y1=... to run it with")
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
    from crushbed.build.scene import load_scene, write_bed_csv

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
    from crushbed.build.dense import pack_box
    from crushbed.build.scene import load_scene_config, material_index, write_bed_csv
    from crushbed.errors import SceneError
    from crushbed.model import Bed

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
    print(f"crushbed: wrote {len(packing.r)} discs packed to {packing.fraction:.4f} of the box "
          f"x {x0:g}..{region[1]:.6g}, y {y0:g}..{region[3]:.6g} (seed {args.seed}, "
          f"{packing.iterations} iterations, {seconds:.2f} s, no overlap) to {args.out}; run "
          f"it with: crushbed run {args.scene} --bed {args.out}{sets}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
