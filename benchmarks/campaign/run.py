"""The GPU campaign's run: each job a child process under a timeout that keeps the campaign inside its budget
(a throughput configuration as `benchmarks/throughput.py --worker`, a case as `python -m tisph run`, the map as
`python -m tisph sweep`), read back into a row of the record; and the stages in order, re-planned before each
job with what the ones before it measured."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from _common import ROOT, load_run, tabulate
from campaign.cost import CostModel
from campaign.plan import MARGIN, Job, plan_cases, plan_record, throughput_estimate
from campaign.report import write_record
from campaign.sizes import DIM, ROWS, TERMS
from tisph.studies.jobs import wait

BACKENDS = {"cuda": "cuda", "cpu": "x64", "vulkan": "vulkan", "metal": "metal"}  # --arch -> Taichi's backend


@dataclass(frozen=True)
class Clock:
    """The campaign's wall time: started at `start` (time.perf_counter), `budget_s` for everything, of which
    `reserve` seconds are kept for the tables and pictures."""
    start: float
    budget_s: float
    reserve: float

    def remaining(self) -> float:
        return self.start + self.budget_s - time.perf_counter() - self.reserve

    def stamp(self) -> str:
        return f"[{time.perf_counter() - self.start:5.0f} s]"


# ---- children -----------------------------------------------------------------------------------------
def child_env() -> dict:
    return dict(os.environ, TI_SKIP_VERSION_CHECK="ON", PYTHONUNBUFFERED="1")


def run_throughput(job: Job, args, timeout: float) -> dict:
    """One throughput configuration: throughput.py's measure in its --worker process, on the half box."""
    cfg = {"dim": DIM, "precision": job.precision, "terms": TERMS, "res": job.res}
    cmd = [sys.executable, str(ROOT / "benchmarks" / "throughput.py"), "--worker", json.dumps(cfg), "--arch", args.arch]
    cmd += ["--quick"] if args.tiny else []  # throughput.measure's quick rounds
    log = args.work / f"throughput-{job.precision}-res{job.res}.log"
    start = time.perf_counter()
    with open(log, "w") as f:
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=f, stderr=subprocess.STDOUT, env=child_env())
        rc, timed_out = wait(proc, timeout, grace=5.0)
    text = log.read_text(errors="replace")
    wall = time.perf_counter() - start
    for line in text.splitlines():
        if line.startswith("RESULT "):
            return {**json.loads(line[7:]), "status": "ok", "process_wall_s": wall, "box": "half 8R x 4R x 4R"}
    return {"precision": job.precision, "res": job.res, "status": "timeout" if timed_out else "failed",
            "exit": rc, "process_wall_s": wall, "timeout_s": timeout, "log_tail": text[-1500:]}


def run_case(job: Job, args, timeout: float, grace: float) -> dict:
    out = args.work / job.name
    if out.exists():
        shutil.rmtree(out)
    cmd = [sys.executable, "-m", "tisph", "run", "--preset", job.name, "--dim", str(DIM), "--res", str(job.res),
           "--set", "half_y=true", "--t-end", f"{job.t_end:g}", "--arch", args.arch, "--precision", job.precision,
           "--out", str(out), "--output-interval", f"{job.t_end / ROWS:g}", "--no-render", "--quiet",
           "--checkpoint-seconds", "1e9"]  # 1e9: one checkpoint, at the end (for final_states.png)
    log = args.work / f"{job.name}.log"
    start = time.perf_counter()
    with open(log, "w") as f:
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=f, stderr=subprocess.STDOUT, env=child_env())
        rc, timed_out = wait(proc, timeout, grace)
    wall = time.perf_counter() - start
    row = {"case": job.name, "preset": job.name, "res": job.res, "precision": job.precision, "t_end": job.t_end,
           "command": " ".join(["python"] + cmd[1:]), "exit": rc, "timed_out": timed_out, "timeout_s": timeout,
           "process_wall_s": wall, "estimate_s": job.est_s, "dir": str(out), "surfactant": job.surfactant,
           "substep_factor": job.substep_factor, "log_tail": log.read_text(errors="replace")[-1500:]}
    row.update(case_report(out))
    if timed_out:
        row["status"] = "timeout"
    return row


