"""The Taichi solver: the smoothing kernel as Taichi functions, the neighbour grid, and the terms (fluid,
boundary, interface, surfactant, soluble) that Solver.step runs. Imports only tisph.model."""
