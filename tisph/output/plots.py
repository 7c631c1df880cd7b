"""Diagnostics over time: the D(t) and Gamma_max(t) panels of a run folder with their theory lines
(diagnostics.png), headless matplotlib (Agg)."""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tisph.analysis.theory import confined_deformation, taylor_deformation  # noqa: E402
from tisph.io.results import read_diagnostics, run_config  # noqa: E402

DEFORMATION_COLUMNS = ("D", "deformation")
GAMMA_MAX_COLUMNS = ("gamma_max_smooth", "gamma_max", "Gamma_max")  # the kernel-averaged maximum first: the
# per-particle one jumps to 5-12 on band-edge particles with a tiny area, where the tips are at Gamma ~ 3



def _parameter(data: dict, config: dict, name: str):
    """A scene parameter over the rows: the live value logged in diagnostics.csv's column where the run wrote
    one (it follows --live / Simulation.set edits), else the constant of config.json's parameters; None if
    neither has it."""
    column = data.get(name)
    if column is not None and np.isfinite(column).any():
        return np.asarray(column, float)
    value = config.get("parameters", {}).get(name)
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return np.full(len(data["t"]), float(value))
    return None


def _deformation_references(data: dict, config: dict) -> list:
    """(label, values) of the small-deformation theory for a drop in shear (scene shear_drop), at the run's Ca
    (live) and lambda: in 2D the first-order D = Ca (docs/equations.md P13, text); in 3D Taylor's (P13) and
    Shapira & Haber's two-wall correction (SH, walls Lz apart). With surfactant the theory is the clean drop's at
    the same Ca (Ca uses alpha(Gamma0)): the surfactant's effect is the difference. None for other scenes."""
    ca = _parameter(data, config, "Ca")
    if config.get("scene") != "shear_drop" or ca is None:
        return []
    params = config.get("parameters", {})
    lam = float(params.get("viscosity_ratio", 1.0))
    clean = "" if float(params.get("gamma0", 0.0)) == 0 else ", clean drop"
    if config.get("dim") == 2:
        return [(f"small-deformation theory (2D, first order{clean}): D = Ca", ca)]
    refs = [(f"Taylor (P13, unbounded{clean}): D = Ca (19λ+16)/(16λ+16)", taylor_deformation(ca, lam))]
    if "Lz" in params:
        refs.append((f"Shapira–Haber (SH, walls {params['Lz']:g}R apart{clean})",
                     confined_deformation(ca, float(params["Lz"]), lam)))
    return refs


def _gamma_references(data: dict, config: dict) -> list:
    """(label, values) of the level Gamma = 1/beta at which the linear isotherm (P14) reaches alpha = 0; none
    when beta = 0 or the isotherm is not linear."""
    beta = _parameter(data, config, "beta")
    if beta is None or config.get("parameters", {}).get("isotherm", "linear") != "linear":
        return []
    level = np.where(beta > 0, 1.0 / np.where(beta > 0, beta, 1.0), np.nan)
    if not np.isfinite(level).any():
        return []
    values = np.unique(level[np.isfinite(level)])
    text = f"{values[0]:.3g}" if len(values) == 1 else "live"
    return [(f"α = 0 at Γ = 1/β = {text} (linear isotherm, P14)", level)]


PANEL_LABELS = {"D": "deformation D", "gamma_max_smooth": "Γ_max (kernel-averaged)",
                "gamma_max": "Γ_max (per particle)", "Gamma_max": "Γ_max"}


def diagnostic_panels(csv_path) -> list[dict]:
    """What plot_diagnostics draws, one dict per panel: column, ylabel, t, values, and references, a list of
    (legend label, values over t) for the theory lines. D(t) with its small-deformation theory for a drop in
    shear, and the kernel-averaged Gamma_max(t) (gamma_max_smooth; the per-particle gamma_max only for runs
    that lack it) with the level 1/beta, when diagnostics.csv has them; else kinetic energy and max speed.
    The run's parameters come from config.json beside the file (and the live columns of diagnostics.csv)."""
    data, config = read_diagnostics(csv_path), run_config(csv_path)
    wanted = [next((c for c in DEFORMATION_COLUMNS if c in data), None),
              next((c for c in GAMMA_MAX_COLUMNS if c in data), None)]
    columns = [c for c in wanted if c] or [c for c in ("kinetic_energy", "max_speed") if c in data]
    panels = []
    for name in columns:
        refs = []
        if name in DEFORMATION_COLUMNS:
            refs = _deformation_references(data, config)
        elif name in GAMMA_MAX_COLUMNS:
            refs = _gamma_references(data, config)
        panels.append({"column": name, "ylabel": PANEL_LABELS.get(name, name), "t": data["t"], "values": data[name],
                       "references": refs})
    return panels


def plot_diagnostics(csv_path, png_path) -> list[str]:
    """D(t) with its theory line (diagnostic_panels says which) and the kernel-averaged Gamma_max(t) with the
    level Gamma = 1/beta at which the linear isotherm reaches alpha = 0, when diagnostics.csv has them, else
    kinetic energy and max speed; returns the columns plotted."""
    panels = diagnostic_panels(csv_path)
    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 2.6 * len(panels)), dpi=100, sharex=True,
                             squeeze=False)
    for ax, panel in zip(axes[:, 0], panels):
        ax.plot(panel["t"], panel["values"], lw=1.5, label=f"tisph: {panel['column']}")
        for (label, values), style in zip(panel["references"], ("--", ":")):
            ax.plot(panel["t"], values, ls=style, c="tab:red", lw=1.2, label=label, drawstyle="steps-post")
        ax.set_ylabel(panel["ylabel"])
        ax.grid(alpha=0.3)
        if panel["references"]:
            ax.legend(fontsize=8)
    axes[-1, 0].set_xlabel("t  [1/G]")
    fig.tight_layout()
    fig.savefig(Path(png_path))
    plt.close(fig)
    return [panel["column"] for panel in panels]
