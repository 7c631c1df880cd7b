"""tisph: multiphase SPH in Taichi for drops in simple shear flow with insoluble surfactant.

Reproduces Adami, Hu & Adams, "3D drop deformation and breakup in simple shear flow considering the effect of
insoluble surfactant". Command line: `tisph run|scenes|validate|sweep` (the same as `python -m tisph ...`);
Python: `tisph.Simulation`. The version: tisph/_version.py.
"""
from tisph._version import __version__  # noqa: F401


def __getattr__(name):  # import Taichi only when the API is used
    if name == "Simulation":
        from tisph.api import Simulation

        return Simulation
    raise AttributeError(name)
