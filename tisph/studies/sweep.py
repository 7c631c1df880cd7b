"""`python -m tisph sweep SPEC.toml`: a parameter map, each case an ordinary run directory.

The cases of the spec (tisph/studies/sweep_spec.py) run as `python -m tisph run ... --out OUT/cases/NAME --no-render
--quiet --checkpoint-seconds S`, either on a local pool (`--workers` cases at a time) or as tasks on an
existing Dask cluster (`--scheduler ADDRESS`), each on `--threads-per-case` Taichi CPU threads. Then the
table OUT/sweep.csv and OUT/sweep.json (one row per case, read from its summary.json) and the regime map
OUT/map.png; `--map-only` rewrites those three from the folders without running anything.

A case folder holds case.json (the case's arguments and parameters, its last exit code and error) besides
the run's own files. run_case() is idempotent: a case whose summary.json says ok or failed is taken as it is,
one with a checkpoint.npz resumes from it, anything else starts afresh in a cleared folder. Only a resume that
exits with checkpoint.EXIT_CHECKPOINT (the checkpoint cannot be continued from) clears the folder for a fresh
start; a resume refused otherwise (exit code 2: the memory check on a busy machine, an unwritable folder)
deletes nothing and is the case's row, to be resumed by a later call. It holds an
exclusive lock on the folder's .lock for as long as its run lives (the run inherits it), so a second
attempt at the same case, e.g. Dask's rerun of a task whose worker was lost while that worker's run goes on,
waits for the first and then takes its result. A spec that gives an existing folder another meaning is
refused before anything runs. The spec is checked without building any particle and without the memory
check (tisph/studies/sweep_spec.py): those are each case's run's, on the machine that runs it.

A row of a case that failed numerically (exit code 3) keeps what its diagnostics.csv had reached before the
failure: the regime of its last row and the other table columns of that row, which summary.json has only for
a finished run. The map draws such a case with its regime's marker under a black cross.

Exit codes: 0 every case finished (status ok, or failed: a numerical blow-up is a result of the map); 1 a
case ended otherwise (an error, an interrupted run); 2 bad input (nothing written).
"""
from __future__ import annotations

import csv
import fcntl
import io
import json
import os
import shutil
import sys
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

from tisph.analysis.regime import OUTCOMES, SHEDDING, UNCONFIRMED
from tisph.io import rundir
from tisph.io.checkpoint import EXIT_CHECKPOINT
from tisph.io.checkpoint import NAME as CHECKPOINT
from tisph.model.params import InputError
from tisph.studies.jobs import last_line, provenance, tisph_process
from tisph.studies.sweep_spec import Case, Sweep, load

COLUMNS = ("regime", "D", "n_fragments", "n_droplets", "largest_fraction", "surfactant_shed", "wall_s")  # summary.json
FINISHED = ("ok", "failed")  # summary statuses of a case that is done
EXIT_CODES = {"ok": 0, "failed": 3}  # of a finished case whose exit code was not recorded
MARKERS = {"steady": ("o", "tab:blue"), "breakup": ("X", "tab:red"), "tip_streaming": ("^", "tab:purple"),
           "mixed": ("D", "tab:orange"), SHEDDING: ("v", "tab:pink")}
# every marker class of the map: each outcome of regime.classify (an unconfirmed one drawn hollow in its
# regime's marker), a failed run without a regime, and a case not run
REGIMES = {**{r: MARKERS[r.removesuffix(UNCONFIRMED)] for r in OUTCOMES}, "failed": ("x", "black"),
           "unknown": ("s", "tab:gray")}
KEPT = ("case.json", ".lock")  # what clearing a case folder for a fresh start leaves


def read_json(path: Path) -> dict | None:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def identity(case: Case) -> dict:
    """What makes a folder this case (case.json keeps it): the run arguments and every parameter."""
    return {"arguments": list(case.arguments), "parameters": case.parameters}


