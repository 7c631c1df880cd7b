"""Which particles belong to the interface: the colour-gradient threshold of a normal (docs/equations.md,
tag CG), shared by the Taichi terms (sph/interface.py) and the lattice sums of the numerics
(model/soluble.py)."""

NORMAL_THRESHOLD = 0.01  # |grad c| h below which a particle has no normal (PySPH uses the same 0.01/h)
