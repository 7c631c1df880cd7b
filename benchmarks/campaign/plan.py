"""The GPU campaign's plan: a Job per throughput configuration, paper case and map case with the cost model's
estimate, the budget allocated among them (an R/dx per group of cases, in order of value; what does not fit is
dropped with the reason), and the plan as a table and as the record keeps it."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from campaign.cost import CostModel, model_lines
from campaign.sizes import DIM, ROWS, particles, res_for, resolve, time_steps

SIZES, TINY_SIZES = (250_000, 1_000_000, 4_000_000), (5_000,)
MARGIN = 1.1  # planned seconds = estimate x MARGIN
TINY_T_END = 0.15  # enough steps at the default time step for a table (its block error needs 10 rows)


@dataclass(frozen=True)
class Group:
    """Cases that run at one resolution (fig2: clean and surfactant, so they compare), in order of value."""
    name: str
    presets: tuple
    candidates: tuple  # R/dx, highest first
    ideal: int  # the floor the planner tries to reach before it raises anything


GROUPS = (Group("fig2", ("fig2-clean", "fig2-surfactant"), (20, 18, 16, 15, 14, 13, 12, 11, 10, 9, 8), 15),
          Group("fig7", ("fig7-tipstreaming",), (14, 13, 12, 11, 10, 9, 8), 10))
TINY_GROUPS = (Group("fig2", ("fig2-clean", "fig2-surfactant"), (4,), 4),
               Group("fig7", ("fig7-tipstreaming",), (3,), 3))


@dataclass
class Job:
    stage: str  # throughput | case
    name: str
    precision: str
    res: int | None
    n_total: int = 0
    n_fluid: int = 0
    steps: int = 0
    t_end: float | None = None
    est_s: float = 0.0
    status: str = "planned"  # planned | dropped
    note: str = ""
    group: str = ""
    surfactant: bool = False
    substep_factor: float = 1.0


def throughput_jobs(sizes, precisions, quick: bool, model: CostModel) -> list[Job]:
    scene, values, _ = resolve(None)
    jobs = []
    for size in sizes:
        res = res_for(size)
        n_total, n_fluid = particles(scene, values, res)
        for p in precisions:
            jobs.append(throughput_estimate(Job("throughput", f"3D {p} half box R/dx={res}", p, res, n_total, n_fluid),
                                            quick, model))
    return jobs


def throughput_estimate(job: Job, quick: bool, model: CostModel) -> Job:
    """The job with its steps and estimate: throughput.measure's 3D rounds of steps and bare density passes."""
    rounds, k, m = (5, 2, 2) if quick else (11, 3, 3)
    step = model.step_s(job.precision, job.n_fluid, job.n_total)
    job.steps = 4 + rounds * k  # Solver init's refresh, 3 warm-up steps, the rounds
    job.est_s = (model.startup_s + model.compile_s[job.precision] + job.steps * step
                 + (3 + rounds * m) * step / model.pass_ratio(job.precision, job.n_total))
    return job


def case_job(preset: str, res: int, precision: str, t_end: float | None, model: CostModel, group: str) -> Job:
    scene, values, preset_t_end = resolve(preset)
    return estimate_job("case", preset, scene, values, res, precision, t_end or preset_t_end, model, group)


def estimate_job(stage, name, scene, values, res, precision, t_end, model: CostModel, group: str) -> Job:
    """A run's Job: particles, steps and the cost model's seconds (start-up, compile, steps, output rows)."""
    n_total, n_fluid = particles(scene, values, res)
    ts = time_steps(scene, values, res, t_end)
    sub = 1.0 + 0.5 * (ts["surfactant_substeps"] - 1)  # each extra surfactant sub-step: about half a step (ASSUMED)
    step = model.step_s(precision, n_fluid, n_total, surfactant=ts["surfactant"]) * (sub if ts["surfactant"] else 1)
    est = (model.startup_s + model.compile_s[precision] + ts["steps"] * step
           + (min(ROWS, ts["steps"]) + 2) * model.row_s * n_total)
    note = f"dt {ts['dt']:.3g} (" + ", ".join(f"{k} {v:.3g}" for k, v in ts["limits"].items() if v < math.inf) + ")"
    return Job(stage, name, precision, res, n_total, n_fluid, ts["steps"], t_end, est, note=note, group=group,
               surfactant=ts["surfactant"], substep_factor=sub if ts["surfactant"] else 1.0)


