"""What the demos share: their command line, running one case, side-by-side movies and time-series plots.

Every demo takes --out (default renders/<demo name>/), --arch, --quiet and the run-size options it needs
(--res, --t-end, --frames, --max-steps, --set), is headless (matplotlib Agg, no window) and shows a progress
bar (the runner's, or tisph.app.progress.time_bar for the Simulation API). Imported as `_common` by the scripts in
this folder (python puts the script's folder first on sys.path).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from tisph.app.run import EXIT_INPUT, RunRequest, run
from tisph.io.results import read_diagnostics
from tisph.model.params import InputError, parse_assignments, parse_res
from tisph.output.movie import open_mp4


def _res(text: str):
    """--res: a number of particles per R, 12.5 allowed (an int when whole, so labels print res 10)."""
    try:
        return parse_res(text, "R")
    except InputError as err:
        raise argparse.ArgumentTypeError(str(err).removeprefix("--res ")) from None


# options a demo can ask for: name -> (argparse keywords without the default, help with {default})
OPTIONS = {
    "dim": (dict(type=int), "2 (the paper's x-z plane) or 3 (default {default})"),
    "res": (dict(type=_res), "particles per drop radius R (default {default})"),
    "t-end": (dict(type=float), "end time in units of 1/G (default {default})"),
    "frames": (dict(type=int), "frames over [0, t_end] for the movie (default {default})"),
    "max-steps": (dict(type=int), "stop each run after this many steps (for quick checks)"),
}


def parser(name: str, doc: str, helps: dict | None = None, **defaults) -> argparse.ArgumentParser:
    """The demo's parser: --out renders/NAME, --arch, --quiet, --set, and one option per keyword given
    (dim, res, t_end, frames, max_steps; the value is the default, None for max_steps); helps replaces the
    help text of an option ({"t-end": "..."}). The description is the docstring's first two paragraphs: the
    title and the lesson ("Question: ... Look at: ..."), shown with their line breaks."""
    p = argparse.ArgumentParser(description="\n\n".join(doc.strip().split("\n\n")[:2]),
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog=f"Outputs go to renders/{name}/ unless --out says otherwise.")
    for key, default in defaults.items():
        flag = key.replace("_", "-")
        kwargs, text = OPTIONS[flag]
        text = (helps or {}).get(flag, text)
        p.add_argument(f"--{flag}", default=default, help=text.format(default=default), **kwargs)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="scene parameter over the demo's own, e.g. --set Ca=0.3 (repeatable; list: python -m tisph "
                        "scenes)")
    p.add_argument("--out", default=f"renders/{name}", help=f"output directory (default renders/{name})")
    p.add_argument("--arch", default="cpu", help="Taichi backend: cpu (default), cuda, vulkan or metal")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def parse(p: argparse.ArgumentParser, argv=None) -> tuple:
    """(arguments, --set values as a dict); a malformed --set exits with code 2 and one line on stderr, as
    argparse does for any other bad option."""
    args = p.parse_args(argv)
    try:
        return args, parse_assignments(args.set)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(EXIT_INPUT)


def run_case(args, out, overrides: dict, scene: str = "shear_drop", label: str = "", **request) -> tuple:
    """One run through the public runner (progress bar unless --quiet); returns (exit code, summary)."""
    if label and not args.quiet:
        print(f"--- {label}", flush=True)
    options = dict(dim=getattr(args, "dim", 2), res=getattr(args, "res", None), t_end=getattr(args, "t_end", None),
                   frames=getattr(args, "frames", 0), max_steps=getattr(args, "max_steps", None))
    options.update(request)
    return run(RunRequest(scene=scene, overrides=overrides, arch=args.arch, out=str(out), quiet=args.quiet, **options))


def compare_runs(args, out: Path, runs) -> tuple[int, list]:
    """Each (name, overrides, label) of runs as a run in out/name, then their frames side by side in
    out/movie.mp4: (exit code, the run folders); stops at the first run that fails."""
    for name, overrides, label in runs:
        code, _ = run_case(args, out / name, overrides, label=label)
        if code != 0:
            return code, []
    dirs = [out / name for name, _, _ in runs]
    side_by_side_movie(dirs, out / "movie.mp4")
    return 0, dirs


def frame_pngs(run_dir) -> list[Path]:
    return sorted(Path(run_dir, "frames").glob("frame_*.png"))


def side_by_side_movie(run_dirs, path, gap: int = 16) -> int:
    """An mp4 of the runs' frames placed left to right (frame k of every run in one picture, white gaps);
    runs with fewer frames hold their last one. Returns the number of frames written (0: no frames)."""
    import imageio.v2 as imageio

    lists = [frame_pngs(d) for d in run_dirs]
    n = max((len(f) for f in lists), default=0)
    if n == 0 or min(len(f) for f in lists) == 0:
        return 0
    with open_mp4(Path(path)) as writer:
        for k in range(n):
            tiles = [np.asarray(imageio.imread(f[min(k, len(f) - 1)]))[..., :3] for f in lists]
            height = max(t.shape[0] for t in tiles)
            spacer = np.full((height, gap, 3), 255, np.uint8)
            row = [part for t in tiles for part in (spacer, _pad(t, height))][1:]
            writer.append_data(_pad16(np.concatenate(row, axis=1)))
    return n


def _pad(tile, height):
    return np.pad(tile, ((0, height - tile.shape[0]), (0, 0), (0, 0)), constant_values=255)


def _pad16(pixels):
    """Pad with white to multiples of 16 pixels (what video encoders want)."""
    h, w = pixels.shape[:2]
    return np.pad(pixels, ((0, -h % 16), (0, -w % 16), (0, 0)), constant_values=255)


def plot_columns(curves, png, ylabels: dict, title: str = "") -> list[str]:
    """One panel per column of ylabels ({column: axis label}), one line per (label, diagnostics.csv) in curves;
    columns absent from every file are left out. Returns the columns drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = [(label, read_diagnostics(csv)) for label, csv in curves if Path(csv).is_file()]
    columns = [c for c in ylabels if any(c in d for _, d in data)]
    if not columns:
        return []
    fig, axes = plt.subplots(len(columns), 1, figsize=(7, 2.6 * len(columns)), dpi=100, sharex=True, squeeze=False)
    for ax, column in zip(axes[:, 0], columns):
        for label, d in data:
            if column in d:
                ax.plot(d["t"], d[column], lw=1.6, label=label, drawstyle="steps-post" if column == "n_fragments"
                        else "default")
        ax.set_ylabel(ylabels[column])
        ax.grid(alpha=0.3)
        if len(data) > 1:
            ax.legend()
    axes[-1, 0].set_xlabel("t  [1/G]")
    if title:
        axes[0, 0].set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(Path(png))
    plt.close(fig)
    return columns


def finish(code: int, args, written) -> int:
    """Print what was written (unless --quiet) and pass the exit code on."""
    if not args.quiet and code == 0:
        print("wrote: " + ", ".join(str(p) for p in written if Path(p).exists()))
    return code


__all__ = ["EXIT_INPUT", "parser", "parse", "run_case", "compare_runs", "side_by_side_movie", "plot_columns",
           "finish", "frame_pngs"]
