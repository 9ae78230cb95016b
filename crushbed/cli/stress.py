"""`crushbed stress`: the stresses in one disc from its contact list (thesis Table 5.1)."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from crushbed.cli import common
from crushbed.errors import SceneError


def parser() -> argparse.ArgumentParser:
    s = argparse.ArgumentParser(
        prog="crushbed stress",
        description="Read one disc's contacts from a CSV with columns beta,fn,fs (beta in "
                    "degrees from +x to the contact point; fn compressive positive; fs along "
                    "the disc's counter-clockwise tangent) and print the plane sweep "
                    "(S11MAX..., ANGMAX), the rotated sweep and the Love-Weber tensor.",
    )
    s.add_argument("contacts", type=Path, help="CSV file with header beta,fn,fs")
    s.add_argument("--radius", type=float, required=True, help="disc radius, length")
    s.add_argument("--mode", choices=("algebraic", "absolute"), default="algebraic",
                   help="how S11MAX is chosen (thesis listing, revision of 10/16/86)")
    s.add_argument("--json", action="store_true", help="print JSON")
    return s


def main(argv: Sequence[str] | None = None) -> int:
    """`crushbed stress CONTACTS.csv --radius R [--mode M] [--json]`; 0 done, 2 bad input."""
    return common.guarded(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    from crushbed.physics.stress import stress_report
    from crushbed.sim.history import read_csv

    args = parser().parse_args(argv)
    if not args.radius > 0:
        raise SceneError(f"--radius must be positive, got {args.radius}")
    table = read_csv(args.contacts)
    missing = [c for c in ("beta", "fn", "fs") if c not in table]
    if missing:
        raise SceneError(f"{args.contacts}: missing column(s) {missing}; the header must be "
                         "beta,fn,fs")
    rep = stress_report(table["beta"], table["fn"], table["fs"], args.radius, mode=args.mode)
    if args.json:
        print(json.dumps(rep, indent=2))
        return 0
    print(f"disc of radius {args.radius}, {len(table['beta'])} contacts, S11MAX mode {args.mode}")
    print(f"{'alpha':>6} {'S11':>12} {'S12':>12} {'S21':>12} {'S22':>12}")
    for row in rep["sweep"]:
        print(f"{row['angle']:6.1f} {row['s11']:12.4g} {row['s12']:12.4g} {row['s21']:12.4g} "
              f"{row['s22']:12.4g}")
    print(f"S11MAX = {rep['s11_max']:.4g} at ANGMAX = {rep['angle_max']:.1f} deg "
          f"(S22MAX = {rep['s22_max']:.4g}); |S11MAX - S22MAX| = "
          f"{rep['max_shear_criterion']:.4g}")
    ro = rep["rotated"]
    print(f"rotated frame: largest normal traction {ro['normal_max']:.4g} on the plane at "
          f"{ro['angle_normal_max']:.1f} deg; largest |shear| {ro['shear_abs_max']:.4g} at "
          f"{ro['angle_shear_abs_max']:.1f} deg")
    lw, pr = rep["love_weber"], rep["principal"]
    print(f"Love-Weber: sxx = {lw['sxx']:.4g}, syy = {lw['syy']:.4g}, sxy = {lw['sxy']:.4g}; "
          f"principal s1 = {pr['s1']:.4g}, s2 = {pr['s2']:.4g}, max shear = "
          f"{pr['max_shear']:.4g}, major axis at {pr['angle_major']:.1f} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
