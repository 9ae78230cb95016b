"""`crushbed run`: run a scene and write its outputs and figures."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Sequence
from pathlib import Path

from crushbed.cli import common
from crushbed.engines import ENGINES
from crushbed.errors import SceneError
from crushbed.physics.failure import CRITERIA


def parser() -> argparse.ArgumentParser:
    r = argparse.ArgumentParser(
        prog="crushbed run",
        description="Run a scene and write history.csv, events.csv, psd.csv (the size "
                    "distribution), run.json (the whole scene that ran, every output), the "
                    "final bed, checkpoints and figures into a new folder runs/<scene>-<n>, "
                    "or --out. SCENE is a packaged scene (standard, periodic, roller_across, "
                    "pinch_rolls) or a .toml file (see docs/scene-format.md).",
    )
    r.add_argument("scene", help="a packaged scene's name or a path to a scene .toml file")
    r.add_argument("--out", type=Path, default=None,
                   help="output folder (default: a new runs/<scene name>-<n>); one that holds "
                        "a run is refused, unless --overwrite, or --restart from one of its own "
                        "checkpoints, which continues that run in place")
    r.add_argument("--overwrite", action="store_true",
                   help="replace the run an existing --out holds")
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
                   help="override any scene key, e.g. --set damping.contact=0.3 or --set "
                        "'loading.0.velocity=[0.0, -1.0]' (values as in TOML; repeatable)")
    r.add_argument("--vtk", type=int, default=None, metavar="N",
                   help="write ParaView files every N cycles into OUT/vtk (docs/vtk.md)")
    r.add_argument("--no-figures", action="store_true", help="skip the figures")
    r.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    return r


def main(argv: Sequence[str] | None = None) -> int:
    """`crushbed run SCENE [options]`; 0 done, 2 bad input, 3 the run was stopped."""
    return common.guarded(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    return run(parser().parse_args(argv))


def build_scene(args: argparse.Namespace):
    """The scene a `crushbed run` command line asks for."""
    from crushbed.scenes.scene import load_scene

    overrides = common.parse_overrides(args.set)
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


def output_folder(args: argparse.Namespace, scene) -> tuple[Path, bool]:
    """Where this run writes, and whether it continues its own run in place.

    Without --out a new folder runs/<scene name>-<n>, so no two runs share one. An --out that
    holds a run is refused, unless --overwrite clears it or the run continues there from one of
    the folder's own checkpoints (a restart in place)."""
    from crushbed.sim import run_folder

    if args.out is None:
        return run_folder.new_folder(Path("runs"), scene.name), False
    out = args.out
    if not run_folder.holds_run(out):
        return out, False
    if args.restart is not None and run_folder.own_checkpoint(out, args.restart):
        return out, True  # a restart in place: nothing of the run is lost (set_aside)
    if args.overwrite:
        if args.restart is not None and out.resolve() in Path(args.restart).resolve().parents:
            raise SceneError(f"--overwrite would delete the checkpoint {args.restart} it "
                             f"restarts from (it is in {out}): choose another --out")
        run_folder.clear(out)
        return out, False
    said = run_folder.status(out)
    raise SceneError(f"output folder {out} holds a run already"
                     + (f" ({said.split(':')[0]})" if said else "")
                     + ": choose another --out, or add --overwrite to replace it")


def run(args: argparse.Namespace) -> int:
    from crushbed import cache
    from crushbed.engines import COMPILE_SECONDS, warm_up
    from crushbed.sim import run_folder
    from crushbed.sim.loads import summary
    from crushbed.sim.simulation import Simulation

    scene = build_scene(args)
    rank = common.mpi_rank()
    if rank > 0:
        # under mpirun every rank runs the same loop with the same operations (their stops
        # and reads are collective); rank 0 alone writes the outputs and speaks, the others
        # write into a scratch folder and say nothing
        import os
        import tempfile

        scratch = tempfile.TemporaryDirectory(prefix=f"crushbed-rank{rank}-")
        out, in_place = Path(scratch.name) / "out", False
        sys.stdout = sys.stderr = open(os.devnull, "w")  # noqa: SIM115
    else:
        out, in_place = output_folder(args, scene)
    figures = not args.no_figures
    try:
        if args.restart is not None:
            sim = Simulation.from_checkpoint(args.restart, scene, out=out, figures=figures,
                                             progress=not args.quiet, engine=args.engine)
            cycles = (args.cycles if args.cycles is not None
                      else max(scene.cycles - sim.cycle, 0))
        else:
            sim = Simulation(scene, out=out, progress=not args.quiet, figures=figures)
            cycles = scene.cycles
    except BaseException:
        if args.out is None and rank == 0 and not any(out.iterdir()):
            out.rmdir()  # the folder made for this run, which never started
        raise
    aside = run_folder.set_aside(out, sim.cycle, len(sim.rows)) if in_place else None
    for w in sim.scene_warnings:
        print(f"crushbed: warning: {w}", file=sys.stderr)
    if args.vtk is not None:
        from crushbed.sim.vtk import VTK
        sim.operations.writers.append(VTK(out / "vtk", trigger=args.vtk,
                                          sweep_mode=scene.breakage.s11_max))
    if not args.quiet:
        if aside is not None:
            print(f"crushbed: continuing the run in {out} from cycle {sim.cycle}; its outputs "
                  f"and checkpoints past that cycle are in {aside} (a vtk/ series goes on in "
                  "place, its frames past that cycle written anew)")
        warm_up(scene, sim.engine.name, announce=lambda: print(
            f"crushbed: compiling the engine once (about {COMPILE_SECONDS} s; later runs load "
            f"it from {cache.folder()}) ...", flush=True))
        choice = sim.loading_choice
        loading = (f" on the {choice['used']} platen (platen.mode auto)"
                   if choice and choice["used"] == "spring" else "")
        print(f"crushbed: {scene.name}, engine {sim.engine.name}{loading}, {sim.engine.n} "
              f"discs, dt = {sim.engine.dt:.4g}, {cycles} cycles -> {out}", flush=True)
    sim.run(cycles)
    for w in sim.run_warnings():
        print(f"crushbed: warning: {w}", file=sys.stderr)
    if not args.quiet:
        print(f"crushbed: done in {sim.wall_seconds:.2f} s: cycle {sim.cycle}, "
              f"{summary(scene, sim.rows[-1])}, {sim.engine.n} discs ({sim.n_broken} broken); "
              f"outputs in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
