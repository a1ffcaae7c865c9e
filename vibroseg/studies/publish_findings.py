""" "What the runs show", the findings of a study's README (vibroseg.studies.publish), one
function per study: each sentence with a number is built from the study's cells, its
neighbour differences and its reference campaign."""

from __future__ import annotations

import math

from vibroseg.studies.publish_format import (
    by_reading,
    ci_text,
    diff_text,
    final_heights_agree,
    listing,
    num,
    rows_by_k,
    transition,
)


def neighbour_lines(ctx: dict, label: str) -> list[str]:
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
        cols = [
            diff_text(n[key]) + (" sep." if n[key][2] else "") for key in ("climb", "h_end", "U")
        ]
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


def density_findings(ctx: dict) -> list[str]:
    d_small = ctx["camp"].scene.particles.d_small
    label = "rho_large"
    lines = []
    for k, row in rows_by_k(ctx):
        g = by_reading(row, ctx["reading"], d_small)
        lines.append(
            f"- k = {k:g}: climbed (climb interval above one small diameter, {d_small:g} m) at "
            f"{label} = {listing([c['value'] for c in g['climbed']])}; stayed (interval "
            f"below it) at {listing([c['value'] for c in g['stayed']])}; undecided at "
            f"{listing([c['value'] for c in g['undecided']])}."
        )
        lines.append("  - Where it stops rising: " + transition(row, g, label, "climbed", "stayed"))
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
                f"{listing([c['value'] for c in sank])}: there the intruder ends lower than "
                "its height after the start-up."
                if sank
                else "no cell's climb interval lies below zero: no intruder ends lower than "
                "its height after the start-up."
            )
            + " It starts on the floor, so sinking through the bed cannot be seen here (the "
            "sink study, docs/results/sink/, starts it on top of the bed); what "
            "(h_end − D/2)/d shows is how far above resting on the floor it ends: "
            + "; ".join(
                f"{c['value']:g}: {ci_text(c['above_rest'], '.2g')}"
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
        lines += speed_line(row, label)
    lines += neighbour_lines(ctx, label)
    lines += reference_lines(ctx, label)
    return lines


def speed_line(row: list[dict], label: str) -> list[str]:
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


def reference_lines(ctx: dict, label: str) -> list[str]:
    refs = ctx["reference"]
    if not refs:
        return []
    if ctx["name"] == "sink":
        return start_lines(ctx, label)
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
            f"({r['ref_overlap_stops']}) | {num(r['ref_max_overlap'], '.3f')} → "
            f"{num(r['max_overlap'], '.3f')} | {diff_text(r['h_end'])} | {diff_text(r['climb'])} |"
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
        f"{listing(differ)}"
        + ("" if differ else " (no cell)")
        + "; where the reference has fewer than two complete runs there is no interval.",
    ]
    return lines


def gamma_findings(ctx: dict) -> list[str]:
    d_small = ctx["camp"].scene.particles.d_small
    duration = ctx["camp"].scene.numerics.duration
    label = "Gamma"
    lines = []
    for k, row in rows_by_k(ctx):
        g = by_reading(row, ctx["reading"], d_small)
        moved = [
            c["value"] for c in row if c["climb"][2] >= 2 and c["climb"][0] - c["climb"][1] > 0
        ]
        lines.append(
            f"- k = {k:g}: climbed (climb interval above one small diameter within "
            f"{duration:g} s) at {label} = {listing([c['value'] for c in g['climbed']])}; "
            f"stayed at {listing([c['value'] for c in g['stayed']])}; undecided at "
            f"{listing([c['value'] for c in g['undecided']])}; climb interval above zero "
            f"at {listing(moved)}."
        )
        lines.append(
            "  - Where segregation starts: " + transition(row, g, label, "stayed", "climbed")
        )
        top = row[-1]
        lines.append(
            f"  - at {label} = {top['value']:g}: climb {ci_text(top['climb'])} m, h_end "
            f"{ci_text(top['h_end'])} m, h_start {ci_text(top['h_start'])} m, U {ci_text(top['U'])} "
            f"m/s over {top['U'][2]} fits."
        )
        lines.append(
            "  - where it ended, (h_end − D/2)/d in small diameters above its centre's "
            "height on the mean floor, by Gamma: "
            + "; ".join(f"{c['value']:g}: {ci_text(c['above_rest'], '.2g')}" for c in row)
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
            + "; ".join(
                f"k = {c['k']:g}: {c['climbed']}/{c['n']}, {ci_text(c['U'])}" for c in checks
            )
            + ".",
        ]
    lines += neighbour_lines(ctx, label)
    return lines


def sink_findings(ctx: dict) -> list[str]:
    d_small = ctx["camp"].scene.particles.d_small
    label = "rho_large"
    lines = []
    for k, row in rows_by_k(ctx):
        words = {c["value"]: ctx["reading"](c, d_small).split(" ")[0] for c in row}
        lines.append(
            f"- k = {k:g}, started on top of the bed: sank (interval of the sink h_end − "
            f"h_settled below minus one small diameter, -{d_small:g} m) at {label} = "
            f"{listing([v for v, w in words.items() if w == 'sank'])}; held (interval above "
            f"it) at {listing([v for v, w in words.items() if w == 'held'])}; undecided at "
            f"{listing([v for v, w in words.items() if w == 'undecided'])}."
        )
        lines.append(
            "  - its height, (h − D/2)/d in small diameters above resting on the floor, as "
            f"placed ({row[0]['placed_rest']:.2g} at every density), when the floor starts "
            "after settling on the still floor (the first row of trajectory.csv), after the "
            "start-up transient (h_start) and at the end (h_end): "
            + "; ".join(
                f"{c['value']:g}: {ci_text(c['settled_rest'], '.2g')} → "
                f"{ci_text(c['h_start_rest'], '.2g')} → {ci_text(c['above_rest'], '.2g')}"
                for c in row
            )
            + ". The sink is measured from the settled height, not from h_start: the bed's "
            "first lurch throws a light intruder up during the start-up transient, so h_start "
            "is not where it sat in the bed; what it sank while the bed settled on the still "
            "floor (placed → settled) is not in the sink either."
        )
        lines.append(
            "  - the sink h_end − h_settled [m], per cell: "
            + "; ".join(f"{c['value']:g}: {ci_text(c['sink'])}" for c in row)
            + "."
        )
        lines += speed_line(row, label)
    lines += neighbour_lines(ctx, label)
    lines += reference_lines(ctx, label)
    return lines


def start_lines(ctx: dict, label: str) -> list[str]:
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
            f"| {diff_text(r['h_end'])} | {diff_text(r['climb'])} |"
        )
    same, apart = final_heights_agree(refs)
    lines += [
        "",
        f"- the two starts end at heights that do not differ significantly at {label} = "
        f"{listing(same)}, and that do at {listing(apart)}; where they agree, the final "
        "height within 8 s does not depend on where the intruder started (an agreement "
        "within the interval, not a proof of equality).",
    ]
    return lines
