"""Hot-swappable parameters: validated changes between steps, from Python or from a watched TOML file.

Only parameters declared `live` by the scene may change (Ca, Re, Pe_s, beta, ...). A change is validated like
a start-up value (range, type, consistency), the scene is rebuilt on paper to derive the new physical
constants and numerics (viscosities, surface tension, sound speed, background pressure, dt limits), and the
solver copies those scalars into its fields: nothing is recompiled. A rejected change leaves the run as it was.
"""
from __future__ import annotations

import os
import tomllib
from pathlib import Path

from tisph.app.options import STRUCTURAL
from tisph.model.numerics import derive_from
from tisph.model.params import InputError


def live_names(scene) -> list:
    return [p.name for p in scene.params.params if p.live]


def parse_live(scene, changes: dict) -> dict:
    """Typed values of live parameters; InputError for unknown, structural or out-of-range ones."""
    params, names = scene.params.by_name, ", ".join(live_names(scene))
    parsed = {}
    for key, raw in changes.items():
        if key in STRUCTURAL or (key in params and not params[key].live):
            raise InputError(f"parameter '{key}' is structural and cannot change while running (live: {names})")
        if key not in params:
            raise InputError(f"unknown live parameter '{key}': allowed {names}")
        parsed[key] = params[key].parse(raw)
    return parsed


class LiveParameters:
    def __init__(self, scene, values: dict, dim: int, res: int, sim):
        self.scene, self.values, self.dim, self.res, self.sim = scene, dict(values), dim, res, sim
        self.log = []  # (step, t, name, old, new)

    def current(self) -> dict:
        return {name: self.values[name] for name in live_names(self.scene)}

    def set(self, **changes) -> dict:
        """Apply validated changes between steps; raises InputError and changes nothing if any is bad."""
        parsed = parse_live(self.scene, changes)
        values = {**self.values, **parsed}
        setup = self.scene.build(values, self.dim, self.res)
        numerics = derive_from(setup, values)
        self.sim.retune(setup, numerics)
        for key, new in parsed.items():
            if new != self.values[key]:
                self.log.append((self.sim.steps, self.sim.t, key, self.values[key], new))
        self.values = values
        return parsed


class LiveFile:
    """A TOML file of live parameters, re-read when its modification time changes."""

    def __init__(self, path):
        self.path = Path(path)
        if not self.path.parent.is_dir():
            raise InputError(f"--live {path}: directory '{self.path.parent}' does not exist")
        self.stamp = None

    def read(self) -> dict:
        """The current table (empty if the file does not exist yet); InputError on bad syntax."""
        self.stamp = self._stamp()
        if self.stamp is None:
            return {}
        try:
            return tomllib.loads(self.path.read_text())
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
            raise InputError(f"live file {self.path}: {err}") from None

    def _stamp(self):
        try:
            st = os.stat(self.path)
            return st.st_mtime_ns, st.st_size
        except FileNotFoundError:
            return None

    def changed(self) -> dict | None:
        """The file's table when it changed since the last call (raises InputError on bad syntax)."""
        stamp = self._stamp()
        if stamp is None or stamp == self.stamp:
            return None
        return self.read()
