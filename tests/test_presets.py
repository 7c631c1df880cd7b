"""The paper's cases as presets (tisph/presets.py): values under the user's, end times per dimension."""
import pytest

from tisph.params import InputError
from tisph.presets import PRESETS, apply_preset
from tisph.scenes import SCENES


def test_every_preset_resolves_in_its_scene():
    """Each preset names a scene and only parameters that scene accepts, within their ranges."""
    for name, preset in PRESETS.items():
        scene = SCENES[preset.scene]
        values = scene.resolve({k: str(v) for k, v in preset.overrides.items()})
        for key, value in preset.overrides.items():
            assert values[key] == pytest.approx(value), (name, key)


def test_end_time_per_dimension_and_user_values_win():
    scene, overrides, t_end = apply_preset("fig2-surfactant", None, {"Pe_s": "3"}, None, dim=2)
    assert scene == "shear_drop" and t_end == 30.0  # the 2D drop settles after t ~ 18
    assert overrides["Pe_s"] == "3" and overrides["beta"] == pytest.approx(1 / 3)
    assert apply_preset("fig2-surfactant", None, {}, None, dim=3)[2] == 10.0  # 3D is steady from t ~ 5
    assert apply_preset("fig2-surfactant", None, {}, 7.5, dim=3)[2] == 7.5
    assert apply_preset("fig7-tipstreaming", None, {}, None, dim=3)[2] == 12.0  # same in 2D and 3D


def test_bad_preset_names_the_choices():
    with pytest.raises(InputError, match="fig2-clean"):
        apply_preset("fig99", None, {}, None)
    with pytest.raises(InputError, match="shear_drop case"):
        apply_preset("fig2-clean", "couette", {}, None)
