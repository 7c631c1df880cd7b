"""The paper's cases as presets (tisph/scenes/presets.py): values under the user's, end times per dimension."""
import pytest

from tisph.model.params import InputError
from tisph.scenes import SCENES
from tisph.scenes.presets import PRESETS, apply_preset


def test_every_preset_resolves_in_its_scene():
    """Each preset names a scene and only parameters that scene accepts, within their ranges."""
    for name, preset in PRESETS.items():
        scene = SCENES[preset.scene]
        values = scene.resolve({k: str(v) for k, v in preset.overrides.items()})
        for key, value in preset.overrides.items():
            assert values[key] == pytest.approx(value), (name, key)


# The paper's section IV, as its text states each case (R = 1, G = 1); box lengths in R. Figs. 1-3: "Ca = 0.2",
# "Re = 1", viscosity ratio "set to one", box 8R x 4R x 4R (1,024,000 particles at 3h = 0.15), with surfactant
# "Gamma = 1, Pe_s = 10, beta = 1/3 and alpha_hat = 1.5 alpha_0"; Fig. 4: "a clean droplet in a large box with
# L_x = 18R, L_y = 4R and L_z = 4R at Ca = 0.4" and Re = 1; Fig. 5: the same flow with "Gamma = 1 and Pe_s = 1";
# Fig. 7: "Pe_s = 100", beta = 1/3, Ca = 0.4, Re = 1 (Fig. 8's reference case).
BOX_8R = {"Lx": 8.0, "Ly": 4.0, "Lz": 4.0}
BOX_18R = {"Lx": 18.0, "Ly": 4.0, "Lz": 4.0}
LADEN = {"gamma0": 1.0, "beta": 1 / 3, "alpha_hat_ratio": 1.5}
PAPER = {
    "fig2-clean": {"Ca": 0.2, "Re": 1.0, "viscosity_ratio": 1.0, "gamma0": 0.0, **BOX_8R},
    "fig2-surfactant": {"Ca": 0.2, "Re": 1.0, "viscosity_ratio": 1.0, "Pe_s": 10.0, **LADEN, **BOX_8R},
    "fig4-clean": {"Ca": 0.4, "Re": 1.0, "viscosity_ratio": 1.0, "gamma0": 0.0, **BOX_18R},
    "fig5-surfactant": {"Ca": 0.4, "Re": 1.0, "viscosity_ratio": 1.0, "Pe_s": 1.0, **LADEN, **BOX_18R},
    "fig7-tipstreaming": {"Ca": 0.4, "Re": 1.0, "viscosity_ratio": 1.0, "Pe_s": 100.0, **LADEN, **BOX_18R},
}
PAPER_TIMES = {"fig4-clean": 50.0, "fig5-surfactant": 50.0, "fig7-tipstreaming": 11.0}  # the last snapshot shown


@pytest.mark.parametrize("name", PAPER)
def test_presets_are_the_papers_cases(name):
    """Each figure's preset, resolved in its scene (scene defaults included), has the values the paper states,
    and runs at least to the paper's last snapshot (T = 50 for Figs. 4-5, T = 11 for Fig. 7)."""
    scene, overrides, t_end = apply_preset(name, None, {}, None, dim=3)
    values = SCENES[scene].resolve({k: str(v) for k, v in overrides.items()})
    assert scene == "shear_drop"
    for key, value in PAPER[name].items():
        assert values[key] == pytest.approx(value), (name, key)
    assert t_end >= PAPER_TIMES.get(name, 0.0)


def test_end_time_per_dimension_and_user_values_win():
    scene, overrides, t_end = apply_preset("fig2-surfactant", None, {"Pe_s": "3"}, None, dim=2)
    assert overrides["Pe_s"] == "3" and overrides["beta"] == pytest.approx(1 / 3)  # the user's value wins
    t_3d = apply_preset("fig2-surfactant", None, {}, None, dim=3)[2]
    assert t_end > t_3d  # the 2D drop settles later (docs/paper.md: after t ~ 18; 3D is steady from t ~ 5)
    assert apply_preset("fig2-surfactant", None, {}, 7.5, dim=3)[2] == 7.5  # --t-end wins
    assert apply_preset("fig7-tipstreaming", None, {}, None, dim=3)[2] == apply_preset(
        "fig7-tipstreaming", None, {}, None, dim=2)[2]  # no 3D end time of its own


def test_bad_preset_names_the_choices():
    with pytest.raises(InputError, match="fig2-clean"):
        apply_preset("fig99", None, {}, None)
    with pytest.raises(InputError, match="shear_drop case"):
        apply_preset("fig2-clean", "couette", {}, None)
