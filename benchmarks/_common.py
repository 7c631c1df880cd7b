"""What the benchmark scripts share: their figures, PySPH's environment, and run folders read into table rows.

  figures   figure / finish: labelled, gridded matplotlib axes saved to a file (Agg, no window);
  PySPH     the virtual environment the benchmarks that run PySPH beside tisph use (.pysph-venv/ of this
            checkout, git-ignored; `python benchmarks/pysph_env.py` makes it): its Python (default_pysph_python,
            the --pysph-python option), whether it is usable (pysph_missing), and paths as a result file records
            them (shown);
  run folders  a `python -m tisph run` folder read back (load_run, labelled by its preset), a row of means over
            a time window (tabulate, with block standard errors over BLOCKS blocks) and the D(t) / Gamma(t)
            figure of several runs (plot_runs): paper_cases' table, also the GPU campaign's (benchmarks/campaign/).

Imported as `_common` by the scripts in this folder (python puts the script's folder first on sys.path); the job
runner and the provenance of every result file are the package's (tisph/studies/jobs.py).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


# ---- figures ------------------------------------------------------------------------------------------
def figure(**kwargs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(**kwargs)


def finish(fig, ax, path, xlabel, ylabel, title):
    """Label, grid and legend the (last) axes, save the figure to path and close it."""
    import matplotlib.pyplot as plt

    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


# ---- PySPH's environment ------------------------------------------------------------------------------
PYSPH_VENV = ROOT / ".pysph-venv"
PYSPH_HOW = "python benchmarks/pysph_env.py"  # the command that makes it (from the repository root)


def default_pysph_python() -> str:
    """The PySPH environment's Python: $PYSPH_PYTHON, else .pysph-venv/bin/python of this checkout."""
    return os.environ.get("PYSPH_PYTHON") or str(PYSPH_VENV / "bin" / "python")


def add_pysph_python(parser):
    """The --pysph-python option of a benchmark with a PySPH section."""
    parser.add_argument("--pysph-python", default=default_pysph_python(),
                        help="Python of the PySPH environment (default $PYSPH_PYTHON, else .pysph-venv/bin/python: "
                             f"`{PYSPH_HOW}` makes it)")


def shown(path) -> str:
    """A path as a result file records it: relative to the repository when inside it, else as given (a bare
    command name, found on PATH, as it is)."""
    if os.sep not in str(path):
        return str(path)
    try:
        return str(Path(path).absolute().relative_to(ROOT))
    except ValueError:
        return str(path)


def pysph_missing(python) -> str | None:
    """None when `python` runs and imports pysph; else one line: what is missing, and how to get it."""
    how = f"make it with `{PYSPH_HOW}` (about 5 minutes), or give --pysph-python PATH (or PYSPH_PYTHON)"
    where = shutil.which(str(python)) if os.sep not in str(python) else str(python)
    if not where or not os.path.isfile(where) or not os.access(where, os.X_OK):
        return f"no PySPH environment: {shown(python)} does not exist; {how}"
    try:
        proc = subprocess.run([where, "-c", "import pysph"], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as err:
        return f"{shown(python)} does not run ({type(err).__name__}); {how}"
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or [f"exit {proc.returncode}"])[-1]
        return f"{shown(python)} cannot import pysph ({last}); {how}"
    return None


# ---- run folders --------------------------------------------------------------------------------------
BLOCKS = 5  # blocks for the standard error of a window mean (tisph.analysis.diagnostics.block_standard_error)


def label(config: dict) -> str:
    """The preset's name, followed by the parameters in which the run differs from that preset."""
    from tisph.scenes import SCENES
    from tisph.scenes.presets import PRESETS

    name = config.get("preset")
    if name not in PRESETS:
        return config["scene"]
    base = SCENES[config["scene"]].resolve({k: str(v) for k, v in PRESETS[name].overrides.items()})
    changed = [f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in config["parameters"].items()
               if base.get(k) != v]
    return " ".join([name, *changed])