def check_folders(sweep: Sweep, out: Path):
    """Refuse (InputError) a spec that would reuse a folder made for another case, or a foreign folder."""
    for case in sweep.cases:
        folder = out / "cases" / case.name
        if not folder.exists():
            continue
        saved = read_json(folder / "case.json")
        if saved is None:
            if any(p.name not in KEPT for p in folder.iterdir()):
                raise InputError(f"{folder}: exists without a readable case.json (not a case of a sweep): remove "
                                 "it or use another --out")
            continue
        new = identity(case)
        if saved.get("arguments") != new["arguments"]:
            raise InputError(f"{folder}: made for another case (arguments {' '.join(saved.get('arguments', []))}; "
                             f"the spec now gives {' '.join(new['arguments'])}): remove it or use another --out")
        old = saved.get("parameters", {})
        changed = [k for k in new["parameters"] if old.get(k) != new["parameters"][k]]
        if changed or old.keys() != new["parameters"].keys():
            k = (changed or sorted(old.keys() ^ new["parameters"].keys()))[0]
            raise InputError(f"{folder}: made for another case (parameter '{k}' = {old.get(k)!r} there, "
                             f"{new['parameters'].get(k)!r} now): remove it or use another --out")


def clear(folder: Path):
    """Empty a case folder for a fresh start, keeping case.json and the lock."""
    for entry in folder.iterdir():
        if entry.name in KEPT:
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


def last_row(path: Path) -> dict:
    """The last row of a diagnostics.csv, numbers as numbers ({} when there is none or it is unreadable)."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except (OSError, csv.Error, UnicodeDecodeError):
        return {}
    out = {}
    for key, text in (rows[-1] if rows else {}).items():
        try:
            out[key] = int(text) if text.lstrip("-").isdigit() else float(text)
        except (AttributeError, ValueError):
            out[key] = text or None
    return out


def case_row(case: Case, folder: Path) -> dict:
    """The table row of a case from its folder: axis values, status, exit code, summary values (for a
    numerical failure, whose summary has none, those of the last diagnostics row: the regime reached so far)."""
    summary = read_json(folder / "summary.json") or {}
    record = read_json(folder / "case.json") or {}
    exit_code = record.get("exit_code", EXIT_CODES.get(summary.get("status")))
    status = summary.get("status") or ("error" if exit_code not in (None, 0) else "not run")
    values = {k: summary.get(k) for k in COLUMNS}
    if status == "failed":
        reached = last_row(folder / "diagnostics.csv")
        values = {k: reached.get(k) if v is None else v for k, v in values.items()}
    return {**case.axes, "case": case.name, "status": status, "exit_code": exit_code, **values,
            "dir": f"cases/{case.name}", "message": summary.get("failure") or record.get("error")}


def run_case(case: Case, folder: str, threads: int, checkpoint_seconds: float) -> dict:
    """Bring one case to its end in `folder` and return its row: take a finished run, resume from a
    checkpoint, or start afresh. Idempotent; the folder's lock makes concurrent attempts take turns."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    lock = os.open(folder / ".lock", os.O_CREAT | os.O_RDWR, 0o644)
    try:
        fcntl.flock(lock, fcntl.LOCK_EX)
        record = read_json(folder / "case.json") or {"case": case.name, "axes": case.axes, **identity(case)}
        summary = read_json(folder / "summary.json") or {}
        if summary.get("status") not in FINISHED:
            options = ["--quiet", "--checkpoint-seconds", repr(checkpoint_seconds)]
            proc = None
            if (folder / CHECKPOINT).is_file():
                proc = tisph_process(["run", "--resume", str(folder), "--t-end", repr(case.t_end), *options],
                                     threads, pass_fds=(lock,))
            if proc is None or proc.returncode == EXIT_CHECKPOINT:  # none, or one that cannot be continued from
                clear(folder)
                rundir.write_json(folder / "case.json", record)
                proc = tisph_process([*case.arguments, "--out", str(folder), "--no-render", *options], threads,
                                     pass_fds=(lock,))
            record.update(exit_code=proc.returncode, error=last_line(proc) if proc.returncode else None)
            rundir.write_json(folder / "case.json", record)
        return case_row(case, folder)
    finally:
        os.close(lock)


def error_row(case: Case, err: BaseException) -> dict:
    """The row of a case whose task raised instead of returning (e.g. Dask gave up on it)."""
    return {**case.axes, "case": case.name, "status": "error", "exit_code": None, **dict.fromkeys(COLUMNS),
            "dir": f"cases/{case.name}", "message": f"{type(err).__name__}: {err}"}


