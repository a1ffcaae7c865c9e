"""The README and headline of a study (vibroseg.studies.publish): every sentence with a
number is built from the study's cells (summary.csv, cells.csv), its cost (cost.json) and
the literature (vibroseg.studies.literature)."""

from __future__ import annotations

import math

from vibroseg.records import RunStatus
from vibroseg.studies.publish_findings import density_findings, gamma_findings, sink_findings
from vibroseg.studies.publish_format import (
    by_reading,
    ci_text,
    final_heights_agree,
    listing,
    num,
    rows_by_k,
)


def _setup(ctx: dict) -> list[str]:
    camp, df, name, axis = ctx["camp"], ctx["df"], ctx["name"], ctx["axis"]
    scene = camp.scene
    n, p, v, c = scene.numerics, scene.particles, scene.vibration, scene.contact
    done = int((df["status"] == RunStatus.COMPLETE).sum())
    ended = int((~df["status"].isin(["complete", "missing", "running", "interrupted"])).sum())
    grid = ctx["grid"]
    ks = sorted({g[0] for g in grid})
    values = sorted({g[1] for g in grid})
    seeds = sorted({g[2] for g in grid})
    lines = [
        f"- grid (the campaign file): k = {listing(ks)} x {axis} = {listing(values)} x seeds "
        f"{listing(seeds)}: {len(grid)} runs planned, {done} complete, {ended} ended without "
        f"a result (listed below), {len(ctx['not_run'])} not run (listed below)",
        f"- contacts: kn = {scene.kn_particle:.3g} N/m particle-particle, "
        f"{scene.kn_wall:.3g} N/m particle-wall (contact.stiffness_scale = "
        f"{c.stiffness_scale:g} on the paper's PFC stiffnesses in series), restitution "
        f"{scene.restitution:.3f}, Cundall damping {scene.damping.cundall:g}, friction "
        f"{c.friction:g}",
        f"- integration: dt = {n.timestep:.4g} s, {scene.steps_per_contact:.1f} steps per "
        f"shortest contact (t_c = {scene.contact_time_min:.3g} s); overlap rule "
        f"numerics.max_overlap = {n.max_overlap:g} of the smaller diameter",
        f"- run: {n.settle_time:g} s settling, {n.duration:g} s of vibration, "
        f"{n.samples_per_cycle} snapshots per cycle; {p.n_small} small discs "
        f"(d = {p.d_small:g} m, {p.density_small:g} kg/m^3), one intruder of D = k d, disc "
        f"masses; f = {v.frequency:g} Hz"
        + (
            f", A = {v.amplitude * 1e3:.3g} mm (Gamma = {scene.gamma:.3g})"
            if name != "gamma"
            else ", A = Gamma g / (2 pi f)^2: "
            + ", ".join(
                f"{g:g}: {a * 1e3:.2g} mm"
                for g, a in sorted(
                    {(float(r[axis]), float(r["vibration.amplitude"])) for _, r in df.iterrows()}
                )
            )
            + f" (A/d = {df['vibration.amplitude'].min() / p.d_small:.2g} to "
            f"{df['vibration.amplitude'].max() / p.d_small:.2g})"
        ),
    ]
    lines.append(
        "- start: the intruder "
        + (
            "on top of the bed, one gap above the highest row of small discs"
            if p.intruder_start == "top"
            else "on the floor, the small discs above it"
        )
        + f" (particles.intruder_start = {p.intruder_start})"
    )
    if ctx.get("commit"):
        lines.append(f"- code: vibroseg at commit {ctx['commit']} (a frozen worktree)")
    return lines


def _cost(ctx: dict) -> list[str]:
    s = ctx["cost"]
    if not s.get("runs_finished"):
        return ["No run has finished yet."]
    load = (
        f"load average {s['load_mean']:.1f} on the mean, {s['load_max']:.1f} at most "
        f"({s['load_samples']} samples of /proc/loadavg)"
        if s.get("load_mean") is not None
        else "load average not logged"
    )
    lines = [
        f"- **cpu_time_s = {s['cpu_time_s']:.0f}** ({s['cpu_time_s'] / 60:.1f} CPU-minutes) "
        f"over {s['runs_finished']} finished runs ({s['runs_with_cpu_time']} with a CPU time), "
        f"{s['simulated_s']:.0f} simulated seconds: {s['cpu_s_per_simulated_s']:.2f} CPU-s "
        "per simulated second",
        f"- wall time from the first run's start to the last run's finish: "
        f"**{s['span_wall_time_s']:.0f} s** on 2 workers ({s['first_start']} to "
        f"{s['last_finish']}), {load}; the runs' own engine wall times add up to "
        f"{s['sum_run_wall_time_s']:.0f} s",
    ]
    costs = ctx["costs"]
    if all(c.get("cpu_time_s") is not None for c in costs.values()) and len(costs) > 1:
        total = sum(c["cpu_time_s"] for c in costs.values())
        wall = sum(c["span_wall_time_s"] for c in costs.values())
        names = ", ".join(sorted(costs))
        lines.append(
            f"- the campaigns of issue 13's studies together ({names}; each folder's "
            f"cost.json): {total:.0f} CPU-s ({total / 60:.1f} CPU-minutes) of the issue's "
            f"budget of {ctx['budget']:.0f} CPU-s (one hour of the 2-core machine): "
            + ("within it" if total <= ctx["budget"] else "over it")
            + f"; {wall:.0f} s ({wall / 60:.1f} min) of wall time, one sweep after the "
            f"other, against {ctx['budget_wall']:.0f} s: "
            + ("within it" if wall <= ctx["budget_wall"] else "over it")
        )
    lines.append(
        "- the machine: while the sweep ran, every other process on it was held at nice 19 "
        "(scripts/run_studies.sh), so the wall time is that of the 2-core machine "
        "given to the sweep (load average above); the CPU time does not grow with the load"
    )
    return lines