def map_jobs(spec: Path, work: Path, model: CostModel) -> list[Job]:
    """Stage 4: a Job per case of the sweep spec (a 3D map of the drop in shear), estimated like the cases."""
    from tisph.scenes import SCENES
    from tisph.studies.sweep_spec import load

    jobs = []
    for case in load(spec, work / "map").cases:
        arg = dict(zip(case.arguments[1::], case.arguments[2::]))  # option -> its value
        if arg.get("--dim") != str(DIM):
            raise SystemExit(f"--map {spec}: a {DIM}D spec is needed (dim = {arg.get('--dim')})")
        precision = arg.get("--precision", "f64")
        jobs.append(estimate_job("map", case.name, SCENES["shear_drop"], case.parameters, float(arg["--res"]),
                                 precision, case.t_end, model, "map"))
    return jobs


def allocate(groups, cost, left: float) -> dict:
    """R/dx per group in order of value: first each group at its ideal (or the highest below it that fits),
    then each raised as far as what is left allows. cost(group, res) -> planned seconds. Returns ({group: R/dx
    or None}, seconds left)."""
    chosen = {}
    for g in groups:
        floor = [r for r in g.candidates if r <= min(g.ideal, max(g.candidates))]
        chosen[g.name] = next((r for r in floor if cost(g, r) <= left), None)
        if chosen[g.name] is not None:
            left -= cost(g, chosen[g.name])
    for g in groups:
        now = chosen[g.name]
        base = cost(g, now) if now is not None else 0.0
        for r in g.candidates:  # highest first
            if now is not None and r <= now:
                break
            if cost(g, r) - base <= left:
                left -= cost(g, r) - base
                chosen[g.name] = r
                break
    return chosen, left


def plan_cases(groups, args, model: CostModel, left: float, done: dict) -> list[Job]:
    """Jobs for the cases not yet run (done: preset -> res it ran at; its group then stays at or below that)."""
    memo = {}

    def job(preset, res, group):
        if (preset, res) not in memo:
            memo[preset, res] = case_job(preset, res, args.precision, args.t_end, model, group)
        return memo[preset, res]

    todo = []
    for g in groups:
        presets = tuple(p for p in g.presets if p in args.cases and p not in done)
        if not presets:
            continue
        ran = [done[p] for p in g.presets if p in done]
        cands = tuple(r for r in g.candidates if not ran or r <= min(ran)) or (min(ran),)
        todo.append(replace(g, presets=presets, candidates=cands))
    chosen, spare = allocate(todo, lambda g, r: sum(job(p, r, g.name).est_s * MARGIN for p in g.presets), left)
    jobs = []
    for g in todo:
        for p in g.presets:
            res = chosen[g.name]
            if res is None:
                j = replace(job(p, g.candidates[-1], g.name), status="dropped")
                j.note = (f"does not fit: needs {j.est_s * MARGIN:.0f} s at R/dx={j.res}, {max(spare, 0):.0f} s left "
                          f"of {max(left, 0):.0f} s for the cases")
            else:
                j = replace(job(p, res, g.name))
            jobs.append(j)
    return jobs


def fit_throughput(jobs: list[Job], left: float) -> float:
    for j in jobs:
        if j.est_s * MARGIN <= left:
            left -= j.est_s * MARGIN
        else:
            j.status, j.note = "dropped", f"does not fit: needs {j.est_s * MARGIN:.0f} s, {max(left, 0):.0f} s left"
    return left


def plan_table(jobs: list[Job]) -> str:
    lines = ["| stage | job | precision | R/dx | particles (total / fluid) | steps | estimate s | status |",
             "|---|---|---|---|---|---|---|---|"]
    for j in jobs:
        lines.append(f"| {j.stage} | {j.name} | {j.precision} | {j.res} | {j.n_total:,} / {j.n_fluid:,} | "
                     f"{j.steps:,} | {j.est_s:.0f} | {j.status}{': ' + j.note if j.note else ''} |")
    planned = sum(j.est_s * MARGIN for j in jobs if j.status == "planned")
    return "\n".join(lines) + f"\n\nplanned: {planned:.0f} s (estimates x {MARGIN})"


def plan_record(model: CostModel, jobs: list[Job]) -> dict:
    """A plan as campaign.json's "plans" keep it: the model's lines, the table, the jobs and the cost model."""
    return {"model": model_lines(model), "table": plan_table(jobs), "jobs": [asdict(j) for j in jobs],
            "cost_model": model.as_dict()}
