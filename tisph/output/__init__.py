"""Pictures made from snapshots and run folders: 2D and 3D frames, movies, the diagnostics plot."""
