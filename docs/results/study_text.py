"""The README of a study (docs/results/study.py): every sentence with a number is built
from the study's cells (summary.csv, cells.csv), its cost (cost.json) and the literature
found in the stored pages (quoted below with the address each was read at)."""

from __future__ import annotations

import math

PUBMED_HQL = "https://pubmed.ncbi.nlm.nih.gov/11327986/"
PUBMED_BREU = "https://pubmed.ncbi.nlm.nih.gov/12570618/"
NOT_FOUND_SW = (
    "Shishodia & Wassgren (2001) could not be found among the stored pages (searched by "
    "authors, by title words and by topic: vibrofluidized bed, intruder, buoyant force), "
    "so it is not compared here."
)
LITERATURE: dict[str, list[str]] = {
    "density": [
        "Hong, Quinn & Luding (Phys. Rev. Lett. 86, 3423, 2001; abstract at "
        f"{PUBMED_HQL}) present a theory for the crossover from the Brazil-nut effect "
        "(larger spheres rise) to its reverse, based on a competition between percolation "
        "and the condensation of hard spheres; they determine the crossover condition and "
        "compare it with molecular dynamics in 2D and 3D. A crossover with the intruder's "
        "mass is what the runs here look for, but their bed holds one intruder, not a "
        "binary mixture, so the condition itself is not tested.",
        f"Breu et al. (Phys. Rev. Lett. 90, 014302, 2003; {PUBMED_BREU}) observe in "
        "experiments on shaken binary mixtures the transition from the Brazil-nut effect "
        "to its reverse, and find that the direction of demixing depends sensitively on "
        "the excitation: at a given mass density ratio one can switch between both. The "
        "runs here shake at one excitation (the paper's Gamma = 24.4, 29.85 Hz).",
        "Alam, Trujillo & Herrmann (J. Stat. Phys. 124, 587, 2006; "
        "https://ar5iv.labs.arxiv.org/html/0802.0063), from kinetic theory of a dissipative "
        "binary mixture with an intruder in the tracer limit, find threshold density "
        "ratios: above one a lighter intruder sinks (reverse buoyancy), above a second it "
        "rises again, and the rise time can vary non-monotonically with the density "
        "ratio, slowest at a threshold ratio.",
        'Trujillo & Herrmann ("A note on the upward and downward intruder segregation in '
        'granular media", 2002; abstract at http://www.oalib.com/paper/3435201) propose, in '
        "a hydrodynamic model of a vibrated bed, a buoyant force on the intruder from the "
        "difference of densities between regions of the bed; the analytic segregation "
        "velocity changes sign from upward to downward with the intruder's size and density. "
        "A sign change of the intruder's motion along the density axis is what the floor and "
        "top starts here look for; their model's threshold is not computed for this bed.",
        "Gutierrez et al. (cond-mat/0211116, https://tomesphere.com/paper/cond-mat/0211116) "
        "report reverse buoyancy for a large sphere in a deep vibrated bed (heavy objects "
        "rise, light ones sink) and a one-dimensional model of buoyancy and frictional "
        "drag for the rise and sink speeds.",
        NOT_FOUND_SW,
    ],
    "gamma": [
        f"Breu et al. (Phys. Rev. Lett. 90, 014302, 2003; {PUBMED_BREU}) report that the "
        "direction of demixing depends sensitively on the external excitation; Hong, "
        f"Quinn & Luding (Phys. Rev. Lett. 86, 3423, 2001; {PUBMED_HQL}) describe the "
        "crossover as a competition between percolation and condensation. Both make how "
        "the bed is shaken matter, not only the size ratio; neither gives a threshold for "
        "this bed.",
        "Ansari & Alam (arXiv:1604.03251, https://ar5iv.arxiv.org/html/1604.03251), "
        "experiments on a 2D monolayer of glass beads: below Gamma = 1 the bed stays on "
        "the floor (solid bed); with increasing Gamma (at a large enough A/d) it goes "
        "through a bouncing bed, a Leidenfrost state (a dense cluster floating on a dilute "
        "hot layer), convection rolls and a gas-like state, and the Gamma of the "
        "bouncing-to-Leidenfrost transition depends on the number of layers and on A/d. "
        "At the fixed frequency here, A/d grows in proportion to Gamma (the run line above), so "
        "Gamma and A/d change together; the runs record the intruder, not the bed's state.",
        "Schroeter, Ulrich, Kreft, Swift & Swinney (arXiv:cond-mat/0601179, "
        "https://www.arxiv-vanity.com/papers/cond-mat/0601179/), experiments and simulations "
        "of binary mixtures of one material at low air pressure, observe both the "
        "Brazil-nut effect and its reverse by varying the driving frequency and amplitude, "
        "the diameter ratio and the volumes, and explain them by void filling, "
        "sidewall-driven convection and thermal diffusion. Their beds and mixtures differ "
        "from this one (a single intruder, periodic sides, no air); what carries over is "
        "that the driving, not only the size ratio, decides whether a large particle rises.",
        NOT_FOUND_SW,
    ],
}


