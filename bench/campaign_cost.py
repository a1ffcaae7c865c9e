"""What a campaign cost (or, while it runs, will cost): wall time from its first run's start to its last run's
end, the summed per-run engine time, and the cost per simulated second, read from the
runs' meta.json (``started``, ``finished``, ``wall_time_s``, ``cpu_time_s``, ``n_steps``).
The simulated time of a run is its steps times the time step (a run the stop rule ended
early simulated less than settle_time + duration). ``--loadlog FILE`` (lines
``<unix time> <contents of /proc/loadavg>``, written every few seconds while the campaign
ran; repeatable) adds the load average over the campaign's span: the wall time is only as
good as the machine was quiet.

A campaign grown in passes (seeds added later, a resumed sweep) is split into passes where
no run was running for more than PASS_GAP_S; its wall time ``span_s`` is the sum of the
passes' spans (first start to last end in each), and each pass is reported on its own.

Usage: python bench/campaign_cost.py CAMPAIGN_DIR --name paper_campaign [--role sweep] [--loadlog F]
Writes ``bench/results/<name>.json`` and ``.md`` (``--results DIR``: into DIR instead, as
scripts/publish_paper.py does, whose publication is not a benchmark).
"""

from __future__ import annotations

import argparse
import statistics
from datetime import datetime
from pathlib import Path

from vibroseg.campaign import Campaign
from vibroseg.rundir import RunDir

from bench_engine import RESULTS, machine, write_result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign", type=Path)
    ap.add_argument("--name", required=True)
    ap.add_argument("--role", choices=("sweep", "verify"), help="only the runs of this role")
    ap.add_argument(
        "--loadlog", type=Path, action="append", default=[],
        help="load-average log written during the campaign (repeatable)",
    )  # fmt: skip
    ap.add_argument("--results", type=Path, default=RESULTS,
                    help="folder for <name>.json and .md [default: bench/results]")  # fmt: skip
    args = ap.parse_args()
    camp = Campaign(args.campaign)
    scene = camp.scene
    rows = []
    dirs = [
        args.campaign / e["dir"]
        for e in camp.index.values()
        if args.role is None or args.role in e["roles"]
    ]
    for run_dir in sorted(d for d in dirs if d.is_dir()):
        meta = RunDir(run_dir, require_complete=False).meta
        if not meta.get("finished"):
            continue
        n = meta["scene"]["numerics"]
        rows.append(
            {
                "dir": run_dir.name,
                "status": meta["status"],
                "started": meta["started"],
                "finished": meta["finished"],
                "wall_time_s": meta["wall_time_s"],
                "cpu_time_s": meta.get("cpu_time_s"),
                "simulated_s": meta["n_steps"] * n["timestep"]
                if meta.get("n_steps")
                else n["settle_time"] + n["duration"],
                "steps_per_s": meta["steps_per_s"],
            }
        )
    passes = [_pass_record(p, args.loadlog) for p in _passes(rows)]
    span = sum(p["span_s"] for p in passes)
    engine_s = sum(r["wall_time_s"] for r in rows)
    cpus = [r["cpu_time_s"] for r in rows]
    cpu_s = sum(cpus) if all(c is not None for c in cpus) else None
    load = passes[0]["load_average_1min"] if len(passes) == 1 else None
    per_sim = [r["wall_time_s"] / r["simulated_s"] for r in rows]
    spec = camp.spec
    ks = {"sweep": spec.k, "verify": spec.verify_k}.get(args.role, (*spec.k, *spec.verify_k))
    n_planned = len(ks) * len(spec.seeds)
    # the whole campaign (sweep + verify) at the pace so far (analysis and workers included)
    estimate_s = span / len(rows) * n_planned
    data = {
        "machine": machine(),
        "campaign": str(args.campaign),
        "role": args.role or "all",
        "timestep": scene.numerics.timestep,
        "samples_per_cycle": scene.numerics.samples_per_cycle,
        "runs": len(rows),
        "complete": sum(r["status"] == "complete" for r in rows),
        "workers": spec.n_workers,
        "span_s": span,
        "span_h": span / 3600,
        "span_min": span / 60,
        "engine_s_sum": engine_s,
        "engine_h_sum": engine_s / 3600,
        "cpu_s_sum": cpu_s,
        "simulated_s_sum": sum(r["simulated_s"] for r in rows),
        "load_average_1min_over_span": load,
        "passes": passes,
        "wall_per_simulated_s_median": statistics.median(per_sim),
        "wall_per_simulated_s_min": min(per_sim),
        "wall_per_simulated_s_max": max(per_sim),
        "steps_per_s_median": statistics.median(r["steps_per_s"] for r in rows),
        "runs_planned": n_planned,
        "finished": len(rows) >= n_planned,
        "estimate_all_runs_h": estimate_s / 3600,
        "rows": rows,
        "note": "span: first run's start to last run's end (sweep and verify runs alike), "
        "summed over the passes; "
        "engine_s_sum: the runs' own wall times added up (one core each); cpu_s_sum: the "
        "engine threads' CPU seconds added up (None if a run did not record it); "
        "load_average_1min_over_span: mean, max of the 1-minute load average while it ran",
    }
    table = (
        f"`{args.campaign.name}` campaign, {args.role or 'all'} runs ({len(rows)}, "
        f"{data['complete']} complete, "
        f"dt = {scene.numerics.timestep:g} s, {spec.n_workers} workers): "
        + (
            f"{span / 60:.0f} min from the first run's start to the last one's end; "
            if len(passes) == 1
            else f"{span / 60:.0f} min in {len(passes)} passes ("
            + "; ".join(
                f"{p['runs']} runs in {p['span_s'] / 60:.0f} min"
                + (
                    f", load {p['load_average_1min']['mean']:.1f}"
                    if p["load_average_1min"]
                    else ", load not logged"
                )
                + (f", {p['cpu_s_sum'] / 60:.0f} CPU-min" if p["cpu_s_sum"] else "")
                for p in passes
            )
            + "); "
        )
        + f"{engine_s / 3600:.2f} h of engine time in all"
        + (f" ({cpu_s / 3600:.2f} h of engine CPU time); " if cpu_s is not None else "; ")
        + f"{data['wall_per_simulated_s_median']:.1f} s of wall time per simulated second "
        f"(median; {min(per_sim):.1f}-{max(per_sim):.1f}), "
        f"{data['steps_per_s_median']:,.0f} steps/s (median)"
        + (
            f"; 1-minute load average {load['mean']:.1f} (max {load['max']:.1f}) while it ran"
            if load
            else ""
        )
        + ".\n"
    )
    if not data["finished"]:
        table += (
            f"\nNot finished: {len(rows)} of {n_planned} runs. All "
            f"{n_planned} at the pace so far ({span / len(rows):.0f} s per run on "
            f"{spec.n_workers} workers, analysis included): {estimate_s / 3600:.1f} h.\n"
        )
    write_result(args.name, data, table, args.results)