def connect(address: str):
    """A dask.distributed Client of the cluster at `address` (InputError if Dask is missing or unreachable)."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise InputError("--scheduler needs Dask, which is not installed: pip install -e '.[cluster]'") from None
    try:
        return Client(address, timeout="20s")
    except (OSError, TimeoutError, ValueError) as err:
        raise InputError(f"--scheduler {address}: cannot connect ({type(err).__name__}: {err})") from None


def execute(sweep: Sweep, out: Path, workers: int, threads: int, checkpoint_seconds: float, client) -> list:
    """Every case through run_case, on the local pool or the Dask client, with a progress bar; the rows in
    the spec's order."""
    from tqdm import tqdm

    pool = None
    if client is None:
        pool = ThreadPoolExecutor(workers)  # each case is its own process; a thread waits for it
        submit, completed = pool.submit, as_completed
    else:
        from dask.distributed import as_completed as completed

        def submit(*args):
            return client.submit(*args, pure=False)  # a task per case and call, not a cached result

    rows = {}
    try:
        futures = {submit(run_case, case, str((out / "cases" / case.name).resolve()), threads, checkpoint_seconds):
                   case for case in sweep.cases}
        with tqdm(total=len(futures), unit="case", desc="sweep", file=sys.stderr) as bar:
            for future in completed(list(futures)):
                case = futures[future]
                try:
                    rows[case.name] = future.result()
                except Exception as err:  # the task itself raised: recorded, the sweep goes on
                    rows[case.name] = error_row(case, err)
                bar.set_postfix_str(f"{case.name}: {rows[case.name]['status']}", refresh=False)
                bar.update()
    finally:
        if pool:
            pool.shutdown(cancel_futures=True)
    return [rows[case.name] for case in sweep.cases]


def fmt(value) -> str:
    if value is None:
        return "-"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def write_table(sweep: Sweep, rows: list, out: Path) -> str:
    """OUT/sweep.csv and OUT/sweep.json (atomic), and the table as text."""
    header = [*sweep.axis_names, "status", "exit_code", *COLUMNS, "dir", "message"]
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(header)
    writer.writerows([["" if r[k] is None else r[k] for k in header] for r in rows])
    rundir.atomic_write(out / "sweep.csv", buf.getvalue())
    rundir.write_json(out / "sweep.json", {**provenance("python -m tisph"), "spec": str(sweep.path),
                                           "what": sweep.label, "axes": list(sweep.axis_names), "rows": rows})
    shown = header[:-2]
    cells = [shown] + [[fmt(r[k]) for k in shown] for r in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(shown))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in cells)


def regime(row: dict) -> str:
    """The row's marker class: its regime (for a numerical failure the one reached before it), else failed for a
    numerical failure, else unknown."""
    if row["regime"] in REGIMES and row["regime"] not in ("failed", "unknown"):
        return row["regime"]
    return "failed" if row["status"] == "failed" else "unknown"


