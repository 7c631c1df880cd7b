"""The paper's cases as named presets: a scene, parameter overrides and a sensible end time.

Paper section IV: Figs. 1-3 (Ca = 0.2, Re = 1, lambda = 1, box 8R x 4R x 4R, clean and with Gamma0 = 1,
Pe_s = 10, beta = 1/3, alpha_hat = 1.5 alpha0), surface dilution at very low Pe_s (described, not shown),
Figs. 4-6 (Ca = 0.4 in the 18R box, clean and Pe_s = 1), Fig. 7 (tip streaming, Pe_s = 100, T = 11); and
fig7-soluble, beyond the paper: Fig. 7 with a soluble surfactant (tisph/sph/soluble.py).
User --set values override a preset's.
"""
from dataclasses import dataclass, field

from tisph.model.params import InputError


@dataclass(frozen=True)
class Preset:
    scene: str
    help: str
    t_end: float
    overrides: dict = field(default_factory=dict)
    t_end_3d: float | None = None  # when 3D settles sooner (None: t_end)

    def end_time(self, dim: int) -> float:
        return self.t_end_3d if dim == 3 and self.t_end_3d is not None else self.t_end


SURFACTANT = {"gamma0": 1.0, "beta": 1.0 / 3.0, "alpha_hat_ratio": 1.5}
# Gamma_inf = 3 = 1/beta (the default): coverage 1/3; bulk diffusion 10x the surface diffusion of Fig. 7
SOLUBLE = {"soluble_in": "bulk", "Bi": 1.0, "Pe_b": 10.0, "adsorption_depth": 1.0}
# The 2D drop at Ca = 0.2 overshoots (D peaks at t ~ 2.5, dips at t ~ 5) and settles only after t ~ 18, so its
# steady D is a mean over t in [20, 30]; the 3D drop is steady from t ~ 5 (measured, docs/paper.md).
STEADY_2D, STEADY_3D = 30.0, 10.0
BREAKUP_BOX = {"Ca": 0.4, "Lx": 18.0}

PRESETS = {
    "fig2-clean": Preset("shear_drop", "clean drop, Ca = 0.2, Re = 1, lambda = 1 (Figs. 1-3)", STEADY_2D,
                         {"Ca": 0.2, "Re": 1.0, "viscosity_ratio": 1.0}, STEADY_3D),
    "fig2-surfactant": Preset("shear_drop", "as fig2-clean with Gamma0 = 1, Pe_s = 10, beta = 1/3 (Figs. 2-3)",
                              STEADY_2D, {"Ca": 0.2, "Re": 1.0, "viscosity_ratio": 1.0, "Pe_s": 10.0, **SURFACTANT},
                              STEADY_3D),
    # Pe_s = 0.2: diffusion 5x faster than advection (in surfactant sub-steps, so it costs little extra)
    "dilution": Preset("shear_drop", "surface dilution: as fig2-surfactant at Pe_s = 0.2", STEADY_2D,
                       {"Ca": 0.2, "Re": 1.0, "viscosity_ratio": 1.0, "Pe_s": 0.2, **SURFACTANT}, STEADY_3D),
    "fig4-clean": Preset("shear_drop", "clean breakup, Ca = 0.4 in the 18R box (Fig. 4)", 50.0,
                         {"Re": 1.0, **BREAKUP_BOX}),
    "fig5-surfactant": Preset("shear_drop", "breakup with surfactant, Pe_s = 1 (Figs. 5-6)", 50.0,
                              {"Re": 1.0, "Pe_s": 1.0, **BREAKUP_BOX, **SURFACTANT}),
    "fig7-tipstreaming": Preset("shear_drop", "tip streaming, Pe_s = 100, beta = 1/3 (Fig. 7)", 12.0,
                                {"Re": 1.0, "Pe_s": 100.0, **BREAKUP_BOX, **SURFACTANT}),
    # beyond the paper: the same surfactant soluble in the suspending liquid (docs/soluble.md)
    "fig7-soluble": Preset("shear_drop", "fig7-tipstreaming with the surfactant soluble in the bulk, Bi = 1, "
                           "Pe_b = 10, adsorption depth R", 12.0,
                           {"Re": 1.0, "Pe_s": 100.0, **BREAKUP_BOX, **SURFACTANT, **SOLUBLE}),
}


def apply_preset(name: str, scene: str | None, overrides: dict, t_end: float | None, dim: int = 2):
    """(scene, overrides, t_end) with the preset's values under the user's."""
    if name not in PRESETS:
        raise InputError(f"unknown preset '{name}': choose one of {', '.join(PRESETS)}")
    preset = PRESETS[name]
    if scene is not None and scene != preset.scene:
        raise InputError(f"--preset {name} is a {preset.scene} case, not {scene}")
    return preset.scene, {**preset.overrides, **overrides}, preset.end_time(dim) if t_end is None else t_end


def presets_table() -> str:
    return "\n".join(f"{name:<18} {p.scene}, t_end {p.t_end:g}" + (f" (3D {p.t_end_3d:g})" if p.t_end_3d else "")
                     + f": {p.help}" for name, p in PRESETS.items())