def _f(v: float, f: str = ".3g") -> str:
    return "–" if v is None or not math.isfinite(v) else format(v, f)


def _ci(t: tuple, f: str = ".3g") -> str:
    mean, half, n = t
    if n == 0 or not math.isfinite(mean):
        return "–"
    if n == 1 or not math.isfinite(half):
        return f"{_f(mean, f)} (one run)"
    return f"{_f(mean, f)} [{_f(mean - half, f)}, {_f(mean + half, f)}]"


def _diff(t: tuple, f: str = ".3g") -> str:
    d, half = t[0], t[1]
    if not math.isfinite(d):
        return "–"
    if not math.isfinite(half):
        return f"{_f(d, f)} (no interval)"
    return f"{_f(d, f)} ± {_f(half, f)}"


def _values(vs: list[float]) -> str:
    return ", ".join(format(v, "g") for v in vs) or "none"


def _setup(ctx: dict) -> list[str]:
    camp, df, name, axis = ctx["camp"], ctx["df"], ctx["name"], ctx["axis"]
    scene = camp.scene
    n, p, v, c = scene.numerics, scene.particles, scene.vibration, scene.contact
    done = int((df["status"] == "complete").sum())
    ended = int((~df["status"].isin(["complete", "missing", "running", "interrupted"])).sum())
    grid = ctx["grid"]
    ks = sorted({g[0] for g in grid})
    values = sorted({g[1] for g in grid})
    seeds = sorted({g[2] for g in grid})
    lines = [
        f"- grid (the campaign file): k = {_values(ks)} x {axis} = {_values(values)} x seeds "
        f"{_values(seeds)}: {len(grid)} runs planned, {done} complete, {ended} ended without "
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
        "(docs/results/run_studies.sh), so the wall time is that of the 2-core machine "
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
            f"| {c['k']:g} | {c['value']:g} | {c['n_runs']}: {c['n']} / {c['rose']} / "
            f"{c['climbed_runs']} "
            f"| {_ci(c['climb'])} | {_ci(c['h_end'])} | {_ci(c['above_rest'], '.2g')} "
            f"| {_ci(c['U'])} ({c['U'][2]}) | {_f(c['max_overlap'], '.3f')} "
            f"| {_f(c['fastest'], '.3g')} ({_f(c['speed_limit'], '.3g')}) "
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
            "docs/results/run_studies.sh): "
            + "; ".join(
                f"k = {k:g}, {axis} = {v:g}: seed{'s' if len(s) > 1 else ''} {_values(s)}"
                for (k, v), s in sorted(cells.items())
            )
            + ".",
        ]
    return lines


def _by_reading(row: list[dict], reading, d_small: float) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {"climbed": [], "stayed": [], "undecided": []}
    for c in row:
        word = reading(c, d_small).split(" ")[0]
        if word in out:
            out[word].append(c)
    return out


def _transition(row: list[dict], groups: dict, label: str, up: str, down: str) -> str:
    """Where the reading changes along the axis: between the last value read ``up`` and
    the first read ``down`` after it, when every ``up`` lies below every ``down``."""
    ups = [c["value"] for c in groups[up]]
    downs = [c["value"] for c in groups[down]]
    if not groups["climbed"]:
        return f"no {label} of the grid climbed."
    if not downs:
        return f"no {label} of the grid {down}: every decided cell {up}."
    if not ups:
        return f"no {label} of the grid {up}: every decided cell {down}."
    a, b = max(ups), min(downs)
    if a < b:
        between = [c["value"] for c in row if a < c["value"] < b]
        undecided = [c["value"] for c in groups["undecided"]]
        return (
            f"{up} at {label} = {_values(ups)}, {down} at {_values(downs)}"
            + (f", undecided at {_values(undecided)}" if undecided else "")
            + f": the change lies between {label} = {a:g} and {b:g}"
            + (f" (the cells between, {_values(between)}, are undecided)" if between else "")
            + "."
        )
    return (
        f"the readings do not change once along {label} ({up}: {_values(ups)}; "
        f"{down}: {_values(downs)})."
    )


