"""The run options (RunRequest fields) by what a resume and a live edit may do with them, declared once.

STRUCTURAL  fix a run's geometry and compiled kernels: never changed live (tisph/app/live.py), never given again with
            --resume (the resumed run takes them from its config.json);
SAVED       the output options kept in config.json "options", which --resume restores;
RESUMABLE   what --resume may give again (all other run options are refused with it: cli.py).
"""
STRUCTURAL = ("scene", "preset", "dim", "res", "arch", "precision")
SAVED = ("render", "frames", "vtk", "gif", "arrows", "live", "checkpoint_every", "checkpoint_seconds")
RESUMABLE = ("t_end", "max_steps", "checkpoint_every", "checkpoint_seconds", "quiet")
