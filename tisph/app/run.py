"""Running a scene: validate everything first (InputError, nothing written), then step, measure and save.

Files in the output directory: config.json (all parameters, physical and derived), diagnostics.csv (one row
per output interval), summary.json (counts, timings, status, final metrics), and on a numerical failure
state_last_good.npz (the last state that passed the checks). With RunRequest.frames > 0: frames/*.png,
movie.mp4 (and movie.gif), or vtk/*.vtp with particles.pvd (see tisph/output/movie.py). checkpoint.npz (see
tisph/io/checkpoint.py) every --checkpoint-every steps / --checkpoint-seconds seconds, at the end of such a run,
and on SIGINT/SIGTERM.

Exit codes: 0 finished, or interrupted by SIGINT/SIGTERM after writing a checkpoint (summary.json status
'interrupted'; continue with --resume DIR); 2 bad input (nothing written); 3 numerical failure; 4 --resume DIR
cannot continue from DIR's checkpoint (corrupt, incomplete, of another run, or its config.json missing or
unreadable: checkpoint.CheckpointError; nothing written).
"""
from __future__ import annotations

import json
import platform
import shlex
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from tisph._version import __version__
from tisph.app.live import LiveFile, LiveParameters, parse_live
from tisph.app.memory import check_memory
from tisph.app.options import RESUMABLE, SAVED
from tisph.app.progress import advance, time_bar
from tisph.io import checkpoint, rundir
from tisph.io.provenance import git_commit
from tisph.model.grid import DomainError
from tisph.model.numerics import derive_from
from tisph.model.params import InputError, parse_res
from tisph.output.movie import FrameWriter, render_final
from tisph.scenes import SCENES
from tisph.scenes.presets import apply_preset
from tisph.sph.neighbors import NeighbourOverflow
from tisph.sph.solver import NumericalFailure, Solver, check_backend, init_taichi

EXIT_OK, EXIT_INPUT, EXIT_FAILURE, EXIT_CHECKPOINT = 0, 2, 3, checkpoint.EXIT_CHECKPOINT
LIVE_POLL_STEPS = 10  # a live-file edit takes effect within this many steps


@dataclass
class RunRequest:
    scene: str | None = None  # may come from the preset
    preset: str | None = None
    dim: int = 2
    res: int | float | None = None  # particles per reference length (the command line's string is parsed too)
    t_end: float | None = None
    overrides: dict = field(default_factory=dict)
    arch: str = "cpu"
    precision: str | None = None  # None: f64, or f32 on the SPIR-V backends (vulkan, metal), which run f32 only
    max_steps: int | None = None
    out: str | None = None
    output_interval: float | None = None
    render: bool = True
    quiet: bool = False
    frames: int = 0  # frames over [0, t_end] (PNG + mp4 when render, VTK when vtk); 0: only final.png
    vtk: bool = False
    gif: bool = False
    arrows: bool = False  # velocity arrows on the frames
    live: str | None = None  # TOML file of live parameters, re-read while running
    gui: bool = False  # the live window (tisph/windows/) with sliders for the live parameters
    gui_frames: int | None = None  # close the window after this many frames, saving the last as window.png
    checkpoint_every: int | None = None  # steps between checkpoints
    checkpoint_seconds: float | None = None  # wall-clock seconds between checkpoints
    resume: str | None = None  # set by resume_request: continue the run saved in this directory
    frame_interval: float | None = None  # a resumed run keeps its frame spacing


@dataclass
class Prepared:
    request: RunRequest
    scene: object
    values: dict
    setup: object
    numerics: object
    out: Path
    live_file: LiveFile | None = None