def _neighbour_lines(ctx: dict, label: str) -> list[str]:
    ns = ctx["neighbours"]
    if not ns:
        return []
    lines = [
        "",
        "Neighbouring values, Welch 95 % intervals of the difference (next minus this); "
        "*sep.* when the interval excludes zero:",
        "",
        f"| k | {label} | Δ climb [m] | Δ h_end [m] | Δ U [m/s] |",
        "|---|---|---|---|---|",
    ]
    for n in ns:
        cols = [_diff(n[key]) + (" sep." if n[key][2] else "") for key in ("climb", "h_end", "U")]
        lines.append(f"| {n['k']:g} | {n['a']:g} → {n['b']:g} | " + " | ".join(cols) + " |")
    for k in sorted({n["k"] for n in ns}):
        mine = [n for n in ns if n["k"] == k]

        def pair(n: dict) -> str:
            return f"{n['a']:g}/{n['b']:g}"

        known = [n for n in mine if math.isfinite(n["climb"][1]) or math.isfinite(n["h_end"][1])]
        sep = [pair(n) for n in known if n["climb"][2] or n["h_end"][2]]
        not_sep = [pair(n) for n in known if not (n["climb"][2] or n["h_end"][2])]
        no_ci = [pair(n) for n in mine if n not in known]
        lines.append("")
        lines.append(
            f"- k = {k:g}: climb or h_end separates {', '.join(sep) or 'no pair'}; neither "
            f"separates {', '.join(not_sep) or 'any other pair'}"
            + (f"; no interval (a cell with one run) for {', '.join(no_ci)}" if no_ci else "")
            + "."
        )
    return lines


def _rows(ctx: dict) -> list[tuple[float, list[dict]]]:
    """The cells of each k, in order of the study's axis."""
    cells = ctx["cells"]
    return [
        (k, sorted((c for c in cells if c["k"] == k), key=lambda c: c["value"]))
        for k in sorted({c["k"] for c in cells})
    ]


def _density_findings(ctx: dict) -> list[str]:
    d_small = ctx["camp"].scene.particles.d_small
    label = "rho_large"
    lines = []
    for k, row in _rows(ctx):
        g = _by_reading(row, ctx["reading"], d_small)
        lines.append(
            f"- k = {k:g}: climbed (climb interval above one small diameter, {d_small:g} m) at "
            f"{label} = {_values([c['value'] for c in g['climbed']])}; stayed (interval "
            f"below it) at {_values([c['value'] for c in g['stayed']])}; undecided at "
            f"{_values([c['value'] for c in g['undecided']])}."
        )
        lines.append(
            "  - Where it stops rising: " + _transition(row, g, label, "climbed", "stayed")
        )
        lines.append(
            "  - Per run (a climb of one small diameter with U > 0, vibroseg.campaign.fit.climbed), "
            "runs that climbed / complete runs: "
            + "; ".join(f"{c['value']:g}: {c['climbed_runs']}/{c['n']}" for c in row)
            + "."
        )
        climbed = {c["value"] for c in g["climbed"]}
        sank = [c for c in row if c["climb"][2] >= 2 and c["climb"][0] + c["climb"][1] < 0]
        lines.append(
            "  - Sinking: "
            + (
                f"h_end lies below h_start (interval below zero) at {label} = "
                f"{_values([c['value'] for c in sank])}: there the intruder ends lower than "
                "its height after the start-up."
                if sank
                else "no cell's climb interval lies below zero: no intruder ends lower than "
                "its height after the start-up."
            )
            + " It starts on the floor, so sinking through the bed cannot be seen here (the "
            "sink study, docs/results/sink/, starts it on top of the bed); what "
            "(h_end − D/2)/d shows is how far above resting on the floor it ends: "
            + "; ".join(
                f"{c['value']:g}: {_ci(c['above_rest'], '.2g')}"
                for c in row
                if c["value"] not in climbed
            )
            + " small diameters where it did not climb."
        )
        ov = [c["max_overlap"] for c in row if math.isfinite(c["max_overlap"])]
        df = ctx["df"]
        mine = df[df["k"] == k]
        stopped = int(mine["reason"].astype(str).str.contains("overlap").sum())
        fast = int(mine["reason"].astype(str).str.contains("moves at").sum())
        if ov:
            worst = max(
                row, key=lambda c: c["max_overlap"] if math.isfinite(c["max_overlap"]) else -1
            )
            lines.append(
                f"  - Contacts: the deepest overlap of any run (sampled, or where the rule "
                f"stopped it) is {max(ov):.3f} of the smaller diameter (at {label} = "
                f"{worst['value']:g}), against the rule's "
                f"{ctx['camp'].scene.numerics.max_overlap:g}; "
                + (f"{stopped} run(s) stopped on it" if stopped else "no run stopped on it")
                + (
                    f"; {fast} run(s) stopped on the speed rule (runaway_energy: a disc "
                    "faster than 3 times the largest of the floor's peak speed, sqrt(2 g H) "
                    "and the pinch speed v_floor sqrt(M_large/m_small), docs/stability.md; "
                    "listed above)."
                    if fast
                    else "."
                )
            )
        lines += _speed_line(row, label)
    lines += _neighbour_lines(ctx, label)
    lines += _reference_lines(ctx, label)
    return lines


