"""The GPU campaign's record: what made it (the commit, a hash of the sources, the device), campaign.json written
after every job, and campaign.md with the throughput, case and map tables and every plan."""
from __future__ import annotations

import hashlib
import json
import os
import platform
import subprocess
import time
from pathlib import Path

from _common import ROOT

OUTPUTS = ("campaign.json", "campaign.md", "throughput.png", "cases.png", "final_states.png", "map.png")  # in --out


# ---- provenance ---------------------------------------------------------------------------------------
def commit_of(explicit: str | None) -> tuple[str | None, bool | None]:
    """(commit, dirty): `explicit` (--commit) as given, else git's HEAD and whether tracked files changed, else
    $TISPH_COMMIT (a copy without .git)."""
    if explicit:
        return explicit, None
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, timeout=10)
        if sha.returncode == 0:
            return sha.stdout.strip(), bool(dirty.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        pass
    return os.environ.get("TISPH_COMMIT"), None


def source_hash() -> str:
    """sha256 over tisph/**/*.py and benchmarks/**/*.py (path and bytes): the code version where git is missing."""
    h = hashlib.sha256()
    for path in sorted(list((ROOT / "tisph").rglob("*.py")) + list((ROOT / "benchmarks").rglob("*.py"))):
        h.update(str(path.relative_to(ROOT)).encode() + b"\0" + path.read_bytes())
    return h.hexdigest()[:16]


def device_info(arch: str) -> dict:
    info = {"platform": platform.platform(), "python": platform.python_version(), "cpus": os.cpu_count(),
            "nvidia_smi": None, "name": None}
    try:
        smi = subprocess.run(["nvidia-smi", "--query-gpu=name,memory.total,driver_version", "--format=csv,noheader"],
                             capture_output=True, text=True, timeout=30)
        if smi.returncode == 0 and smi.stdout.strip():
            info["nvidia_smi"] = smi.stdout.strip()
            info["name"] = smi.stdout.strip().splitlines()[0].split(",")[0].strip()
    except (OSError, subprocess.SubprocessError):
        pass
    if info["name"] is None or arch == "cpu":
        try:
            model = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                         if line.startswith("model name"))
            info["cpu"] = model
            if arch == "cpu":
                info["name"] = model
        except (OSError, StopIteration):
            pass
    return info


# ---- tables -------------------------------------------------------------------------------------------
def throughput_table(results: list) -> str:
    if not results:
        return "(none run)"
    lines = ["| precision | R/dx | fluid particles (total) | particle-steps/s (median / best round) | ms/step | "
             "ms/density pass | step cost in density passes (of medians / median per round) | compile+warm-up s | "
             "backend |", "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        if r.get("status") != "ok":
            lines.append(f"| {r['precision']} | {r['res']} | | {r['status']} | | | | | |")
            continue
        lines.append(f"| {r['precision']} | {r['res']} | {r['n_fluid']:,} ({r['n_total']:,}) | "
                     f"{r['particle_steps_per_s'] / 1e6:.3g} M / {r['particle_steps_per_s_best_round'] / 1e6:.3g} M | "
                     f"{r['ms_per_step']:.3g} | {r['ms_per_density_pass']:.3g} | "
                     f"{r['ratio_step_to_density_pass']:.2f} / {r['ratio_median_of_rounds']:.2f} | "
                     f"{r['compile_and_warmup_s']:.1f} | {r['backend']} |")
    return "\n".join(lines)


def cases_table(rows: list) -> str:
    if not rows:
        return "(none run)"
    lines = ["| case | R/dx | fluid particles | status | t reached / T | steps | D (mean ± s.e.) | angle ° | "
             "Γ_max peak (particle / kernel-avg.) | Σm_s drift | particle-steps/s | wall s (compile) | backend |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        t, s = r.get("table") or {}, r.get("summary") or {}
        g = lambda k, f="{:.3g}": f.format(t[k]) if t.get(k) is not None else "–"  # noqa: E731
        status = r["status"] + (f": {s['failure']}" if s.get("failure") and r["status"] == "failed" else "")
        status += f": {r['note']}" if r.get("note") else ""
        d = f"{t['D_mean']:.3f} ± {t['D_sem']:.3f}" if "D_mean" in t else "–"
        a = f"{t['angle_deg_mean']:.1f} ± {t['angle_deg_sem']:.1f}" if "angle_deg_mean" in t else "–"
        n = f"{r['n_fluid']:,}" if r.get("n_fluid") else "–"
        rate = f"{r['particle_steps_per_s'] / 1e6:.3g} M" if r.get("particle_steps_per_s") else "–"
        wall = f"{s['wall_s']:.0f} ({s['compile_s']:.0f})" if s else f"{r.get('process_wall_s', 0):.0f}"
        lines.append(f"| {r['case']} | {r['res']} | {n} | {status} | {r.get('t_reached', 0):.3g} / {r['t_end']:g} | "
                     f"{r.get('steps', '–')} | {d} | {a} | {g('gamma_max_peak')} / {g('gamma_max_smooth_peak')} | "
                     f"{g('surfactant_mass_rel_drift', '{:.1e}')} | {rate} | {wall} | {r.get('backend') or '–'} |")
    return "\n".join(lines)


# ---- files --------------------------------------------------------------------------------------------
def write_record(record: dict, out: Path):
    """campaign.json (atomically), with the wall time so far; keys starting with _ stay out of it."""
    out.mkdir(parents=True, exist_ok=True)
    record["wall_s"] = time.perf_counter() - record["_start"]
    tmp = out / ".campaign.json.tmp"
    tmp.write_text(json.dumps({k: v for k, v in record.items() if not k.startswith("_")}, indent=1, default=str))
    os.replace(tmp, out / "campaign.json")


def write_markdown(record: dict, out: Path):
    dev = record["device"]
    head = [f"# 3D GPU campaign ({'tiny dry run, ' if record['tiny'] else ''}arch {record['arch']})", "",
            f"- command: `{record['command']}`", f"- commit: {record['commit']} (dirty: {record['dirty']}), "
            f"sources sha256 {record['source_sha256']}", f"- device: {dev['nvidia_smi'] or dev['name']}",
            f"- budget {record['budget_s']:.0f} s, wall {record['wall_s']:.0f} s, backends {record['backends']}", ""]
    parts = head + ["## Throughput (clean drop, half 8R x 4R x 4R box, one process per row)", "",
                    throughput_table(record["throughput"]), "",
                    "## Paper cases (3D half box; means over the last third of each run)", "",
                    cases_table(record["cases"]), ""]
    if "map" in record:
        m = record["map"]
        parts += [f"## Map: `{m['command']}` ({'timed out, ' if m['timed_out'] else ''}{m['process_wall_s']:.0f} s; "
                  "map.png)", "", "| case | status | regime | D | n_droplets | surfactant_shed | wall s |",
                  "|---|---|---|---|---|---|---|"]
        parts += [f"| {r['case']} | {r['status']} | {r['regime']} | {r['D']} | {r['n_droplets']} | "
                  f"{r['surfactant_shed']} | {r['wall_s']} |" for r in m["rows"]] + [""]
    parts += ["## Plans", ""]
    for name, plan in record["plans"].items():
        parts += [f"### {name}", "", plan["model"].replace("\n", "  \n"), "", plan["table"], ""]
    (out / "campaign.md").write_text("\n".join(parts) + "\n")