def load_run(out: Path) -> dict:
    """A run folder's config, summary and diagnostics columns (None where the run wrote no summary)."""
    if not (out / "summary.json").exists():
        err = (out / "stderr.txt").read_text() if (out / "stderr.txt").exists() else "no summary.json"
        return {"case": out.name, "status": "no summary", "stderr": err}
    from tisph.io.results import read_diagnostics

    config = json.loads((out / "config.json").read_text())
    columns = read_diagnostics(out / "diagnostics.csv")
    return {"case": label(config), "dim": config["dim"], "res": config["res"],
            "alpha0": config["derived"]["alpha"], "summary": json.loads((out / "summary.json").read_text()),
            "columns": columns, "dir": str(out)}


def tabulate(run: dict, window) -> dict:
    """A loaded run's row: D and inclination as means over the time window (block standard error, spread),
    fragments, the surfactant's peaks, window means and mass drift, wall time; SystemExit when fewer than
    2 x BLOCKS diagnostics rows fall in the window."""
    from tisph.analysis.diagnostics import block_standard_error

    if "summary" not in run:
        return {k: run[k] for k in ("case", "status", "stderr")}
    summary, col = run["summary"], run["columns"]
    t = col["t"]
    inside = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    if inside.sum() < 2 * BLOCKS:
        raise SystemExit(f"window [{window[0]:g}, {window[1]:g}]: run {run['dir']} has {inside.sum()} rows in it "
                         f"(t ends at {t[-1]:g}); choose a window that every run covers")
    row = {"case": run["case"], "dir": run["dir"], "status": summary["status"], "failure": summary.get("failure"),
           "t_end": float(t[-1]), "window": list(window), "wall_s": summary["wall_s"], "n_fluid": summary["n_fluid"],
           "steps": summary["steps"], "particle_steps_per_s": summary["particle_steps_per_s"]}
    for name in ("D", "angle_deg"):
        values = col[name][inside]
        row[f"{name}_mean"], row[f"{name}_spread"] = float(values.mean()), float(values.max() - values.min())
        row[f"{name}_sem"] = block_standard_error(values, BLOCKS)
    row["n_fragments_max"] = int(col["n_fragments"].max())
    row["volume_shed_max"] = float(1.0 - col["largest_fraction"].min())
    if "surfactant_shed" in col:  # tip streaming: the share of m_s that left with the small fragments
        row["surfactant_shed_max"] = float(col["surfactant_shed"].max())
    if "gamma_max" in col:
        row["gamma_max_peak"] = float(col["gamma_max"].max())
        row["gamma_max_final"] = float(col["gamma_max"][-1])
        if "gamma_max_smooth" in col:  # the tip concentration: its peak, and its mean in the window
            row["gamma_max_smooth_peak"] = float(col["gamma_max_smooth"].max())
            row["gamma_tip"] = float(col["gamma_max_smooth"][inside].mean())
        row["alpha_min_low"] = float(col["alpha_min"].min() / run["alpha0"])  # in units of alpha(Gamma0)
        if "gamma_mean" in col:  # surface dilution: sum m_s / sum A in the window, and the area stretch
            row["gamma_mean"] = float(col["gamma_mean"][inside].mean())
            row["area_stretch"] = float(col["interface_area"][inside].mean() / col["interface_area"][0])
        mass = col["surfactant_mass"]
        row["surfactant_mass_rel_drift"] = float(np.max(np.abs(mass / mass[0] - 1.0)))
    return row


def plot_runs(runs, window, title, path: Path):
    """D(t) of every loaded run, and the surfactant's mean and kernel-averaged maximum concentration against t,
    the window shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_d, ax_g) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    for run in (r for r in runs if "summary" in r):
        col = run["columns"]
        line, = ax_d.plot(col["t"], col["D"], lw=1.2, label=run["case"])
        for name, style in (("gamma_mean", "-"), ("gamma_max_smooth", ":")):
            if name in col:
                ax_g.plot(col["t"], col[name], style, color=line.get_color(), lw=1.2,
                          label=f"{run['case']}: {'mean' if name == 'gamma_mean' else 'max (kernel avg.)'}")
    for ax in (ax_d, ax_g):
        ax.axvspan(*window, color="0.9", zorder=0)
        ax.set_xlabel("t G")
        ax.grid(alpha=0.3)
    ax_d.set_ylabel("D = (L - B)/(L + B)")
    ax_g.set_ylabel("Γ / Γ0")
    ax_d.legend(fontsize=8)
    if ax_g.lines:
        ax_g.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