def resume_request(req):
    """The RunRequest of the run saved in req.resume (structural settings from its config.json, the saved
    options.SAVED from its "options"), with the options a resume may change (options.RESUMABLE) taken from
    req; and the loaded checkpoint."""
    folder = Path(req.resume)
    try:
        config = json.loads((folder / "config.json").read_text())
        scene, dim, res, params = config["scene"], config["dim"], config["res"], config["parameters"]
    except FileNotFoundError:
        if (folder / checkpoint.NAME).is_file():  # a checkpoint that cannot be continued without its settings
            raise checkpoint.CheckpointError(f"--resume {folder}: no config.json beside {checkpoint.NAME}") from None
        raise InputError(f"--resume {folder}: no config.json (not a run directory)") from None
    except OSError as err:  # the file system's (permissions, I/O), not the run's: nothing to discard
        raise InputError(f"--resume {folder}: config.json cannot be read ({type(err).__name__})") from None
    except (ValueError, KeyError, TypeError) as err:
        raise checkpoint.CheckpointError(f"--resume {folder}: config.json is unreadable "
                                         f"({type(err).__name__})") from None
    loaded = checkpoint.load(folder / checkpoint.NAME)
    saved = config.get("options", {})
    options = {k: saved[k] for k in SAVED if k in saved}
    options |= {k: getattr(req, k) for k in SAVED if k in RESUMABLE and getattr(req, k)}  # given again: replaced
    new = RunRequest(scene=scene, dim=dim, res=res, t_end=req.t_end or config["t_end"], overrides=params,
                     arch=config["arch"], precision=config["precision"], max_steps=req.max_steps, out=str(folder),
                     output_interval=config["output_interval"], quiet=req.quiet, **options)
    new.resume, new.frame_interval = str(folder), loaded[2].frame_interval
    return new, loaded


def prepare(request: RunRequest) -> Prepared:
    """Check and resolve a request without touching the disk; raises InputError on bad input. The request is
    not changed: Prepared.request is the resolved copy (preset applied, defaults filled in)."""
    req = replace(request, overrides=dict(request.overrides))
    if req.preset is not None:
        req.scene, req.overrides, req.t_end = apply_preset(req.preset, req.scene, req.overrides, req.t_end,
                                                           req.dim)
    if req.scene not in SCENES:
        raise InputError(f"unknown scene '{req.scene}': choose one of {', '.join(SCENES)}")
    scene = SCENES[req.scene]
    if req.dim not in scene.dims:
        raise InputError(f"--dim {req.dim}: scene {scene.name} runs in dimension {' or '.join(map(str, scene.dims))}")
    req.res = scene.default_res if req.res is None else req.res
    req.t_end = scene.default_t_end if req.t_end is None else req.t_end
    req.res = parse_res(req.res, scene.reference_length)  # an int when whole: res 10 runs (and prints) as before
    if not req.t_end > 0:
        raise InputError(f"--t-end {req.t_end}: allowed a positive end time")
    req.precision = check_backend(req.arch, req.precision)
    if req.max_steps is not None and req.max_steps < 1:
        raise InputError(f"--max-steps {req.max_steps}: allowed a whole number >= 1")
    if not isinstance(req.frames, int) or req.frames < 0:
        raise InputError(f"--frames {req.frames}: allowed a whole number >= 0")
    req.output_interval = req.t_end / 100 if req.output_interval is None else req.output_interval
    if not 0 < req.output_interval < float("inf"):
        raise InputError(f"--output-interval {req.output_interval}: allowed a positive time")
    check_checkpoint_options(req)
    if req.gui_frames is not None and (not req.gui or not isinstance(req.gui_frames, int) or req.gui_frames < 1):
        raise InputError(f"--gui-frames {req.gui_frames}: allowed a whole number >= 1, with --gui")
    live_file = LiveFile(req.live) if req.live else None
    initial_live = {}  # the file's values apply from t = 0 (a resumed run has them in its parameters)
    if live_file and not req.resume:
        initial_live = parse_live(scene, live_file.read())
    values = scene.resolve({**req.overrides, **initial_live})
    check_memory(scene, values, req.dim, req.res, req.arch, req.precision)  # before any particle array exists
    setup = scene.build(values, req.dim, req.res)
    numerics = derive_from(setup, values)
    out = Path(req.out or f"runs/{scene.name}-{req.dim}d")
    rundir.check_writable(out)
    return Prepared(req, scene, values, setup, numerics, out, live_file)