def _speed_line(row: list[dict], label: str) -> list[str]:
    """The fastest sampled disc per cell against the speed limit the runs ran under."""
    have = [c for c in row if math.isfinite(c["fastest"]) and math.isfinite(c["speed_limit"])]
    if not have:
        return []
    share = max(c["fastest"] / c["speed_limit"] for c in have)
    return [
        "  - Speeds: the fastest sampled disc of a cell's runs, by "
        + label
        + ": "
        + "; ".join(f"{c['value']:g}: {c['fastest']:.3g} m/s" for c in have)
        + f"; at most {share:.2f} of the speed limit the runs ran under (meta.json "
        "stability_limits, with the pinch term v_floor sqrt(M_large/m_small), "
        'docs/stability.md "Heavy intruders").'
    ]


def _reference_lines(ctx: dict, label: str) -> list[str]:
    refs = ctx["reference"]
    if not refs:
        return []
    if ctx["name"] == "sink":
        return _start_lines(ctx, label)
    ref_scene = ctx.get("reference_scene")
    what = (
        f"contact.stiffness_scale = {ref_scene.contact.stiffness_scale:g}, dt = "
        f"{ref_scene.numerics.timestep:g} s"
        if ref_scene is not None
        else "the reference"
    )
    lines = [
        "",
        "### Stiffness check",
        "",
        f"The same cells in the first round's campaign ({what}; its runs in "
        "`reference_summary.csv`), this study minus that one, Welch 95 %:",
        "",
        f"| k | {label} | reference runs: complete / all (stopped on overlap) | deepest "
        "overlap: reference → this | Δ h_end [m] | Δ climb [m] |",
        "|---|---|---|---|---|---|",
    ]
    for r in refs:
        lines.append(
            f"| {r['k']:g} | {r['value']:g} | {r['ref_complete']} / {r['ref_runs']} "
            f"({r['ref_overlap_stops']}) | {_f(r['ref_max_overlap'], '.3f')} → "
            f"{_f(r['max_overlap'], '.3f')} | {_diff(r['h_end'])} | {_diff(r['climb'])} |"
        )
    ratios = [
        r["max_overlap"] / r["ref_max_overlap"]
        for r in refs
        if math.isfinite(r["max_overlap"]) and r["ref_max_overlap"] > 0
    ]
    differ = [
        r["value"]
        for r in refs
        if any(math.isfinite(r[q][1]) and abs(r[q][0]) > r[q][1] for q in ("h_end", "climb"))
    ]
    scale = ctx["camp"].scene.contact.stiffness_scale / (
        ref_scene.contact.stiffness_scale if ref_scene is not None else 1.0
    )
    if ratios:
        lines += [
            "",
            f"- deepest overlap, this study over the reference, per cell: {min(ratios):.2f} to "
            f"{max(ratios):.2f}; a linear contact's overlap at a given impact speed scales as "
            f"1/sqrt(stiffness), {1 / math.sqrt(scale):.2f} for {scale:g} times stiffer "
            "contacts (each cell's deepest overlap is one extreme event, so the ratio scatters).",
        ]
    lines += [
        "",
        f"- the stiffer contacts change h_end or the climb significantly at {label} = "
        f"{_values(differ)}"
        + ("" if differ else " (no cell)")
        + "; where the reference has fewer than two complete runs there is no interval.",
    ]
    return lines