def case_report(out: Path) -> dict:
    """paper_cases' row (window: the last third of what ran), the summary, and the diagnostics so far."""
    report = {}
    if (out / "diagnostics.csv").exists():
        from tisph.io.results import read_diagnostics

        col = read_diagnostics(out / "diagnostics.csv")
        keep = ("t", "D", "angle_deg", "gamma_max", "gamma_max_smooth", "surfactant_mass", "n_fragments")
        report["diagnostics"] = {k: [round(float(v), 6) for v in col[k]] for k in keep if k in col}
        report["rows"] = len(col["t"])
        report["t_reached"] = float(col["t"][-1]) if len(col["t"]) else 0.0
    if not (out / "summary.json").exists():
        return {**report, "status": "no summary"}
    run = load_run(out)
    s = run["summary"]
    s["rows"] = report.get("rows", ROWS)
    report.update(summary=s, backend=s.get("backend"), status=s["status"], n_fluid=s["n_fluid"],
                  n_wall=s["n_wall"], steps=s["steps"], particle_steps_per_s=s["particle_steps_per_s"])
    t = run["columns"]["t"]
    for window in ((2 * t[-1] / 3, t[-1]), (0.0, t[-1])):  # the last third; the whole run if that is too short
        try:
            report["table"] = tabulate(run, window)
            break
        except SystemExit as err:
            report["table_note"] = str(err)
    return report


def run_map(spec: Path, args, timeout: float, grace: float) -> dict:
    """Stage 4: the sweep in its own session under the timeout, then its table and map of what finished."""
    out = args.work / "map"
    sweep = [sys.executable, "-m", "tisph", "sweep", str(spec), "--out", str(out)]
    log = args.work / "map.log"
    start = time.perf_counter()
    with open(log, "w") as f:
        proc = subprocess.Popen([*sweep, "--workers", "1"], cwd=ROOT, stdout=f, stderr=subprocess.STDOUT,
                                env=child_env(), start_new_session=True)
        rc, timed_out = wait(proc, timeout, grace, group=True)
        drawn = subprocess.run([*sweep, "--map-only"], cwd=ROOT, stdout=f, stderr=subprocess.STDOUT, env=child_env())
    table = json.loads((out / "sweep.json").read_text()) if (out / "sweep.json").exists() else {}
    if (out / "map.png").exists():
        shutil.copy(out / "map.png", args.out / "map.png")
    return {"spec": str(spec), "command": " ".join(["python"] + sweep[1:]), "exit": rc, "map_only_exit":
            drawn.returncode, "timed_out": timed_out, "timeout_s": timeout,
            "process_wall_s": time.perf_counter() - start,
            "rows": table.get("rows", []), "log_tail": log.read_text(errors="replace")[-1500:]}


# ---- stages -------------------------------------------------------------------------------------------
def throughput_stage(jobs: list[Job], args, model: CostModel, record: dict, clock: Clock) -> bool:
    """Stage 1, each job re-estimated with what the ones before it measured; the model then learns them all.
    True when Taichi ran on another backend than --arch asked (the campaign stops there)."""
    wrong_backend = False
    for job in jobs:
        model.learn_throughput([r for r in record["throughput"] if r.get("status") == "ok"], "this run")
        throughput_estimate(job, args.tiny, model)
        if job.status != "planned":
            record["throughput"].append({"precision": job.precision, "res": job.res, "status": "dropped",
                                         "note": job.note})
            continue
        if job.est_s > clock.remaining():
            record["throughput"].append({"precision": job.precision, "res": job.res, "status": "dropped",
                                         "note": f"needs {job.est_s:.0f} s, {clock.remaining():.0f} s left"})
            continue
        timeout = min(max(3 * job.est_s, job.est_s + 60), clock.remaining())
        print(f"{clock.stamp()} throughput {job.name} (estimate {job.est_s:.0f} s, timeout {timeout:.0f} s)",
              flush=True)
        r = run_throughput(job, args, timeout)
        record["throughput"].append(r)
        if r["status"] == "ok":
            record["backends"].append(r["backend"])
            print(f"    {r['particle_steps_per_s'] / 1e6:.3g} M particle-steps/s, {r['ms_per_step']:.3g} ms/step, "
                  f"{r['ratio_step_to_density_pass']:.2f} density passes, backend {r['backend']}", flush=True)
            if r["backend"] != BACKENDS[args.arch]:
                wrong_backend = True
        else:
            record["errors"].append(f"throughput {job.name}: {r['status']}")
            print(f"    {r['status']}: {r['log_tail'][-400:]}", flush=True)
        write_record(record, args.out)
        if wrong_backend:
            break
    model.learn_throughput([r for r in record["throughput"] if r.get("status") == "ok"], "this run")
    return wrong_backend


