"""Soluble surfactant against the Biot number on the Fig. 7 tip-streaming case (beyond the paper;
docs/soluble.md).

Runs the sweep spec (default sweeps/soluble-biot-2d.toml: preset fig7-soluble over Bi = 0, 0.1, 1, 10) with
`python -m tisph sweep` (resumable: finished cases are skipped), then measures each case from its run folder:
the kernel-averaged tip concentration gamma_max_smooth (its maximum over t, and its mean over the last third),
the first time it reaches 1/beta (where the linear isotherm's alpha vanishes), alpha_min, the interface mean
Gamma = sum m_s / sum A, the share of surfactant shed with fragments, the regime, D, the bulk range C_min..C_max
at the end and the drift of the total surfactant sum m_s + sum m_b. Writes benchmarks/results/<spec stem>.json
(with the commit and the command), .md (the table), .png (gamma_max_smooth(t), D(t) and the mean Gamma(t) per
Bi) and -frames.png (the final state of every case as the run's frames draw it, interface by Gamma on one
range [0, 1/beta] for all, bulk by C).

    python benchmarks/soluble_biot.py [--spec sweeps/soluble-biot-2d.toml] [--workers 2] [--no-run]
"""
import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tisph.io import checkpoint  # noqa: E402
from tisph.io.results import read_diagnostics  # noqa: E402
from tisph.output import render, render3d  # noqa: E402
from tisph.studies.jobs import provenance  # noqa: E402


def measure(case_dir: Path) -> dict:
    """The table row of one finished case (module docstring)."""
    d = read_diagnostics(case_dir / "diagnostics.csv")
    summary = json.loads((case_dir / "summary.json").read_text())
    params = json.loads((case_dir / "config.json").read_text())["parameters"]
    t, tip = np.asarray(d["t"]), np.asarray(d["gamma_max_smooth"])
    late = t >= 2.0 * t[-1] / 3.0
    level = 1.0 / params["beta"]
    reached = np.flatnonzero(tip >= level)
    total = np.asarray(d["surfactant_total"]) if "surfactant_total" in d else np.asarray(d["surfactant_mass"])
    return {"Bi": params["Bi"], "soluble_in": params["soluble_in"], "status": summary["status"],
            "regime": summary.get("regime"), "t": float(t[-1]), "D": float(d["D"][-1]), "D_max": float(np.max(d["D"])),
            "tip_gamma_max": float(tip.max()), "tip_gamma_late_mean": float(tip[late].mean()),
            "t_tip_reaches_1_over_beta": float(t[reached[0]]) if reached.size else None,
            "alpha_min": float(np.min(d["alpha_min"])), "gamma_mean_end": float(d["gamma_mean"][-1]),
            "surfactant_shed_max": float(np.max(d["surfactant_shed"])),
            "bulk_c_min_end": float(d["bulk_c_min"][-1]) if "bulk_c_min" in d else None,
            "bulk_c_max_end": float(d["bulk_c_max"][-1]) if "bulk_c_max" in d else None,
            "total_rel_drift_max": float(np.max(np.abs(total / total[0] - 1.0))),
            "wall_s": summary.get("wall_s"), "dir": str(case_dir.relative_to(ROOT) if case_dir.is_relative_to(ROOT)
                                                      else case_dir)}


def final_frame(case_dir: Path):
    """The last good snapshot of the case's checkpoint, painted like a 2D run's frames (Gamma over [0, 1/beta];
    in 3D the slab |y| < dx of the x-z plane through the drop centre)."""
    _, good, _ = checkpoint.load(case_dir / checkpoint.NAME)
    config = json.loads((case_dir / "config.json").read_text())
    params = config["parameters"]
    if config["dim"] == 3:  # the x-z slab through the drop centre: a half box mirrored in y = 0 first
        good = render3d.full_snapshot(good, params.get("half_y"))
    painter = render.FramePainter(good, config["derived"]["dx"])
    text = render.frame_text(good, f"Bi = {params['Bi']:g}", params)
    return painter.paint(good, text, gamma_range=(0.0, 1.0 / params["beta"]))


def frames_picture(dirs: list, path: Path):
    """The cases' final frames, two to a row."""
    import imageio.v2 as imageio

    tiles = [final_frame(d) for d in dirs]
    tiles += [np.full_like(tiles[0], 255)] * (len(tiles) % 2)
    rows = [np.concatenate(tiles[k:k + 2], axis=1) for k in range(0, len(tiles), 2)]
    imageio.imwrite(path, np.concatenate(rows, axis=0))


def figure(rows: list, dirs: list, path: Path, title: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(11, 8), dpi=100)
    grid = fig.add_gridspec(3, 1)
    panels = [("gamma_max_smooth", "tip Γ (kernel-averaged max)"), ("D", "deformation D"),
              ("gamma_mean", "mean Γ = Σm_s / ΣA")]
    for k, (column, label) in enumerate(panels):
        ax = fig.add_subplot(grid[k, 0])
        for row, d in zip(rows, dirs):
            data = read_diagnostics(d / "diagnostics.csv")
            ax.plot(data["t"], data[column], lw=1.5, label=f"Bi = {row['Bi']:g}")
        if column == "gamma_max_smooth":
            ax.axhline(3.0, color="k", lw=0.8, ls="--", label="1/β (α = 0)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=5)
    ax.set_xlabel("t  [1/G]")
    fig.axes[0].set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def markdown(rows: list) -> str:
    keys = ["Bi", "regime", "D", "D_max", "tip_gamma_max", "tip_gamma_late_mean", "t_tip_reaches_1_over_beta",
            "alpha_min", "gamma_mean_end", "surfactant_shed_max", "bulk_c_min_end", "bulk_c_max_end",
            "total_rel_drift_max"]
    fmt = lambda v: "-" if v is None else (f"{v:.3g}" if isinstance(v, float) else str(v))  # noqa: E731
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(fmt(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--spec", default="sweeps/soluble-biot-2d.toml")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default=None, help="the sweep folder (default runs/sweep-<spec stem>)")
    p.add_argument("--no-run", action="store_true", help="only measure the cases already run")
    args = p.parse_args(argv)
    spec = Path(args.spec)
    out = Path(args.out or ROOT / "runs" / f"sweep-{spec.stem}")
    if not args.no_run:
        cmd = [sys.executable, "-m", "tisph", "sweep", str(spec), "--workers", str(args.workers), "--out", str(out)]
        code = subprocess.run(cmd, cwd=ROOT, env=dict(os.environ, TI_SKIP_VERSION_CHECK="ON")).returncode
        if code != 0:
            return code
    dirs = sorted((out / "cases").iterdir(), key=lambda d: json.loads((d / "config.json").read_text())
                  ["parameters"]["Bi"])
    rows = [measure(d) for d in dirs]
    results = ROOT / "benchmarks" / "results"
    stem = spec.stem
    sweep_commit = json.loads((out / "sweep.json").read_text())["commit"]  # when the sweep's table was written
    (results / f"{stem}.json").write_text(json.dumps({**provenance("python benchmarks/soluble_biot.py"),
                                                      "sweep_commit": sweep_commit, "spec": str(spec),
                                                      "rows": rows}, indent=1) + "\n")
    (results / f"{stem}.md").write_text(markdown(rows))
    figure(rows, dirs, results / f"{stem}.png", f"{stem}: fig7-soluble over the Biot number")
    frames_picture(dirs, results / f"{stem}-frames.png")
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
