"""tisph: multiphase SPH in Taichi for drops in simple shear flow with insoluble surfactant.

Reproduces Adami, Hu & Adams, "3D drop deformation and breakup in simple shear flow considering the effect of
insoluble surfactant". Command line: `python -m tisph run|scenes`; Python: `tisph.Simulation`.
"""
__version__ = "0.1.0"


def __getattr__(name):  # import Taichi only when the API is used
    if name == "Simulation":
        from tisph.api import Simulation

        return Simulation
    raise AttributeError(name)
