"""The GPU campaign's cost model: seconds per step of a run at a particle count and precision, from what was
measured (stage 1's throughput children, finished cases, an earlier campaign.json), else an ASSUMED rate; the
compile, start-up and output-row costs of a process; and what each number rests on (model_lines)."""
from __future__ import annotations

import json
import math
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

from _common import ROOT
from campaign.sizes import DIM, PRECISIONS, ROWS

# what is assumed until measured (every use is flagged ASSUMED in the plan)
ASSUMED_RATE = {"cuda": {"f32": 50e6, "f64": 25e6}}  # the GPU targets, fluid particle-steps/s
ASSUMED_COMPILE_S = {"cuda": 30.0, "cpu": 8.0}  # ti.init + build + first steps of one process
ASSUMED_STARTUP_S = 3.0  # interpreter, imports, set-up
ASSUMED_ROW_S = 1.2e-6  # seconds per particle per diagnostics row (measured on the CPU here)
ASSUMED_PASS_RATIO = 2.2  # step / bare density pass (3D, benchmarks/results/throughput.json)
ASSUMED_SURFACTANT = 1.2  # step cost with surfactant / without (2D CPU, throughput.json)


@dataclass
class CostModel:
    arch: str
    rates: dict = field(default_factory=dict)  # precision -> [{n_total, step_s, pass_ratio, source}]
    assumed_rate: dict = field(default_factory=dict)  # precision -> fluid particle-steps/s
    compile_s: dict = field(default_factory=dict)  # precision -> seconds
    startup_s: float = ASSUMED_STARTUP_S
    row_s: float = ASSUMED_ROW_S
    surfactant: float = ASSUMED_SURFACTANT
    notes: dict = field(default_factory=dict)  # what each number rests on

    @classmethod
    def initial(cls, arch: str, tiny: bool, out: Path) -> "CostModel":
        model = cls(arch)
        model.notes = {"rate": f"ASSUMED {cls._assumed_rates(model)}", "compile": "ASSUMED",
                       "startup": "ASSUMED", "rows": "ASSUMED (CPU measurement)", "surfactant": "ASSUMED (2D CPU)"}
        model.compile_s = {p: ASSUMED_COMPILE_S.get(arch, 30.0) for p in PRECISIONS}
        earlier = out / "campaign.json"
        if earlier.exists():
            try:
                rec = json.loads(earlier.read_text())
                if rec.get("arch") == arch and rec.get("tiny") == tiny and rec.get("throughput"):
                    model.learn_throughput(rec["throughput"], f"earlier run {earlier} ({rec.get('commit')})")
                    for row in rec.get("cases", []):
                        model.learn_case(row, f"earlier run {earlier}")
            except (ValueError, KeyError, TypeError) as err:
                print(f"gpu_campaign: ignoring {earlier}: {err}", file=sys.stderr)
        return model

    @staticmethod
    def _assumed_rates(model) -> str:
        if model.arch in ASSUMED_RATE:
            model.assumed_rate = dict(ASSUMED_RATE[model.arch])
            return ("the issue's GPU targets: " + ", ".join(f"{p} {r / 1e6:g} M particle-steps/s"
                                                            for p, r in model.assumed_rate.items()))
        path = ROOT / "benchmarks" / "results" / "throughput.json"
        try:
            rec = json.loads(path.read_text())
            for r in rec.get("main") or rec["results"]:  # the section of throughput.py's main configurations
                if r["dim"] == DIM and r["terms"] == "surface_tension" and r.get("kernel", "quintic") == "quintic":
                    model.assumed_rate[r["precision"]] = r["particle_steps_per_s"]
            return (f"the CPU rates of {path.relative_to(ROOT)} (commit {rec.get('commit')}, 3D surface_tension, "
                    f"{rec.get('machine', {}).get('cpus')} cpus): " + ", ".join(
                        f"{p} {r / 1e6:.3g} M particle-steps/s" for p, r in model.assumed_rate.items()))
        except (OSError, ValueError, KeyError):
            model.assumed_rate = {"f32": 1e5, "f64": 1e5}
            return "a guessed CPU rate of 0.1 M particle-steps/s (no benchmarks/results/throughput.json)"

    def learn_throughput(self, results: list, source: str):
        rows = [r for r in results if r.get("ms_per_step")]
        for p in PRECISIONS:
            mine = [r for r in rows if r["precision"] == p]
            if not mine:
                continue
            self.rates[p] = [{"n_total": r["n_total"], "step_s": r["ms_per_step"] * 1e-3,
                              "pass_ratio": r["ratio_step_to_density_pass"], "source": source} for r in mine]
            self.compile_s[p] = max(r["compile_and_warmup_s"] for r in mine)
        if rows:
            for p in PRECISIONS:  # not measured yet: the other precision's compile time is the better guess
                if not any(r["precision"] == p for r in rows):
                    self.compile_s[p] = max(r["compile_and_warmup_s"] for r in rows)
            self.notes["rate"] = f"measured, {source}"
            self.notes["compile"] = f"measured (largest compile + warm-up of a throughput child), {source}"

    def learn_case(self, row: dict, source: str):
        """A finished (or interrupted) case: its compile, start-up and output-row cost; a clean case's step time
        becomes a rate point at its size, a surfactant case's sets the surfactant factor (against the clean
        rate at its size)."""
        s = row.get("summary") or {}
        timed = s.get("timed_steps") or s.get("steps", 0) - 1  # the runner times every step but the first
        if timed < 1 or not s.get("step_wall_s"):
            return
        n, p, step = s["n_fluid"] + s["n_wall"], row["precision"], s["step_wall_s"] / timed
        self.compile_s[p] = max(self.compile_s.get(p, 0.0), s["compile_s"])
        self.row_s = max(0.0, s["wall_s"] - s["compile_s"] - s["step_wall_s"]) / max(1, s.get("rows", ROWS)) / n
        if row.get("process_wall_s"):
            self.startup_s = max(1.0, row["process_wall_s"] - s["wall_s"])
        self.notes.update(compile=f"measured by case {row['case']}, {source}", rows=f"measured by {row['case']}",
                          startup=f"measured by {row['case']}")
        if not row.get("surfactant"):
            points = [r for r in self.rates.get(p, []) if r["n_total"] != n]
            self.rates[p] = points + [{"n_total": n, "step_s": step, "pass_ratio": self.pass_ratio(p, n),
                                       "source": f"case {row['case']}, {source}"}]
        elif self.rates.get(p):
            clean = self.step_s(p, s["n_fluid"], n) * row.get("substep_factor", 1.0)
            self.surfactant = step / clean
            self.notes["surfactant"] = f"measured by {row['case']} against the clean rate at its size"

    def step_s(self, precision: str, n_fluid: int, n_total: int, surfactant: bool = False) -> float:
        """Seconds per step: measured points (n, t) joined by straight lines (a fixed cost per step plus a cost
        per particle), extended below the smallest along the first segment (when its fixed cost is >= 0) and
        proportionally above the largest; the ASSUMED rate where nothing is measured."""
        factor = self.surfactant if surfactant else 1.0
        pts = sorted((r["n_total"], r["step_s"]) for r in self.rates.get(precision, []))
        if not pts:
            rate = self.assumed_rate.get(precision) or min(self.assumed_rate.values())
            return factor * n_fluid / rate
        if len(pts) == 1 or n_total >= pts[-1][0]:
            n0, t0 = min(pts, key=lambda q: abs(math.log(q[0] / n_total))) if len(pts) == 1 else pts[-1]
            return factor * t0 * n_total / n0
        i = max([j for j in range(len(pts) - 1) if pts[j][0] <= n_total] or [0])
        (n0, t0), (n1, t1) = pts[i], pts[i + 1]
        slope = (t1 - t0) / (n1 - n0)
        if n_total < n0 and (slope <= 0 or t0 - slope * n0 < 0):  # no fixed cost to extend: proportional
            n0, t0 = min(pts, key=lambda q: abs(math.log(q[0] / n_total)))
            return factor * t0 * n_total / n0
        return factor * (t0 + slope * (n_total - n0))

    def pass_ratio(self, precision: str, n_total: int) -> float:
        if self.rates.get(precision):
            return min(self.rates[precision], key=lambda r: abs(math.log(r["n_total"] / n_total)))["pass_ratio"]
        return ASSUMED_PASS_RATIO

    def as_dict(self) -> dict:
        return asdict(self)


def model_lines(model: CostModel) -> str:
    """The model as the plan prints it: the rates per precision, compile, start-up, output rows, surfactant."""
    rates = []
    for p in PRECISIONS:
        if model.rates.get(p):
            rates.append(p + ": " + ", ".join(f"{r['n_total']:,} particles {r['step_s'] * 1e3:.3g} ms"
                                              for r in sorted(model.rates[p], key=lambda r: r["n_total"])))
    return "\n".join([f"rate: {model.notes['rate']}" + (f" [per step: {'; '.join(rates)}]" if rates else ""),
                      f"compile per process: {', '.join(f'{p} {s:.0f} s' for p, s in model.compile_s.items())} "
                      f"({model.notes['compile']})",
                      f"start-up {model.startup_s:.1f} s ({model.notes['startup']}); output rows "
                      f"{model.row_s * 1e6:.2f} us per particle per row ({model.notes['rows']}); surfactant step cost "
                      f"x{model.surfactant:.2f} ({model.notes['surfactant']})"])
