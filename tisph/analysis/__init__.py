"""Measurements on snapshots and theory, in numpy: drop diagnostics, the regime rule, small-deformation
theory. Imports only tisph.model."""
