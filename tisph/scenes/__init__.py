"""The scene registry: `SCENES[name]` is a Scene instance."""
from tisph.scenes.couette import Couette
from tisph.scenes.drops import OscillatingDrop, StaticDrop
from tisph.scenes.shear_drop import ShearDrop
from tisph.scenes.soluble_drop import SolubleDrop
from tisph.scenes.surfactant_drop import SurfactantDiffusion

SCENES = {scene.name: scene for scene in (Couette(), ShearDrop(), StaticDrop(), OscillatingDrop(),
                                          SurfactantDiffusion(), SolubleDrop())}