def _table(ctx: dict) -> list[str]:
    axis, d_small = ctx["axis"], ctx["camp"].scene.particles.d_small
    lines = [
        f"| k | {axis} | runs: complete / rose / climbed | climb h_end − h_start [m] | h_end [m] "
        "| (h_end − D/2) / d | U, every fit [m/s] (fits) | deepest overlap "
        "| fastest sampled disc (limit) [m/s] | reading |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in ctx["cells"]:
        lines.append(
            f"| {c['k']:g} | {c['value']:g} | {c['n_runs']}: {c['n']} / {c['rose_runs']} / "
            f"{c['climbed_runs']} "
            f"| {ci_text(c['climb'])} | {ci_text(c['h_end'])} | {ci_text(c['above_rest'], '.2g')} "
            f"| {ci_text(c['U'])} ({c['U'][2]}) | {num(c['max_overlap'], '.3f')} "
            f"| {num(c['fastest'], '.3g')} ({num(c['speed_limit'], '.3g')}) "
            f"| {ctx['reading'](c, d_small)} |"
        )
    return lines


def _failed(ctx: dict) -> list[str]:
    df, axis = ctx["df"], ctx["axis"]
    failed = df[~df["status"].isin(["complete", "missing", "running", "interrupted"])]
    lines = []
    if not failed.empty:
        lines += ["", "Runs that ended without a result:", ""]
        lines += [f"| k | {axis} | seed | status | reason |", "|---|---|---|---|---|"]
        lines += [
            f"| {r['k']:g} | {r[axis]:g} | {r['seed']} | {r['status']} | {r['reason']} |"
            for _, r in failed.iterrows()
        ]
    if ctx["not_run"]:
        cells: dict[tuple, list[int]] = {}
        for k, v, seed in ctx["not_run"]:
            cells.setdefault((k, v), []).append(seed)
        lines += [
            "",
            "Not run (the shared machine gave these runs less CPU than planned, and the "
            "deadline came first; the passes ran in order of what they add, "
            "scripts/run_studies.sh): "
            + "; ".join(
                f"k = {k:g}, {axis} = {v:g}: seed{'s' if len(s) > 1 else ''} {listing(s)}"
                for (k, v), s in sorted(cells.items())
            )
            + ".",
        ]
    return lines


def readme(ctx: dict) -> str:
    name = ctx["name"]
    title = {
        "density": "intruder density",
        "gamma": "shaking strength",
        "sink": "sinking (the intruder started on top of the bed)",
    }[name]
    d_small = ctx["camp"].scene.particles.d_small
    lines = [
        f"# Study: {title}",
        "",
        f"{ctx['regenerate']} The campaign: `vibroseg/campaign/packaged/{name}.toml` (copied "
        f"here as `{name}.toml`; its comments say why each setting); every number below comes "
        "from `summary.csv` (one row per run), `cells.csv` (one row per cell) and `cost.json`.",
        "",
        *_setup(ctx),
        "",
        "## Cost",
        "",
        *_cost(ctx),
        "",
        "## Cells",
        "",
        (
            "The intruder starts on top of the bed. "
            if name == "sink"
            else "The intruder starts on the floor. "
        )
        + "h_start is its median cycle-averaged height over "
        "5 % of the run after the start-up transient, h_end the median over the last 20 % "
        '(docs/conventions.md, "Rise speed"); the climb is h_end − h_start. Intervals are '
        "95 % Student-t intervals of the mean over seeds "
        "(vibroseg.stats.mean_ci), so they carry the seed-to-seed scatter; U "
        "is averaged over every run with a fitted speed, whether or not its own rise test "
        "passed (*rose*: the climb reached one small diameter and U exceeded 2 of its own "
        "standard errors, a test that rarely passes because the fitted speed scatters far "
        "more than its error); *climbed* per run: the rule found a climb of one small "
        "diameter with U > 0, significant or not (vibroseg.campaign.fit.climbed, the count "
        "the paper campaign's README uses). "
        + (
            f"**Reading** of a cell: *sank* when the interval of its sink h_end − h_settled "
            "(h_settled: the height when the floor starts, after settling; below) lies "
            f"below minus one small diameter (-{d_small:g} m), *held* when it lies above, "
            "*undecided* when it spans it."
            if name == "sink"
            else f"**Reading** of a cell: *climbed* when its climb interval lies above one "
            f"small diameter ({d_small:g} m), *stayed* when it lies below, *undecided* when "
            "it spans it."
        ),
        "",
        *_table(ctx),
        *_failed(ctx),
        "",
        "## What the runs show",
        "",
        *{"density": density_findings, "gamma": gamma_findings, "sink": sink_findings}[name](ctx),
        "",
        "## Figures",
        "",
        "Made by `vibroseg map` over the study's axis and k (each cell: mean over seeds, 95 % "
        "interval, seeds rose / complete; the black line is the per-run rise boundary, "
        "drawn only where half the seeds of a cell passed their own rise test).",
        "",
    ]
    for stem in ctx["maps"]:
        lines += [f"![{stem}]({stem}.png)", "", f"Table: `{stem}.csv`.", ""]
    lines += ["## The literature (qualitatively)", ""]
    lines += [f"- {p}" for p in ctx["literature"]]
    return "\n".join(lines) + "\n"


def _separated(ctx: dict) -> str:
    ns = ctx["neighbours"]
    sep = [f"{n['a']:g}/{n['b']:g}" for n in ns if n["climb"][2] or n["h_end"][2]]
    not_sep = [
        f"{n['a']:g}/{n['b']:g}"
        for n in ns
        if not (n["climb"][2] or n["h_end"][2])
        and (math.isfinite(n["climb"][1]) or math.isfinite(n["h_end"][1]))
    ]
    return (
        f"neighbours separated (climb or h_end, Welch 95 %): {', '.join(sep) or 'none'}; "
        f"not separated: {', '.join(not_sep) or 'none'}"
    )


def headline(ctx: dict) -> str:
    """A few bullets for the project README (its include block), from the same cells."""
    name, d_small = ctx["name"], ctx["camp"].scene.particles.d_small
    s = ctx["cost"]
    link = f"docs/results/{name}/README.md"
    lines = []
    for k, row in rows_by_k(ctx):
        g = by_reading(row, ctx["reading"], d_small)
        if name == "gamma":
            up = [c["value"] for c in g["stayed"]]
            down = [c["value"] for c in g["climbed"]]
            paper = [c for c in ctx.get("paper_check") or [] if c["k"] == k]
            if up and down and max(up) < min(down):
                where = f"segregation starts between Gamma = {max(up):g} and {min(down):g}"
            elif up and not down and paper and paper[0]["climbed"] * 2 > paper[0]["n"]:
                where = (
                    f"no cell climbed by its interval in {ctx['camp'].scene.numerics.duration:g}"
                    f" s; at Gamma = {row[-1]['value']:g} the paper campaign's runs climbed in "
                    f"{paper[0]['climbed']}/{paper[0]['n']} (10 s), so on that evidence the "
                    f"onset lies between Gamma = {max(up):g} and {row[-1]['value']:g}"
                )
            else:
                where = "the grid does not place the onset"
            lines.append(
                f"- **Shaking strength, k = {k:g}** ({row[0]['n_runs']} seeds, "
                f"{ctx['camp'].scene.numerics.duration:g} s): stayed at Gamma = {listing(up)}, "
                f"climbed at {listing(down)}, undecided at "
                f"{listing([c['value'] for c in g['undecided']])}: {where}."
            )
        elif name == "density":
            words = {c["value"]: ctx["reading"](c, d_small).split(" ")[0] for c in row}
            lines.append(
                f"- **Intruder density, k = {k:g}** (Gamma = 24.4, from the floor, "
                f"{row[0]['n_runs']} seeds): climbed at rho_large = "
                f"{listing([v for v, w in words.items() if w == 'climbed'])} kg/m^3, "
                f"stayed at {listing([v for v, w in words.items() if w == 'stayed'])}, "
                f"undecided at {listing([v for v, w in words.items() if w == 'undecided'])}; "
                + _separated(ctx)
                + "."
            )
        else:
            words = {c["value"]: ctx["reading"](c, d_small).split(" ")[0] for c in row}
            same, _ = final_heights_agree(ctx["reference"])
            lines.append(
                f"- **Sinking, k = {k:g}** (started on top of the bed, {row[0]['n_runs']} "
                f"seeds): sank more than one small diameter at rho_large = "
                f"{listing([v for v, w in words.items() if w == 'sank'])} kg/m^3, held at "
                f"{listing([v for v, w in words.items() if w == 'held'])}, undecided at "
                f"{listing([v for v, w in words.items() if w == 'undecided'])}; it ends at the "
                f"same height as from the floor (h_end, Welch 95 %) at {listing(same)}."
            )
    lines.append(
        f"  Cost: {s['cpu_time_s'] / 60:.1f} CPU-minutes, {s['span_wall_time_s'] / 60:.1f} min "
        f"of wall time on the 2-core machine; [{link}]({link})."
    )
    return "\n".join(lines) + "\n"