def check_checkpoint_options(req: RunRequest):
    every, seconds = req.checkpoint_every, req.checkpoint_seconds
    if every is not None and (not isinstance(every, int) or every < 1):
        raise InputError(f"--checkpoint-every {every}: allowed a whole number of steps >= 1")
    if seconds is not None and not (isinstance(seconds, (int, float)) and 0 < seconds < float("inf")):
        raise InputError(f"--checkpoint-seconds {seconds}: allowed a positive number of seconds")


def config_record(prep: Prepared) -> dict:
    st, req = prep.setup, prep.request
    return {
        "scene": prep.scene.name, "preset": req.preset, "dim": req.dim, "res": req.res, "t_end": req.t_end,
        "arch": req.arch, "precision": req.precision, "max_steps": req.max_steps,
        "output_interval": req.output_interval,
        "parameters": prep.values,
        "derived": {**prep.numerics.as_dict(), "n_fluid": st.n_fluid, "n_wall": st.n_wall, "u_wall": st.u_wall,
                    "alpha": st.alpha, "phases": [asdict(p) for p in st.phases], "axes": st.axes,
                    "box_lo": st.box_lo, "box_hi": st.box_hi,
                    "soluble": soluble_constants(st)},
        "options": {k: getattr(req, k) for k in SAVED},
        "command": command_line(), "version": __version__, "commit": git_commit(),
        "python": platform.python_version(),
    }


def command_line() -> str:
    """This process's command line as it can be typed again: `python -m tisph ...` for the package's entry point
    (whose sys.argv[0] Python sets to the full path of tisph/__main__.py), `tisph ...` for the console script
    (pyproject.toml [project.scripts]; sys.argv[0] its path, e.g. .venv/bin/tisph), else `python SCRIPT ...` as
    the script was given (e.g. demos/shear_drop.py); the arguments quoted for a POSIX shell."""
    program = Path(sys.argv[0])
    entry = Path(__file__).resolve().parents[1] / "__main__.py"
    if program.name == "tisph":
        return shlex.join(["tisph", *sys.argv[1:]])
    head = ["-m", "tisph"] if program.resolve() == entry else [str(program)]
    return shlex.join(["python", *head, *sys.argv[1:]])


def describe(prep: Prepared) -> str:
    n, st = prep.numerics, prep.setup
    soluble = soluble_constants(st)
    return (f"{prep.scene.name} {prep.request.dim}D: {st.n_fluid} fluid + {st.n_wall} wall particles, "
            f"dx = {n.dx:.4g}, h = {n.h:.4g}, c = {n.c_max:.4g}, p0 = {n.p0:.4g}, b = {n.b:.4g}, "
            f"dt = {n.dt_factor:g} x min(CFL {n.dt_cfl0:.3g} x {n.cfl_factor:g}, viscous {n.dt_viscous:.3g} x "
            f"{n.viscous_factor:g}, surface tension {n.dt_surface_tension:.3g} x {n.capillary_factor:g}) = "
            f"{n.dt(0.0):.3g} at rest"
            + (f", surfactant sub-step {n.surfactant_substep():.3g} (surface diffusion "
               f"{n.dt_surface_diffusion:.3g} x {n.surfactant_factor:g}; up to {n.surfactant_substeps_max} a step)"
               if n.dt_surfactant < float("inf") else "")
            + ("; soluble: " + ", ".join(f"{k} {v:.4g}" for k, v in soluble.items())
               + f", bulk diffusion dt {n.dt_bulk_diffusion:.3g}, exchange dt {n.dt_exchange:.3g}"
               if soluble else ""))