def _gamma_findings(ctx: dict) -> list[str]:
    d_small = ctx["camp"].scene.particles.d_small
    duration = ctx["camp"].scene.numerics.duration
    label = "Gamma"
    lines = []
    for k, row in _rows(ctx):
        g = _by_reading(row, ctx["reading"], d_small)
        moved = [
            c["value"] for c in row if c["climb"][2] >= 2 and c["climb"][0] - c["climb"][1] > 0
        ]
        lines.append(
            f"- k = {k:g}: climbed (climb interval above one small diameter within "
            f"{duration:g} s) at {label} = {_values([c['value'] for c in g['climbed']])}; "
            f"stayed at {_values([c['value'] for c in g['stayed']])}; undecided at "
            f"{_values([c['value'] for c in g['undecided']])}; climb interval above zero "
            f"at {_values(moved)}."
        )
        lines.append(
            "  - Where segregation starts: " + _transition(row, g, label, "stayed", "climbed")
        )
        top = row[-1]
        lines.append(
            f"  - at {label} = {top['value']:g}: climb {_ci(top['climb'])} m, h_end "
            f"{_ci(top['h_end'])} m, h_start {_ci(top['h_start'])} m, U {_ci(top['U'])} "
            f"m/s over {top['U'][2]} fits."
        )
        lines.append(
            "  - where it ended, (h_end − D/2)/d in small diameters above its centre's "
            "height on the mean floor, by Gamma: "
            + "; ".join(f"{c['value']:g}: {_ci(c['above_rest'], '.2g')}" for c in row)
            + "."
        )
    lines += [
        "",
        "The climb is measured from h_start, the height once the start-up transient is "
        "over; an intruder that rises during the transient (at high Gamma the bed takes "
        "longer to settle into its cycle) has part of its rise before h_start, so the climb "
        "understates the rise there; (h_end − D/2)/d shows where it ended. That is not a "
        "reading of segregation on its own either: in the fluidised bed an intruder that does "
        "not climb still ends some diameters above the floor (as the density study's heavy "
        "intruders do at Gamma = 24.4, docs/results/density/).",
    ]
    checks = ctx.get("paper_check") or []
    if checks:
        lines += [
            "",
            "The top Gamma is the paper's scene; the paper campaign (docs/results/paper/: "
            "10 s instead of 8, 16 snapshots per cycle, 12 seeds) ran it at the same k. Its "
            "runs that climbed / complete runs, and the mean fitted U of every run [m/s]: "
            + "; ".join(f"k = {c['k']:g}: {c['climbed']}/{c['n']}, {_ci(c['U'])}" for c in checks)
            + ".",
        ]
    lines += _neighbour_lines(ctx, label)
    return lines


def _sink_findings(ctx: dict) -> list[str]:
    d_small = ctx["camp"].scene.particles.d_small
    label = "rho_large"
    lines = []
    for k, row in _rows(ctx):
        words = {c["value"]: ctx["reading"](c, d_small).split(" ")[0] for c in row}
        lines.append(
            f"- k = {k:g}, started on top of the bed: sank (interval of the sink h_end − "
            f"h_settled below minus one small diameter, -{d_small:g} m) at {label} = "
            f"{_values([v for v, w in words.items() if w == 'sank'])}; held (interval above "
            f"it) at {_values([v for v, w in words.items() if w == 'held'])}; undecided at "
            f"{_values([v for v, w in words.items() if w == 'undecided'])}."
        )
        lines.append(
            "  - its height, (h − D/2)/d in small diameters above resting on the floor, as "
            f"placed ({row[0]['placed_rest']:.2g} at every density), when the floor starts "
            "after settling on the still floor (the first row of trajectory.csv), after the "
            "start-up transient (h_start) and at the end (h_end): "
            + "; ".join(
                f"{c['value']:g}: {_ci(c['settled_rest'], '.2g')} → "
                f"{_ci(c['h_start_rest'], '.2g')} → {_ci(c['above_rest'], '.2g')}"
                for c in row
            )
            + ". The sink is measured from the settled height, not from h_start: the bed's "
            "first lurch throws a light intruder up during the start-up transient, so h_start "
            "is not where it sat in the bed; what it sank while the bed settled on the still "
            "floor (placed → settled) is not in the sink either."
        )
        lines.append(
            "  - the sink h_end − h_settled [m], per cell: "
            + "; ".join(f"{c['value']:g}: {_ci(c['sink'])}" for c in row)
            + "."
        )
        lines += _speed_line(row, label)
    lines += _neighbour_lines(ctx, label)
    lines += _reference_lines(ctx, label)
    return lines


