"""The `crushbed` command line.

    crushbed run standard                      the thesis's standard scene (Appendix C)
    crushbed run my_scene.toml --out runs/x    any scene file
    crushbed bed --seed 3 --out bed.csv        write the standard bed
    crushbed stress contacts.csv --radius 15   one disc's stresses from its contacts (Table 5.1)
    crushbed compare standard --seeds 3        engines against the reference: speed vs accuracy
    crushbed stability --engine ball           where each engine stays physical
    crushbed demo                              an animation of the standard bed being crushed
    crushbed study friction --seeds 10         a thesis study over many packings
    crushbed figures                           every thesis figure into docs/figures/
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

from crushbed.engines import ENGINES
from crushbed.errors import SceneError, SimulationError
from crushbed.physics.failure import CRITERIA

DESCRIPTION = """\
crushbed simulates a two-dimensional bed of discs crushed between walls, with the discs
breaking (after G. J. Drlik, MIT 1987, who added breakage to Cundall's program BALL).

Start with:   crushbed demo            (an animation, runs/demo/demo.gif)
then:         crushbed run standard --out runs/standard
and look at runs/standard/force_curve.png and runs/standard/bed_final.png.
"""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="crushbed", description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    r = sub.add_parser(
        "run", help="run a scene (the standard thesis scene, or a TOML scene file)",
        description="Run a scene and write history.csv, events.csv, run.json, the final bed "
                    "and figures into --out. SCENE is 'standard' or a .toml file "
                    "(see docs/scene-format.md).",
    )
    r.add_argument("scene", help="'standard' or a path to a scene .toml file")
    r.add_argument("--out", type=Path, default=None,
                   help="output folder (default: runs/<scene name>)")
    r.add_argument("--engine", choices=ENGINES, default=None, help="simulation engine")
    r.add_argument("--seed", type=int, default=None,
                   help="seed of the generated bed (and of random strengths)")
    r.add_argument("--cycles", type=int, default=None, help="number of cycles to run")
    r.add_argument("--friction", type=float, default=None,
                   help="friction coefficient of every material (thesis: 0.05 low, 1.0 high)")
    r.add_argument("--criterion", choices=CRITERIA, default=None, help="failure criterion")
    r.add_argument("--strength", type=float, default=None,
                   help="strength in the criterion's unit (thesis: sigma_yp = 3.0e7)")
    r.add_argument("--no-breakage", action="store_true", help="run without breakage")
    r.add_argument("--bed", type=Path, default=None,
                   help="run this bed (CSV with header x,y,r) instead of generating one")
    r.add_argument("--restart", type=Path, default=None,
                   help="continue from a checkpoint (runs/.../checkpoints/cycle_NNNNNNN)")
    r.add_argument("--checkpoint-every", type=int, default=None, metavar="N",
                   help="write a checkpoint every N cycles")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override any scene key, e.g. --set damping.contact=0.3 (repeatable)")
    r.add_argument("--vtk", type=int, default=None, metavar="N",
                   help="write ParaView files every N cycles into OUT/vtk (docs/vtk.md)")
    r.add_argument("--no-figures", action="store_true", help="skip the figures")
    r.add_argument("--quiet", action="store_true", help="no progress bar or summary")

    b = sub.add_parser("bed", help="write the standard bed (or a scene's bed) as CSV",
                       description="Generate a bed as BALL's AUTO does and write it as CSV "
                                   "(x,y,r). Run it with: crushbed run standard --bed FILE")
    b.add_argument("--seed", type=int, default=0, help="placement seed (default 0)")
    b.add_argument("--out", type=Path, required=True, help="CSV file to write")
    b.add_argument("--scene", default="standard", help="scene whose bed to generate")

    s = sub.add_parser(
        "stress", help="stresses in one disc from its contact list (thesis Table 5.1)",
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
    for name, (_, text) in DELEGATED.items():
        sub.add_parser(name, help=text, add_help=False)
    return p


# Subcommands with their own argument parsers, in their own modules.
DELEGATED = {
    "compare": ("crushbed.analysis.compare",
                "run one scene on several engine configurations and chart speed against "
                "accuracy"),
    "stability": ("crushbed.analysis.stability", "map where each engine stays physical (timestep, "
                                        "stiffness, mass ratio, wall speed)"),
    "demo": ("crushbed.analysis.demo",
             "the first thing to run: an animation of the standard bed being crushed, with "
             "the force curve growing beside it"),
    "study": ("crushbed.studies", "re-run one of the thesis's Chapter 5 studies over many "
                                  "packings (crushbed study --help lists them)"),
    "figures": ("crushbed.studies.figures", "regenerate every thesis figure (SPEC 9) into "
                                    "docs/figures/"),
}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in DELEGATED:
        import importlib

        module = importlib.import_module(DELEGATED[argv[0]][0])
        try:
            return int(module.main(argv[1:]) or 0)
        except (SceneError, FileNotFoundError, ValueError) as exc:
            print(f"crushbed: error: {exc}", file=sys.stderr)
            return 2
    p = _parser()
    args = p.parse_args(argv)
    if args.command is None:
        p.print_help()
        return 0
    try:
        if args.command == "run":
            return _run(args)
        if args.command == "bed":
            return _bed(args)
        if args.command == "stress":
            return _stress(args)
    except (SceneError, FileNotFoundError, ValueError) as exc:
        print(f"crushbed: error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"crushbed: the run stopped: {exc}", file=sys.stderr)
        return 3
    return 0


def _parse_value(text: str):
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    return text


def build_scene(args: argparse.Namespace):
    """The scene a `crushbed run` command line asks for."""
    from crushbed.build.scene import load_scene

    overrides = {}
    for item in args.set:
        if "=" not in item:
            raise SceneError(f"--set needs KEY=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        overrides[key.strip()] = _parse_value(value.strip())
    if args.seed is not None:
        overrides["scene.seed"] = args.seed
    if args.cycles is not None:
        overrides["scene.cycles"] = args.cycles
    if args.criterion is not None:
        overrides["breakage.criterion"] = args.criterion
    if args.strength is not None:
        overrides["breakage.strength.value"] = args.strength
    if args.no_breakage:
        overrides["breakage.enabled"] = False
    if args.engine is not None:
        overrides["scene.engine"] = args.engine
    if args.checkpoint_every is not None:
        overrides["scene.checkpoint_interval"] = args.checkpoint_every
    if args.bed is not None:
        # swap the generated bed for the file; the scene checks it against the walls
        overrides.update({"bed.region": None, "bed.sizes": None, "bed.discs": None,
                          "bed.file": str(args.bed.resolve())})
    scene = load_scene(args.scene, overrides)
    if args.friction is not None:
        scene.materials = [dataclasses.replace(m, friction=args.friction)
                           for m in scene.materials]
    return scene


def _run(args: argparse.Namespace) -> int:
    from crushbed.engines import warm_up
    from crushbed.sim.simulation import Simulation
    from crushbed.sim.writers import Figures

    scene = build_scene(args)
    out = args.out or Path("runs") / scene.name
    if args.restart is not None:
        sim = Simulation.from_checkpoint(args.restart, scene, out=out,
                                         progress=not args.quiet, engine=args.engine)
        cycles = args.cycles if args.cycles is not None else max(scene.cycles - sim.cycle, 0)
    else:
        sim = Simulation(scene, out=out, progress=not args.quiet)
        cycles = scene.cycles
    if not args.no_figures:
        sim.operations.writers.append(Figures(scene, sim.history_writer, out))
    if args.vtk is not None:
        from crushbed.sim.vtk import VTK
        sim.operations.writers.append(VTK(out / "vtk", trigger=args.vtk))
    if not args.quiet:
        t = time.perf_counter()
        warm_up(scene, sim.engine.name)
        warm = time.perf_counter() - t
        if warm > 2.0:
            print(f"crushbed: compiled the engine in {warm:.0f} s (cached: later runs skip it)")
        print(f"crushbed: {scene.name}, engine {sim.engine.name}, {sim.engine.n} discs, "
              f"dt = {sim.engine.dt:.4g}, {cycles} cycles -> {out}")
    sim.run(cycles)
    for w in sim.engine.warnings:
        print(f"crushbed: warning: {w}", file=sys.stderr)
    if not args.quiet:
        h = sim.history()
        print(f"crushbed: done in {sim.wall_seconds:.2f} s: cycle {sim.cycle}, "
              f"top-wall force {h['top_force'][-1] + 0.0:.3g}, {sim.engine.n} discs "
              f"({sim.n_broken} broken); outputs in {out}")
    return 0


def _bed(args: argparse.Namespace) -> int:
    from crushbed.build.scene import load_scene, write_bed_csv

    scene = load_scene(args.scene, {"scene.seed": args.seed})
    write_bed_csv(args.out, scene.bed)
    print(f"crushbed: wrote {scene.bed.n} discs (seed {args.seed}) to {args.out}")
    return 0


def _stress(args: argparse.Namespace) -> int:
    from crushbed.physics.stress import stress_report
    from crushbed.sim.history import read_csv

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
