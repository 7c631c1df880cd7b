"""Checkpoint and restart: OUT/checkpoint.npz holds everything a run needs to continue bitwise identically.

- Solver.state() (particle arrays in memory order, t, steps, the last |v|max), prefixed `solver.`;
- the last good snapshot (for state_last_good.npz and final.png), prefixed `good.`;
- the runner's state (RunnerState) as JSON in `runner`: next output time, last dt, diagnostics history (the
  rows of diagnostics.csv up to the checkpoint), live values and log, frame counter and interval, timings.

Written atomically (rundir.atomic_write: temporary file, then rename), so a run killed at any moment leaves the
previous checkpoint intact. `--resume DIR` reads DIR/config.json for the structural settings (scene, dim, res,
parameters, precision, arch, output interval, frames), loads the checkpoint and continues in DIR; rows and
frames written after the checkpoint are dropped and rewritten. SIGINT/SIGTERM set a flag; the run loop then
writes a final checkpoint, summary.json with status 'interrupted', and exits with code 0.

A checkpoint that cannot be continued from (corrupt, incomplete, of another format or another run, or beside a
config.json that is missing or unreadable) raises CheckpointError, and `run --resume` exits with EXIT_CHECKPOINT
(4): its own code, so that `sweep` starts such a case afresh, while a resume refused for any other reason (exit
code 2: the memory check, an unwritable folder, bad options) deletes nothing. No checkpoint at all is an
ordinary input error (2).
"""
from __future__ import annotations

import io
import json
import signal
import time
import zipfile
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from tisph.io import rundir
from tisph.model.params import InputError

NAME = "checkpoint.npz"
VERSION = 1
EXIT_CHECKPOINT = 4  # `run --resume DIR`: DIR's checkpoint cannot be continued from


class CheckpointError(InputError):
    """A checkpoint that --resume cannot continue from (module docstring): exit code EXIT_CHECKPOINT."""


@dataclass
class RunnerState:
    """What run.Runner needs beyond the solver's fields to continue a run as if it had not stopped."""

    next_out: float  # time of the next diagnostics row
    dt: float  # the last step's
    history: list  # the diagnostics rows so far (dicts)
    timing: dict  # wall, compile and step seconds, timed steps, sessions
    live_values: dict
    live_log: list  # (step, t, name, old, new)
    frames: dict | None  # FrameWriter.state()
    frame_interval: float | None

    def to_json(self) -> str:
        return json.dumps({"version": VERSION, **asdict(self)})

    @classmethod
    def from_json(cls, text: str) -> RunnerState:
        """Raises ValueError for another format version or a missing entry (json errors are ValueErrors)."""
        data = json.loads(text)
        if data.get("version") != VERSION:
            raise ValueError(f"format version {data.get('version')}, expected {VERSION}")
        missing = [f.name for f in fields(cls) if f.name not in data]
        if missing:
            raise ValueError(f"no runner entry '{missing[0]}'")
        return cls(**{f.name: data[f.name] for f in fields(cls)})


def save(path: Path, solver_state: dict, good: dict, runner: RunnerState):
    arrays = {f"solver.{k}": np.asarray(v) for k, v in solver_state.items()}
    arrays |= {f"good.{k}": np.asarray(v) for k, v in good.items()}
    arrays["runner"] = np.array(runner.to_json())
    buf = io.BytesIO()
    np.savez(buf, **arrays)  # uncompressed: a checkpoint is written often and must be quick
    rundir.atomic_write(path, buf.getvalue())


def load(path: Path) -> tuple[dict, dict, RunnerState]:
    """(solver state, good snapshot, runner state); naming the file, InputError if it is missing or cannot be
    read, CheckpointError if it is corrupt or incomplete."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"--resume {path.parent}: no checkpoint ({path.name} is missing)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}  # reads (and CRC-checks) every member now
        runner_text = str(arrays.pop("runner"))
    except OSError as err:  # the file system's fault (permissions, I/O), not the file's: nothing to discard
        raise InputError(f"--resume {path.parent}: {path.name} cannot be read ({type(err).__name__}: {err})") from None
    except (ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
        raise CheckpointError(f"--resume {path.parent}: {path.name} is corrupt ({type(err).__name__}: "
                              f"{str(err).splitlines()[0] if str(err) else 'unreadable'})") from None
    try:
        runner = RunnerState.from_json(runner_text)
    except ValueError as err:
        raise CheckpointError(f"--resume {path.parent}: {path.name} has an unusable runner state ({err})") from None
    solver = {k[7:]: v for k, v in arrays.items() if k.startswith("solver.")}
    good = {k[5:]: v for k, v in arrays.items() if k.startswith("good.")}
    for key in ("x", "v", "t", "steps"):
        if key not in solver:
            raise CheckpointError(f"--resume {path.parent}: {path.name} is incomplete (no solver '{key}')")
    good = {k: (v.item() if v.ndim == 0 else v) for k, v in good.items()}
    return solver, good, runner


def remove_stale_temporaries(folder: Path):
    """Temporary files of writes a killed run never finished (rundir.atomic_write: .NAME.*.tmp; frames and the
    movie: .tmp.NAME), also in frames/."""
    for pattern in (".*.tmp", ".tmp.*", "frames/.tmp.*"):
        for tmp in Path(folder).glob(pattern):
            tmp.unlink(missing_ok=True)


class Schedule:
    """When to write a checkpoint: every N steps and/or every S seconds of wall clock."""

    def __init__(self, every_steps: int | None, every_seconds: float | None):
        self.every_steps, self.every_seconds = every_steps, every_seconds
        self.last = time.monotonic()

    @property
    def enabled(self) -> bool:
        return bool(self.every_steps or self.every_seconds)

    def due(self, steps: int) -> bool:
        if self.every_steps and steps % self.every_steps == 0:
            return True
        return bool(self.every_seconds) and time.monotonic() - self.last >= self.every_seconds

    def done(self):
        self.last = time.monotonic()


class StopSignals:
    """SIGINT and SIGTERM set `caught` (the loop stops at the next step boundary); a second signal of the
    same kind acts as usual (KeyboardInterrupt / termination). Outside the main thread: no handlers."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.caught, self.previous = None, {}

    def __enter__(self):
        try:
            for sig in self.SIGNALS:
                self.previous[sig] = signal.signal(sig, self._handle)
        except ValueError:  # not the main thread
            pass
        return self

    def _handle(self, sig, frame):
        self.caught = signal.Signals(sig).name
        signal.signal(sig, self.previous.get(sig, signal.SIG_DFL))

    def __exit__(self, *exc):
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)
        return False
