"""Run folders on disk: atomic writes, config and summary, checkpoints, VTK files, and reading results back."""
