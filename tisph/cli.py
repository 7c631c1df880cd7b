"""Command line: `tisph run SCENE ...`, `tisph scenes`, `tisph validate` and `tisph sweep SPEC.toml` (the
console script of pyproject.toml [project.scripts]), the same as `python -m tisph ...` (tisph/__main__.py);
`tisph --version`. main() returns the exit code, which both entry points exit with."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tisph._version import __version__
from tisph.app.options import RESUMABLE
from tisph.model.params import InputError, parse_assignments
from tisph.scenes import SCENES
from tisph.scenes.presets import presets_table


class ArgumentParser(argparse.ArgumentParser):
    def error(self, message):  # one line and exit code 2, like every other input error
        print(f"error: {message}", file=sys.stderr)
        sys.exit(2)


def add_run_arguments(p: argparse.ArgumentParser):
    p.add_argument("--dim", type=int, default=None, help="2 (the paper's x-z plane, default) or 3")
    p.add_argument("--res", default=None,  # a string: prepare() parses it and names the scene's unit if it is bad
                   help="particles per reference length (per R for drop scenes), e.g. 10 or 12.5")
    p.add_argument("--t-end", type=float, default=None, help="end time (in units of 1/G)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene parameter (repeatable)")
    p.add_argument("--arch", default=None, help="Taichi backend: cpu (default), cuda, vulkan or metal")
    p.add_argument("--precision", default=None,
                   help="f64 (default; f32 on vulkan and metal, which run f32 only) or f32")
    p.add_argument("--max-steps", type=int, default=None, help="stop after this many steps")
    p.add_argument("--out", default=None, help="output directory (default runs/SCENE-Dd)")
    p.add_argument("--output-interval", type=float, default=None, help="time between diagnostics rows")
    p.add_argument("--no-render", action="store_true", help="write no pictures (no final.png, frames or movie)")
    p.add_argument("--frames", type=int, default=0, metavar="N",
                   help="N frames evenly over [0, t_end]: frames/*.png and movie.mp4 (default 0: only final.png)")
    p.add_argument("--vtk", action="store_true", help="with --frames: also vtk/*.vtp and particles.pvd (ParaView)")
    p.add_argument("--gif", action="store_true", help="with --frames: also movie.gif")
    p.add_argument("--live", default=None, metavar="FILE",
                   help="TOML file of live parameters (e.g. Ca = 0.3), re-read every 10 steps while running")
    p.add_argument("--gui", action="store_true",
                   help="live window (2D; 3D needs a Vulkan device): Gamma colours, D(t) trace, sliders for the live "
                        "parameters; SPACE pause, r restart, s screenshot, m record a movie, 1/2/3 presets, ESC quit")
    p.add_argument("--gui-frames", type=int, default=None, metavar="N",
                   help="with --gui: close the window after N frames, saving the last as OUT/window.png")
    p.add_argument("--arrows", action="store_true", help="velocity arrows on the frames")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--checkpoint-every", type=int, default=None, metavar="N",
                   help="write OUT/checkpoint.npz every N steps (and at the end); SIGINT/SIGTERM always write one")
    p.add_argument("--checkpoint-seconds", type=float, default=None, metavar="S",
                   help="write OUT/checkpoint.npz every S seconds of wall clock (and at the end)")
    p.add_argument("--resume", default=None, metavar="DIR",
                   help="continue the run saved in DIR (its settings; a new --t-end allowed), writing on into DIR")


def check_resume_arguments(args, parser: argparse.ArgumentParser):
    """--resume continues with the saved settings: no run option but options.RESUMABLE may be given again."""
    for action in parser._actions:
        dest = action.dest
        if dest in (*RESUMABLE, "resume", "help") or not getattr(args, dest, None):
            continue
        flag = action.option_strings[0] if action.option_strings else dest.upper()
        raise InputError(f"--resume {args.resume}: {flag} cannot be given, the run continues with its saved "
                         f"settings (allowed: {', '.join('--' + k.replace('_', '-') for k in RESUMABLE)})")


def scenes_table() -> str:
    lines = []
    for scene in SCENES.values():
        lines.append(f"{scene.name}: {scene.help}")
        lines.append(f"  --dim {'|'.join(map(str, scene.dims))}, --res default {scene.default_res} per "
                     f"{scene.reference_length}, --t-end default {scene.default_t_end:g}")
        for p in scene.params.params:
            live = " [live]" if p.live else ""
            lines.append(f"  {p.name:<20} = {str(p.default):<8} [{p.unit}] {p.allowed()}: {p.help}{live}")
    lines += ["", "presets (--preset NAME):", presets_table()]
    return "\n".join(lines)


def program_name() -> str:
    """How the user started the launcher, for usage lines: `tisph` (the console script) or `python -m tisph`."""
    return "tisph" if Path(sys.argv[0]).name == "tisph" else "python -m tisph"


def main(argv=None) -> int:
    parser = ArgumentParser(prog=program_name(), description="Multiphase SPH drops in shear flow (Taichi)")
    parser.add_argument("--version", action="version", version=f"tisph {__version__}")  # prints it, exit 0
    sub = parser.add_subparsers(dest="command", required=True, parser_class=ArgumentParser)
    run_p = sub.add_parser("run", help="run a scene")
    run_p.add_argument("scene", nargs="?", default=None, help="scene name (see `scenes`; optional with --preset)")
    run_p.add_argument("--preset", default=None, help="one of the paper's cases (see `scenes`), e.g. fig2-surfactant")
    add_run_arguments(run_p)
    sub.add_parser("scenes", help="list scenes and their parameters")
    val_p = sub.add_parser("validate", help="the validation table: every case against its exact value and bound")
    val_p.add_argument("--quick", action="store_true", help="coarse, short runs (a few minutes on two cores)")
    val_p.add_argument("--only", default=None, metavar="CASE[,CASE]", help="run these rows only")
    val_p.add_argument("--out", default="runs/validate", help="writes validate.json, validate.md and runs/ here")
    val_p.add_argument("--jobs", type=int, default=2, help="runs at a time (each on one thread when > 1)")
    val_p.add_argument("--reuse", action="store_true",
                       help="take a finished run of exactly the same case from OUT/runs instead of running it "
                            "again (only valid if the code has not changed since)")
    sweep_p = sub.add_parser("sweep", help="a parameter map: every case of a TOML spec as a run directory")
    sweep_p.add_argument("spec", help="TOML file: preset or scene, [set], [derive], [axes] (docs/sweeps.md)")
    sweep_p.add_argument("--out", default=None, help="writes cases/, sweep.csv, sweep.json and map.png here "
                                                     "(default runs/sweep-SPEC_STEM, plus -resR/-tT when given)")
    sweep_p.add_argument("--res", type=float, default=None, metavar="R",
                         help="every case at this resolution instead of the spec's res")
    sweep_p.add_argument("--t-end", type=float, default=None, metavar="T",
                         help="every case to this end time instead of the spec's t_end")
    sweep_p.add_argument("--arch", default=None, metavar="ARCH",
                         help="every case on this backend instead of the spec's arch (e.g. cpu for a GPU spec)")
    sweep_p.add_argument("--workers", type=int, default=None, metavar="N",
                         help="cases at a time on this machine (default 1)")
    sweep_p.add_argument("--threads-per-case", type=int, default=1, metavar="N",
                         help="Taichi CPU threads per case (default 1)")
    sweep_p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                         help="run the cases on this Dask cluster, e.g. tcp://host:8786 (pip install -e '.[cluster]')")
    sweep_p.add_argument("--checkpoint-seconds", type=float, default=60.0, metavar="S",
                         help="each case writes a checkpoint every S seconds of wall clock (default 60)")
    sweep_p.add_argument("--map-only", action="store_true",
                         help="rewrite sweep.csv, sweep.json and map.png from the case folders; run nothing")
    args = parser.parse_args(argv)
    if args.command == "sweep":
        from tisph.studies.sweep import sweep

        try:
            return sweep(args.spec, args.out, args.workers, args.threads_per_case, args.scheduler,
                         args.checkpoint_seconds, args.map_only, args.res, args.t_end, args.arch)
        except InputError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
    if args.command == "scenes":
        print(scenes_table())
        return 0
    if args.command == "validate":
        from tisph.studies.validate import validate

        try:
            return validate(args.quick, args.only, args.out, args.jobs, args.reuse)
        except InputError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
    from tisph.app.run import RunRequest, run

    try:
        overrides = parse_assignments(args.set)
        if args.resume:
            check_resume_arguments(args, run_p)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    req = RunRequest(scene=args.scene, preset=args.preset, dim=2 if args.dim is None else args.dim, res=args.res,
                     t_end=args.t_end, overrides=overrides, arch=args.arch or "cpu", precision=args.precision,
                     max_steps=args.max_steps, out=args.out, output_interval=args.output_interval,
                     render=not args.no_render, quiet=args.quiet, frames=args.frames, vtk=args.vtk, gif=args.gif,
                     arrows=args.arrows, live=args.live, gui=args.gui, gui_frames=args.gui_frames,
                     checkpoint_every=args.checkpoint_every, checkpoint_seconds=args.checkpoint_seconds,
                     resume=args.resume)
    window = None
    if args.gui:
        from tisph.windows.session import interactive as window
    code, _ = run(req, window)
    return code