def soluble_constants(st) -> dict:
    """The derived constants of a soluble surfactant (SolubleModel.constants), {} without one."""
    model = st.surfactant.soluble if st.surfactant is not None else None
    return {} if model is None else model.constants(st.surfactant.gamma0)


def make_solver(prep: Prepared) -> tuple[str, Solver, LiveParameters]:
    """A fresh Taichi runtime on the prepared backend, the solver of the set-up and its live parameters;
    (the backend Taichi started, solver, live parameters). Shared by Runner and api.Simulation."""
    req = prep.request
    backend = init_taichi(req.arch, req.precision)
    sim = Solver(prep.setup, prep.numerics, prep.values["density_error_bound"], prep.values["curvature"])
    return backend, sim, LiveParameters(prep.scene, prep.values, req.dim, req.res, sim)


class Runner:
    """Steps a prepared scene to t_end, writing diagnostics at every output interval (and checkpoints)."""

    def __init__(self, prep: Prepared, resumed: tuple | None = None, observer=None):
        """observer(runner) is called after every step (the live window's Session); False stops the run with
        status 'closed'."""
        self.prep, self.req, self.resumed, self.observer = prep, prep.request, resumed, observer
        self.csv = rundir.DiagnosticsCSV(prep.out / "diagnostics.csv")
        self.history, self.last_good, self.sim, self.backend, self.live = [], None, None, None, None
        self.t_start, self.compiled = None, False  # wall clock at the start; the first step (compiling) done
        self.frames = FrameWriter.for_run(prep)
        self.schedule = checkpoint.Schedule(self.req.checkpoint_every, self.req.checkpoint_seconds)
        self.next_out, self.dt = self.req.output_interval, 0.0
        self.timing = {"wall_s": 0.0, "compile_s": 0.0, "step_wall_s": 0.0, "timed_steps": 0, "sessions": 1}

    def row(self, dt: float) -> dict:
        sim = self.sim
        row = {"step": sim.steps, "t": sim.t, "dt": dt}
        row.update({k: v for k, v in sim.measure().items() if k != "momentum"})
        row.update(self.live.current())
        snap = sim.snapshot()  # once per output: the scene's columns and the last good state share it
        row.update(self.prep.scene.columns(sim, self.prep.values, snap, self.last_good))
        row.update(self.prep.scene.history_columns(self.history + [row]))
        self.csv.append(row)
        self.history.append(row)
        self.last_good = snap
        return row

    def start(self):
        prep = self.prep
        self.backend, self.sim, self.live = make_solver(prep)
        if self.observer is not None:
            self.observer.attach(self)
        if self.resumed:
            self.restore(*self.resumed)
        else:
            self.row(0.0)
            self.frame()

    def run(self) -> dict:
        req = self.req
        self.t_start = time.perf_counter()
        status, failure = "ok", None
        with checkpoint.StopSignals() as signals:
            self.start()
            sim = self.sim
            bar = None if req.quiet else time_bar(req.t_end, self.prep.scene.name)
            try:
                while sim.t < req.t_end - 1e-12 and (req.max_steps is None or sim.steps < req.max_steps):
                    if signals.caught:
                        status, failure = "interrupted", f"interrupted by {signals.caught}"
                        break
                    if not self.advance(bar):
                        status = "closed"
                        break
                    if self.schedule.due(sim.steps):
                        self.save_checkpoint()
            except (NumericalFailure, NeighbourOverflow) as err:
                status, failure = "failed", str(err)
                rundir.save_state(self.prep.out / "state_last_good.npz", self.last_good)
            finally:
                if bar:
                    bar.close()
            if status == "interrupted" or (status == "ok" and self.schedule.enabled):
                self.save_checkpoint()  # before the closing row, so a resumed run's rows match an uninterrupted one
            if status in ("ok", "closed") and self.history[-1]["step"] != sim.steps:
                self.row(self.dt)
        return self.summary(status, failure)

    def advance(self, bar) -> bool:
        """One step, then live edits, the observer, a diagnostics row and a frame when due; False: the observer
        stopped the run."""
        sim, req = self.sim, self.req
        t0 = time.perf_counter()
        self.dt = sim.step()
        if self.prep.live_file and sim.steps % LIVE_POLL_STEPS == 0:
            self.poll_live()
        if self.observer is not None and not self.observer(self):
            return False
        if not self.compiled:  # the first step of a session compiles the stepping kernels
            self.compiled = True
            self.timing["compile_s"] += time.perf_counter() - self.t_start
        else:
            self.timing["step_wall_s"] += time.perf_counter() - t0
            self.timing["timed_steps"] += 1
        if sim.t >= self.next_out - 1e-12:
            self.next_out += req.output_interval
            self.row(self.dt)
            if bar:
                advance(bar, sim.t, f"step {sim.steps}")
        self.frame()
        return True

    def save_checkpoint(self):
        timing = {**self.timing, "wall_s": self.timing["wall_s"] + time.perf_counter() - self.t_start}
        runner = checkpoint.RunnerState(self.next_out, self.dt, self.history, timing, self.live.values,
                                        self.live.log, self.frames.state() if self.frames else None,
                                        self.frames.interval if self.frames else None)
        checkpoint.save(self.prep.out / checkpoint.NAME, self.sim.state(), self.last_good, runner)
        self.schedule.done()

    def restore(self, solver_state: dict, good: dict, runner: checkpoint.RunnerState):
        """Continue from a checkpoint: solver state, live values, diagnostics rows, frames, timings."""
        self.sim.load_state(solver_state)
        changed = {k: v for k, v in runner.live_values.items() if v != self.live.values.get(k)}
        if changed:
            self.live.set(**changed)
        self.live.log = [tuple(e) for e in runner.live_log]
        self.history, self.last_good = runner.history, good
        self.csv.restore(self.history)  # drops rows written after the checkpoint
        self.next_out, self.dt = runner.next_out, runner.dt
        if self.frames and runner.frames:
            self.frames.restore(runner.frames)
        self.timing = {**runner.timing, "sessions": runner.timing["sessions"] + 1}

    def poll_live(self):
        """Apply an edited live file; a bad edit is reported and the run goes on unchanged."""
        try:
            table = self.prep.live_file.changed()
            if table is None:
                return
            before = len(self.live.log)
            self.live.set(**table)
            for step, t, key, old, new in self.live.log[before:]:
                print(f"\nlive: {key} {old} -> {new} at step {step}, t = {t:.4g}", file=sys.stderr)
        except InputError as err:
            self.live.log.append((self.sim.steps, self.sim.t, "rejected", None, str(err)))
            print(f"\nlive: edit rejected, run unchanged: {err}", file=sys.stderr)

    def frame(self):
        if self.frames:
            self.frames.maybe_write(self.sim.t, self.sim.snapshot, self.history[-1])

    def render(self, wall_s: float) -> dict:
        """final.png and the movie; all rendering time (frames included) and its share of the wall time."""
        start = time.perf_counter()
        if self.req.render:
            render_final(self.last_good, self.prep, self.prep.out / "final.png")
        written = self.frames.finish() if self.frames else {}
        after = time.perf_counter() - start
        render_s = after + (self.frames.seconds if self.frames else 0.0)
        return {**written, "render_s": render_s, "render_fraction": render_s / (wall_s + after)}

    def summary(self, status, failure) -> dict:
        sim, st, tm = self.sim, self.prep.setup, self.timing
        wall_s = tm["wall_s"] + time.perf_counter() - self.t_start
        out = {"scene": self.prep.scene.name, "dim": st.dim, "n_fluid": st.n_fluid, "n_wall": st.n_wall,
               "steps": sim.steps, "t": sim.t, "wall_s": wall_s, "compile_s": tm["compile_s"],
               "step_wall_s": tm["step_wall_s"],
               "particle_steps_per_s": st.n_fluid * tm["timed_steps"] / tm["step_wall_s"]
               if tm["step_wall_s"] > 0 else None,
               "status": status, "arch": self.req.arch, "backend": self.backend, "precision": self.req.precision}
        if tm["sessions"] > 1:
            out["sessions"] = tm["sessions"]
        if self.observer is not None:
            out["window"] = self.observer.stats()
        if self.live.log:
            out["live_changes"] = [dict(zip(("step", "t", "name", "old", "new"), e)) for e in self.live.log]
        if failure:
            out["failure"] = failure
        if status != "failed":
            out.update(self.prep.scene.metrics(sim, self.prep.values, self.history))
        else:  # the failed state is no measurement, the rows before it are: e.g. the regime reached so far
            out.update(self.prep.scene.history_columns(self.history))
        return out