def case_stage(groups, args, model: CostModel, record: dict, clock: Clock, grace: float, map_reserve: float) -> bool:
    """Stages 2 and 3: re-planned before every case with what has been measured, until none is left that fits
    (those are recorded as dropped). True when Taichi ran on another backend than --arch asked."""
    done: dict = {}
    replans = 0
    wrong_backend = False
    while not wrong_backend:
        jobs = plan_cases(groups, args, model, clock.remaining() - grace - map_reserve, done)
        if not any(j.status == "planned" for j in jobs):
            for j in jobs:
                done[j.name] = j.res
                record["cases"].append({"case": j.name, "res": j.res, "precision": j.precision, "t_end": j.t_end,
                                        "status": "dropped", "note": j.note, "process_wall_s": 0.0,
                                        "estimate_s": j.est_s})
            break
        replans += 1
        record["plans"][f"before case {replans}"] = plan_record(model, jobs)
        job = next(j for j in jobs if j.status == "planned")
        later = sum(j.est_s * MARGIN for j in jobs if j.status == "planned" and j is not job)
        timeout = clock.remaining() - grace - later - map_reserve
        if args.case_timeout_s:
            timeout = min(timeout, args.case_timeout_s)
        print(f"{clock.stamp()} {job.name} R/dx={job.res}: {job.n_fluid:,} fluid particles, "
              f"~{job.steps:,} steps (estimate {job.est_s:.0f} s, timeout {timeout:.0f} s)", flush=True)
        r = run_case(job, args, timeout, grace)
        done[job.name] = job.res
        record["cases"].append(r)
        if r.get("backend"):
            record["backends"].append(r["backend"])
            wrong_backend = r["backend"] != BACKENDS[args.arch]
        if "summary" not in r or r["status"] == "failed":  # no summary, or a numerical failure (exit 3)
            record["errors"].append(f"case {job.name}: {r['status']} (exit {r['exit']})")
        if "summary" in r:
            model.learn_case(r, "this run")
        t = r.get("table") or {}
        print(f"    {r['status']}: t = {r.get('t_reached', 0):.3g}, {r.get('steps', 0)} steps, "
              f"{(r.get('particle_steps_per_s') or 0) / 1e6:.3g} M particle-steps/s"
              + (f", D = {t['D_mean']:.3f}, angle {t['angle_deg_mean']:.1f}" if "D_mean" in t else ""), flush=True)
        write_record(record, args.out)
    return wrong_backend


def map_stage(jobs: list[Job], args, record: dict, clock: Clock, grace: float):
    """Stage 4: the map's sweep with the time that is left."""
    timeout = clock.remaining() - grace
    print(f"{clock.stamp()} map {args.map}: {len(jobs)} cases (estimate {sum(j.est_s for j in jobs):.0f} s, "
          f"timeout {timeout:.0f} s)", flush=True)
    record["map"] = run_map(Path(args.map), args, timeout, grace)
    done_rows = [r for r in record["map"]["rows"] if r["status"] in ("ok", "failed")]
    print(f"    {len(done_rows)} of {len(jobs)} cases finished: "
          + ", ".join(f"{r['case']} {r['regime']}" for r in done_rows), flush=True)
    if record["map"]["map_only_exit"] != 0:
        record["errors"].append(f"map: the table/map of {args.map} could not be drawn")
    write_record(record, args.out)
