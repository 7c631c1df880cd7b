"""The run application: a request validated and prepared (scene, memory, numerics), the runner that steps the
solver and writes the run folder, its options, live parameters and progress bar. It imports no window: the
launcher (tisph/cli.py) hands the live window to app.run.run."""