def _final_heights_agree(refs: list[dict]) -> tuple[list[float], list[float]]:
    """The values where the two starts' final heights do not differ significantly, and
    those where they do (cells with an interval only)."""
    known = [r for r in refs if math.isfinite(r["h_end"][1])]
    same = [r["value"] for r in known if abs(r["h_end"][0]) <= r["h_end"][1]]
    return same, [r["value"] for r in known if abs(r["h_end"][0]) > r["h_end"][1]]


def _start_lines(ctx: dict, label: str) -> list[str]:
    """The sink study against the density study's same cells: where each start ends."""
    refs = ctx["reference"]
    lines = [
        "",
        "### Against the floor start (the density study)",
        "",
        "The same cells of the density study (the intruder starts on the floor; its runs "
        "in `reference_summary.csv`), this start (top) minus that one, Welch 95 %:",
        "",
        f"| k | {label} | floor start: complete / all | Δ h_end [m] | Δ climb [m] |",
        "|---|---|---|---|---|",
    ]
    for r in refs:
        lines.append(
            f"| {r['k']:g} | {r['value']:g} | {r['ref_complete']} / {r['ref_runs']} "
            f"| {_diff(r['h_end'])} | {_diff(r['climb'])} |"
        )
    same, apart = _final_heights_agree(refs)
    lines += [
        "",
        f"- the two starts end at heights that do not differ significantly at {label} = "
        f"{_values(same)}, and that do at {_values(apart)}; where they agree, the final "
        "height within 8 s does not depend on where the intruder started (an agreement "
        "within the interval, not a proof of equality).",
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
        f"Written by `{ctx['cost'].get('command', 'docs/results/study.py ' + name)}` from the "
        f"campaign `vibroseg/campaign/packaged/{name}.toml` (copied here as `{name}.toml`; its "
        "comments say why each setting); every number below comes from `summary.csv` "
        "(one row per run), `cells.csv` (one row per cell) and `cost.json`.",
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
        *{"density": _density_findings, "gamma": _gamma_findings, "sink": _sink_findings}[name](
            ctx
        ),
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


LITERATURE["sink"] = LITERATURE["density"]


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
    for k, row in _rows(ctx):
        g = _by_reading(row, ctx["reading"], d_small)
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
                f"{ctx['camp'].scene.numerics.duration:g} s): stayed at Gamma = {_values(up)}, "
                f"climbed at {_values(down)}, undecided at "
                f"{_values([c['value'] for c in g['undecided']])}: {where}."
            )
        elif name == "density":
            words = {c["value"]: ctx["reading"](c, d_small).split(" ")[0] for c in row}
            lines.append(
                f"- **Intruder density, k = {k:g}** (Gamma = 24.4, from the floor, "
                f"{row[0]['n_runs']} seeds): climbed at rho_large = "
                f"{_values([v for v, w in words.items() if w == 'climbed'])} kg/m^3, "
                f"stayed at {_values([v for v, w in words.items() if w == 'stayed'])}, "
                f"undecided at {_values([v for v, w in words.items() if w == 'undecided'])}; "
                + _separated(ctx)
                + "."
            )
        else:
            words = {c["value"]: ctx["reading"](c, d_small).split(" ")[0] for c in row}
            same, _ = _final_heights_agree(ctx["reference"])
            lines.append(
                f"- **Sinking, k = {k:g}** (started on top of the bed, {row[0]['n_runs']} "
                f"seeds): sank more than one small diameter at rho_large = "
                f"{_values([v for v, w in words.items() if w == 'sank'])} kg/m^3, held at "
                f"{_values([v for v, w in words.items() if w == 'held'])}, undecided at "
                f"{_values([v for v, w in words.items() if w == 'undecided'])}; it ends at the "
                f"same height as from the floor (h_end, Welch 95 %) at {_values(same)}."
            )
    lines.append(
        f"  Cost: {s['cpu_time_s'] / 60:.1f} CPU-minutes, {s['span_wall_time_s'] / 60:.1f} min "
        f"of wall time on the 2-core machine; [{link}]({link})."
    )
    return "\n".join(lines) + "\n"