def positions(values: list) -> tuple:
    """(coordinates, log scale?, tick labels or None) of one axis: numbers as they are (log when they span
    more than 10x), anything else as categories."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        positive = all(v > 0 for v in values)
        return values, positive and max(values) > 10 * min(values), None
    labels = list(dict.fromkeys(map(str, values)))
    return [labels.index(str(v)) for v in values], False, labels


def draw_map(sweep: Sweep, rows: list, path: Path):
    """The regime map: a marker per case over the first two axes (one axis: along x)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = sweep.axis_names[:2]
    fig, ax = plt.subplots(figsize=(6.4, 4.8 if len(names) == 2 else 2.6))
    coords = []
    for axis, name in zip("xy", names):
        values, log, labels = positions([r[name] for r in rows])
        coords.append(values)
        getattr(ax, f"set_{axis}label")(name)
        if log:
            getattr(ax, f"set_{axis}scale")("log")
        if labels:
            getattr(ax, f"set_{axis}ticks")(range(len(labels)), labels)
    if len(names) == 1:
        coords.append([0] * len(rows))
        ax.set_yticks([])
    classes = [regime(r) for r in rows]
    for cls, (marker, colour) in REGIMES.items():
        picked = [i for i, c in enumerate(classes) if c == cls]
        if picked:
            hollow = {"facecolors": "none", "edgecolors": colour} if cls.endswith(UNCONFIRMED) else {"color": colour}
            ax.scatter([coords[0][i] for i in picked], [coords[1][i] for i in picked], marker=marker, s=70,
                       label=cls.replace(UNCONFIRMED, " (unconfirmed)").replace("_", " "), **hollow)
    after = [i for i, (r, c) in enumerate(zip(rows, classes)) if r["status"] == "failed" and c != "failed"]
    if after:  # failed numerically after reaching a regime: its marker under a cross
        ax.scatter([coords[0][i] for i in after], [coords[1][i] for i in after], marker="x", s=110, color="black",
                   label="failed after the regime marked")
    more = f" (axes {', '.join(names)} of {len(sweep.axis_names)})" if len(sweep.axis_names) > 2 else ""
    ax.set_title(f"{sweep.path.stem}: {sweep.label}, {len(rows)} cases{more}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    os.replace(tmp, path)


def check_options(workers, threads_per_case, scheduler, checkpoint_seconds):
    if workers is not None and scheduler:
        raise InputError("--workers is for the local pool; with --scheduler the cluster's workers run the cases")
    if workers is not None and workers < 1:
        raise InputError(f"--workers {workers}: allowed a whole number >= 1")
    if threads_per_case < 1:
        raise InputError(f"--threads-per-case {threads_per_case}: allowed a whole number >= 1")
    if not 0 < checkpoint_seconds < float("inf"):
        raise InputError(f"--checkpoint-seconds {checkpoint_seconds}: allowed a positive number of seconds")


def default_out(spec, res=None, t_end=None, arch=None) -> Path:
    """runs/sweep-SPEC_STEM, with -resR / -tT / -ARCH where the command line replaces the spec's value."""
    return Path("runs/sweep-" + Path(spec).stem + (f"-res{res:g}" if res is not None else "")
                + (f"-t{t_end:g}" if t_end is not None else "") + (f"-{arch}" if arch is not None else ""))


def sweep(spec, out=None, workers=None, threads_per_case=1, scheduler=None, checkpoint_seconds=60.0,
          map_only=False, res=None, t_end=None, arch=None) -> int:
    """Check the spec and the folders, run the cases (unless map_only), write the table and the map.
    `res`, `t_end` and `arch` replace the spec's (the same map at another resolution, length or backend)."""
    check_options(workers, threads_per_case, scheduler, checkpoint_seconds)
    out = Path(out or default_out(spec, res, t_end, arch))
    rundir.check_writable(out)
    plan = load(spec, out, {"res": res, "t_end": t_end, "arch": arch})
    check_folders(plan, out)
    if map_only:
        if not (out / "cases").is_dir():
            raise InputError(f"--map-only: {out} has no cases/ folder (nothing of this sweep has run)")
        rows = [case_row(case, out / "cases" / case.name) for case in plan.cases]
    else:
        client = connect(scheduler) if scheduler else None
        try:
            (out / "cases").mkdir(parents=True, exist_ok=True)
            rows = execute(plan, out, workers or 1, threads_per_case, checkpoint_seconds, client)
        except KeyboardInterrupt:
            print(f"sweep interrupted; the same command resumes it ({out})", file=sys.stderr)
            return 130
        finally:
            if client is not None:
                client.close()
    print(write_table(plan, rows, out))
    draw_map(plan, rows, out / "map.png")
    unfinished = [r["case"] for r in rows if r["status"] not in FINISHED]
    failed = sum(r["status"] == "failed" for r in rows)
    print(f"sweep: {len(rows)} cases, {len(rows) - failed - len(unfinished)} ok, {failed} failed numerically, "
          f"{len(unfinished)} unfinished; wrote {out / 'sweep.csv'}, {out / 'sweep.json'}, {out / 'map.png'}")
    if unfinished and not map_only:
        print(f"sweep: not finished: {', '.join(unfinished)}", file=sys.stderr)
        return 1
    return 0