#: A pause longer than this [s] with no run running separates two passes of a campaign.
PASS_GAP_S = 600.0


def _passes(rows: list[dict]) -> list[list[dict]]:
    """The runs grouped into passes: a new pass starts when a run starts more than
    PASS_GAP_S after every earlier run finished."""
    rows = sorted(rows, key=lambda r: r["started"])
    out: list[list[dict]] = []
    last_end = None
    for r in rows:
        start = datetime.fromisoformat(r["started"])
        if last_end is None or (start - last_end).total_seconds() > PASS_GAP_S:
            out.append([])
        out[-1].append(r)
        end = datetime.fromisoformat(r["finished"])
        last_end = end if last_end is None else max(last_end, end)
    return out


def _pass_record(rows: list[dict], loadlogs: list[Path]) -> dict:
    start = min(datetime.fromisoformat(r["started"]) for r in rows)
    end = max(datetime.fromisoformat(r["finished"]) for r in rows)
    cpus = [r["cpu_time_s"] for r in rows]
    return {
        "runs": len(rows),
        "started": start.isoformat(),
        "finished": end.isoformat(),
        "span_s": (end - start).total_seconds(),
        "engine_s_sum": sum(r["wall_time_s"] for r in rows),
        "cpu_s_sum": sum(cpus) if all(c is not None for c in cpus) else None,
        "load_average_1min": _load_over(loadlogs, start.timestamp(), end.timestamp()),
    }


def _load_over(paths: list[Path], t0: float, t1: float) -> dict | None:
    """Mean and maximum 1-minute load average of the log lines between t0 and t1."""
    values = []
    for path in paths:
        for line in path.read_text().splitlines():
            parts = line.split()
            if len(parts) >= 2 and t0 <= float(parts[0]) <= t1:
                values.append(float(parts[1]))
    if not values:
        return None
    return {"mean": statistics.fmean(values), "max": max(values), "n": len(values)}


if __name__ == "__main__":
    main()