def run(req: RunRequest, window=None) -> tuple[int, dict | None]:
    """Validate, run and save; returns (exit code, summary). With --gui, `window(req, execute)` runs the live
    window's runs: windows.session.interactive, handed in by the launcher (cli.py), so that this layer imports
    no window."""
    try:
        resumed = None
        if req.resume:
            req, resumed = resume_request(req)
        if req.gui:
            if window is None:
                raise InputError("--gui: this entry point has no live window; use python -m tisph run --gui")
            return window(req, execute)
        prep = prepare(req)
        if resumed and len(resumed[0]["x"]) != len(prep.setup.x):
            raise checkpoint.CheckpointError(f"--resume {req.resume}: checkpoint has {len(resumed[0]['x'])} "
                                             f"particles, the saved configuration {len(prep.setup.x)}")
    except checkpoint.CheckpointError as err:  # its own code: `sweep` starts such a case afresh
        print(f"error: {err}", file=sys.stderr)
        return EXIT_CHECKPOINT, None
    except (InputError, DomainError) as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_INPUT, None
    return execute(prep, None, resumed)


def execute(prep: Prepared, observer=None, resumed: tuple | None = None) -> tuple[int, dict]:
    """Run a prepared request into its folder: config, steps, summary, pictures; (exit code, summary)."""
    req = prep.request
    prep.out.mkdir(parents=True, exist_ok=True)
    if not req.quiet:
        print(describe(prep) + (f"; resuming at step {int(resumed[0]['steps'])}" if resumed else ""))
    write_config(prep)
    runner = Runner(prep, resumed, observer)
    summary = runner.run()
    summary.update(runner.render(summary["wall_s"]))
    rundir.write_json(prep.out / "summary.json", summary)
    if summary["status"] == "failed":
        print(f"numerical failure: {summary['failure']} (last good state in {prep.out / 'state_last_good.npz'})",
              file=sys.stderr)
        return EXIT_FAILURE, summary
    if summary["status"] == "interrupted":
        print(f"{summary['failure']} at step {summary['steps']}, t = {summary['t']:.6g}: checkpoint in "
              f"{prep.out / checkpoint.NAME}; continue with: python -m tisph run --resume {prep.out}", file=sys.stderr)
        return EXIT_OK, summary
    if not req.quiet:
        print(f"{'closed' if summary['status'] == 'closed' else 'done'}: {summary['steps']} steps in "
              f"{summary['wall_s']:.1f} s ({summary['particle_steps_per_s'] or 0:.3g} particle-steps/s), rendering "
              f"{summary['render_s']:.1f} s ({100 * summary['render_fraction']:.0f} %); output in {prep.out}")
    return EXIT_OK, summary


def write_config(prep: Prepared):
    """config.json; a resumed run keeps the original record, with the new end time and its command appended."""
    record = config_record(prep)
    if prep.request.resume:
        checkpoint.remove_stale_temporaries(prep.out)
        old = json.loads((prep.out / "config.json").read_text())
        record = {**old, "t_end": record["t_end"], "max_steps": record["max_steps"], "options": record["options"],
                  "resumed": old.get("resumed", []) + [record["command"]]}
    rundir.write_json(prep.out / "config.json", record)
