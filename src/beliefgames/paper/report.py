"""``beliefgames paper``: the paper's Section V reproduced, checked and extended.

Writes, under the output directory: ``fig1_costs``, ``fig2a_gramians``, ``fig2b_cholesky``,
``fig3_margin`` (PNG and PDF), the sweep stores and ``table1.json`` files under ``sweeps/``,
and ``report.md`` that puts every figure and table beside the paper's values.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..analysis import analyse_dynamics
from ..dynamics import best_response_dynamics
from ..examples import paper_game
from ..io import write_json, write_text
from .experiments import (DEFAULT_R2_MARGIN, GRAMIAN_COLUMNS, PAPER_TABLE1, SPECTRA, THRESHOLDS, SweepSettings,
                          SweepStoreError, deviations_from_paper, paper_deviation, run_sweep, table1)
from ..plotting import plot_cholesky, plot_dynamics, plot_spectra, pyplot, save

__all__ = ["run_paper_study", "MARGINS"]

#: The R2 margins of Fig. 3 and of "Table I as a function of the R2 margin"; the default margin
#: (:data:`~beliefgames.paper.experiments.DEFAULT_R2_MARGIN`) is one of them, and its sweep is the main
#: Table I sweep (``sweeps/table1``), computed once.
MARGINS = (1.0, 1.5, 2.0, 2.5, 4.0, 10.0)


def figure_costs(result, out):
    """Fig. 1: both players' best-response values with the value bracket, the gap and the orders."""
    return save(plot_dynamics(result), out, "fig1_costs")


def figure_gramians(analysis, out):
    """Fig. 2a: Gramian eigenvalues and HSV of both players, one curve per iteration."""
    return save(plot_spectra(analysis), out, "fig2a_gramians")


def figure_cholesky(analysis, out):
    """Fig. 2b: Cholesky ratios delta_l/delta_1 against Gramian eigenvalue ratios (minimiser)."""
    return save(plot_cholesky(analysis, "min"), out, "fig2b_cholesky")


def figure_margin(margin_tables, margin_records, out):
    """Fig. 3: final relative gap and convergence rate against the R2 margin."""
    plt = pyplot()
    tol = margin_tables[MARGINS[0]]["settings"]["convergence_tol"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    data, labels = [], []
    for m in MARGINS:
        gaps = [max(r["gap_rel"][-1], 1e-17) for r in margin_records[m] if r["status"] == "completed"]
        data.append(gaps)
        labels.append(f"{m:g}")
    ax1.boxplot(data, tick_labels=labels, whis=(5, 95), showfliers=True, flierprops={"ms": 2})
    ax1.set_yscale("log")
    ax1.set_xlabel("R2 = margin × (least bounded grid value)")
    ax1.set_ylabel("relative gap after K iterations\n(boxes: quartiles, whiskers 5–95 %; ≤ 1e-17 at 1e-17)")
    conv = [100 * margin_tables[m]["converged"] / max(margin_tables[m]["instances"], 1) for m in MARGINS]
    ax2.plot(MARGINS, conv, "o-")
    ax2.set_xscale("log")
    ax2.set_xticks(MARGINS, labels)
    ax2.set_ylim(0, 105)
    ax2.set_xlabel("margin")
    ax2.set_ylabel(f"% of games with relative gap ≤ {tol:g} within K")
    fig.tight_layout()
    return save(fig, out, "fig3_margin")


def _sweep(settings, out, name, workers, progress, log):
    start = time.perf_counter()
    for directory in (out / "sweeps", out / "sweeps" / name):  # never write through a planted directory link
        if directory.is_symlink():
            raise SweepStoreError(f"{directory}: is a symbolic link, and the study writes its sweeps only into real "
                                  "directories (a link would make it write into the link's target); remove it")
    store = run_sweep(settings, out / "sweeps" / name / "store.sqlite", workers=workers, progress=progress)
    records = store.records()
    table = table1(records, settings)
    table["seconds_wall"] = time.perf_counter() - start
    store.close()
    write_json(out / "sweeps" / name / "table1.json", table)
    log(f"  sweep {name}: {table['instances']} games, {table['seconds_wall']:.1f} s")
    return table, records


def run_paper_study(out, *, instances=1000, iterations=10, workers=None, progress=True, log=print):
    """Everything ``beliefgames paper`` writes; returns the path of report.md."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    log("paper example: best-response dynamics at full order (the paper's algorithm) and belief analysis")
    game = paper_game()
    result = best_response_dynamics(game, iterations=iterations, compression="none")  # its figures count full models
    analysis = analyse_dynamics(result)
    figure_costs(result, out)
    figure_gramians(analysis, out)
    figure_cholesky(analysis, out)
    write_json(out / "paper_example.json", result.to_dict(analysis=analysis))
    base = SweepSettings(instances=instances, iterations=iterations)  # the default margin
    log(f"Table I sweep (R2 margin {base.r2_margin:g})")
    main = _sweep(base, out, "table1", workers, progress, log)
    main_table = main[0]
    log("sensitivity to K and to the sampling")
    sensitivity = {}
    for k in sorted({max(2, iterations // 2), iterations, iterations + iterations // 2}):
        for seed in (0, 1, 2):
            if (k, seed) == (iterations, 0):
                sensitivity[k, seed] = main_table
                continue
            s = SweepSettings(instances=instances, iterations=k, seed=seed)
            sensitivity[k, seed], _ = _sweep(s, out, f"K{k}_seed{seed}", workers, progress, log)
    log("convergence against the R2 margin")
    margin_tables, margin_records = {}, {}
    for m in MARGINS:
        s = SweepSettings(instances=instances, iterations=iterations, r2_margin=m)
        # the main sweep is the default-margin sweep: reuse it rather than compute it twice
        margin_tables[m], margin_records[m] = main if s == base else _sweep(s, out, f"margin{m:g}", workers,
                                                                           progress, log)
    runner, paired = _runner_up(margin_tables, base.r2_margin), {}
    if runner is not None:  # is the default closer than the next margin at every seed, or is it noise?
        log(f"the next closest margin, {runner:g}, at the other seeds")
        for seed in (1, 2):
            s = SweepSettings(instances=instances, iterations=iterations, r2_margin=runner, seed=seed)
            paired[seed], _ = _sweep(s, out, f"margin{runner:g}_seed{seed}", workers, progress, log)
    figure_margin(margin_tables, margin_records, out)
    path = out / "report.md"
    write_text(path, _report(result, analysis, main_table, sensitivity, margin_tables, margin_records, base,
                             (runner, paired)))
    return path


def _ranked_margins(margin_tables):
    """``[(largest Gramian-column deviation, margin), ...]``, closest to the paper first."""
    return sorted((d, m) for m, d in ((m, paper_deviation(t)) for m, t in margin_tables.items()) if d is not None)


def _runner_up(margin_tables, default):
    """The margin other than ``default`` whose Table I is closest to the paper's (None if none is)."""
    return next((m for _, m in _ranked_margins(margin_tables) if m != default), None)


def _worst_column(table):
    """The Gramian column and threshold where ``table`` is farthest from the paper, e.g. "Wc_max <= 1e-05"."""
    d = deviations_from_paper(table)
    name, j = max(d, key=d.get)
    return f"{name} <= {THRESHOLDS[j]:g}"


def _mean_deviation(table):
    """The mean of :func:`~beliefgames.paper.experiments.deviations_from_paper` (None without values)."""
    d = deviations_from_paper(table)
    return None if d is None else sum(d.values()) / len(d)


def _quantile(values, q):
    """A percentile for the report, "-" where there are no values (never "nan")."""
    return f"{np.percentile(values, q):.1e}" if len(values) else "-"


def _fmt(x):
    """A percentage for the report; "n/a" where there is no value (never "nan")."""
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.2f}"


def _reliability(largest_floor):
    """A sentence on whether the thresholds classify every value reliably (floor <= t/10)."""
    close = [f"{name} ({floor:.1e})" for name, floor in largest_floor.items() if floor > 0.1 * min(THRESHOLDS)]
    if not close:
        return "Every floor is at least ten times below 1e-10, so both thresholds classify every value reliably."
    return ("For " + ", ".join(close) + " the floor comes within a factor ten of 1e-10, so values of those "
            "games near 1e-10 may be misclassified; all other floors are at least ten times below it.")


def _comparison(table):
    """How far our Table I is from the paper's, per kind of spectrum."""
    def diff(names):
        return [table[n][j] - PAPER_TABLE1[n][j] for n in names for j in (0, 1)]

    parts = []
    for label, names in (("controllability-Gramian", ("Wc_min", "Wc_max")),
                         ("observability-Gramian", ("Wo_min", "Wo_max")), ("HSV", ("HSV_min", "HSV_max"))):
        d = diff(names)
        parts.append(f"{label} columns by {min(d):+.1f} to {max(d):+.1f} points")
    margin = table["settings"]["r2_margin"]
    return ("Against the paper, our " + "; ".join(parts).replace(" columns by", " columns differ by", 1)
            + f" (R2 margin {margin:g}). The paper does not state its margin on R2 (only that R2 \"was chosen "
            "sufficiently large to guarantee a bounded upper value\"), how it scaled B and C, or whether W, V, Q and "
            "R1 were random. Of these, the margin moves the observability-Gramian columns most, and the default "
            "margin is chosen on it (next subsection); the HSV column at 1e-10 is a separate matter (above).")


def _cell(table, name):
    """``% <= 1e-5 / % <= 1e-10`` of one Table I column."""
    return " / ".join(_fmt(x) for x in table[name])


def _points(x):
    return "n/a" if x is None else f"{x:.2f}"


def _margin_section(margin_tables, sensitivity, settings, paired=(None, {})):
    """Lines of "Table I as a function of the R2 margin": one row per margin beside the paper's, the
    largest deviation per margin, and why the default margin is the default; ``paired`` is the next
    closest margin and its tables at seeds 1, 2, compared with the default's (``sensitivity``)."""
    names = [name for name, _, _ in SPECTRA]
    hsv = [n for n in names if n not in GRAMIAN_COLUMNS]
    default = settings.r2_margin
    lines = [
        "### Table I as a function of the R2 margin",
        "",
        "R2 = -margin × r, with r the least bounded grid value of each game (above); the paper gives no margin.",
        "",
        "| margin | " + " | ".join(names) + " | largest deviation, Gramian columns | mean deviation, Gramian columns "
        "| largest deviation, HSV columns | naive HSV_min / HSV_max <= 1e-10 |",
        "|---" * (len(names) + 5) + "|",
        "| paper | " + " | ".join(" / ".join(f"{x:.2f}" for x in PAPER_TABLE1[n]) for n in names)
        + f" | - | - | - | {_fmt(PAPER_TABLE1['HSV_min'][1])} / {_fmt(PAPER_TABLE1['HSV_max'][1])} |",
    ]
    dev = {m: paper_deviation(t) for m, t in margin_tables.items()}
    for m, t in margin_tables.items():
        label = f"{m:g} (default)" if m == default else f"{m:g}"
        naive = t["naive_method"]
        lines.append(f"| {label} | " + " | ".join(_cell(t, n) for n in names)
                     + f" | {_points(dev[m])} | {_points(_mean_deviation(t))} | {_points(paper_deviation(t, hsv))} | "
                     f"{_fmt(naive['HSV_min'][1])} / {_fmt(naive['HSV_max'][1])} |")
    ranked = _ranked_margins(margin_tables)
    lines += ["", "Each cell is `% <= 1e-5 / % <= 1e-10`; a deviation is the largest (or mean) |ours - paper|, in",
              "points, over the columns named and both thresholds."]
    if not ranked:
        return lines + ["No margin completed a game, so no margin can be compared with the paper.", ""]
    best_dev, best = ranked[0]
    text = (f"The default margin is {default:g} (`beliefgames.paper.experiments.DEFAULT_R2_MARGIN`, the default of "
            "`SweepSettings` and of `beliefgames sweep --margin`), chosen by the largest deviation from the "
            "paper's Table I over the four Gramian columns. In this run that deviation is smallest at margin "
            f"{best:g} ({best_dev:.2f} points)")
    if best == default:
        text += (", the default" + (f"; the next best is margin {ranked[1][1]:g} ({ranked[1][0]:.2f} points)."
                                    if len(ranked) > 1 else "."))
    else:
        text += (f", not at the default ({_points(dev.get(default))} points): the default rests on 1000 games, "
                 f"K = 10; this run has {settings.instances} games, K = {settings.iterations}.")
    runner, runner_tables = paired
    ours = {seed: t for (k, seed), t in sorted(sensitivity.items()) if k == settings.iterations}
    theirs = {0: margin_tables.get(runner), **runner_tables}
    seeds = [seed for seed in sorted(theirs) if seed in ours and theirs[seed] is not None]
    pairs = {seed: (paper_deviation(ours[seed]), paper_deviation(theirs[seed])) for seed in seeds}
    seed_rows = []
    if runner is not None and len(seeds) > 1 and all(None not in d for d in pairs.values()):
        seed_rows = [f"| seed | margin {default:g}: largest / mean deviation | margin {runner:g}: largest / mean deviation |",
                     "|---|---|---|"]
        seed_rows += [f"| {seed} | {_points(pairs[seed][0])} / {_points(_mean_deviation(ours[seed]))} | "
                      f"{_points(pairs[seed][1])} / {_points(_mean_deviation(theirs[seed]))} |" for seed in seeds]
        closer = [seed for seed in seeds if pairs[seed][0] < pairs[seed][1]]
        text += (f" The same games at the default and at the next closest margin, {runner:g}, for seeds "
                 + ", ".join(str(seed) for seed in seeds) + " (table below; the default's other seeds are the "
                 "sensitivity sweeps): ")
        if len(closer) == len(seeds):
            text += "the default is closer to the paper at every seed, so the choice is not sampling noise."
            where = {_worst_column(ours[seeds[0]]), _worst_column(theirs[seeds[0]])}
            if len(where) == 1:
                text += (f" At seed {seeds[0]} both largest deviations are in {where.pop()}, which the margin hardly "
                         "moves, so they differ little; the mean deviation separates the two margins more.")
        elif not closer:
            text += f"margin {runner:g} is closer to the paper at every seed of this run."
        else:
            text += (f"the default is closer at {len(closer)} of {len(seeds)} seeds, so at this size the two margins "
                     "are within sampling noise of each other.")
    move = {label: max(abs(t[n][j] - u[n][j]) for t in margin_tables.values() for u in margin_tables.values()
                       for n in cols for j in (0, 1) if t[n][j] is not None and u[n][j] is not None)
            for label, cols in (("controllability", ("Wc_min", "Wc_max")), ("observability", ("Wo_min", "Wo_max")))
            if all(t[n][0] is not None for t in margin_tables.values() for n in cols)}
    if len(move) == 2:
        text += (f" Over these margins the controllability columns move by at most {move['controllability']:.1f} "
                 f"points and the observability columns by up to {move['observability']:.1f}: the margin acts mainly "
                 "on the observability Gramians.")
    hsv_text = ("The HSV columns are left out of the criterion. At 1e-10 the paper's HSV values (20.43 %, 36.65 %) "
                "lie 20 to 35 points below its own Gramian columns (54.67 % to 56.22 %)")
    t = margin_tables.get(default)
    if t is not None and all(t[n][1] is not None for n in names):
        gram = [t[n][1] for n in GRAMIAN_COLUMNS]
        hsv_text += (f"; ours at the default margin are {_fmt(t['HSV_min'][1])} % and {_fmt(t['HSV_max'][1])} % "
                     f"beside Gramian columns of {min(gram):.2f} % to {max(gram):.2f} %")
    hsv_text += (". The naive `sqrt(|eig(Wc Wo)|)` count (last column) is set by where that formula's round-off "
                 "floor (about 1e-8 of the largest HSV) falls, not by the belief dynamics, so no margin is chosen on it.")
    lines += ["", text, ""]
    if seed_rows:
        lines += seed_rows + [""]
    lines += [hsv_text, ""]
    return lines


def _report(result, analysis, table, sensitivity, margin_tables, margin_records, settings, paired=(None, {})):
    it = result.iterations
    low, high = result.value_bracket
    lines = [
        "# beliefgames: the paper's Section V, reproduced and extended",
        "",
        "Generated by `beliefgames paper`. Every number below was computed by this run; the paper's",
        "values are quoted beside them.",
        "",
        "## 1. Cost convergence on the paper's example (paper Fig. 1)",
        "",
        "![Fig. 1](fig1_costs.png)",
        "",
        "| k | order min | order max | cost_min | cost_max | gap |",
        "|---|---|---|---|---|---|",
    ]
    lines += [f"| {x.k} | {x.order_min} | {x.order_max} | {x.cost_min:.10f} | {x.cost_max:.10f} | {x.gap:.3e} |"
              for x in it]
    rates = [b.gap / a.gap for a, b in zip(it, it[1:]) if a.gap > 0]
    if rates:
        rate = [f"answered pair) contracts by a factor of about {np.median(rates):.2f} per iteration, so convergence "
                "is linear, not finite: every iteration certifies a tighter bracket."]
    elif it:  # one iteration (or gaps at zero): no ratio of successive gaps, and never "nan"
        rate = [f"answered pair) is {it[-1].gap:.3e} after {len(it)} iteration(s); its rate of contraction needs two "
                "iterations with a non-zero gap (run with -k 2 or more)."]
    else:
        rate = ["answered pair) is not available."]
    lines += [
        "",
        f"The value of the game lies in [{low:.10f}, {high:.10f}] (width {high - low:.2e}). The paper",
        "shows both costs converging within a few iterations; here the gap (the exploitability of the",
        *rate,
        "",
        "## 2. Decay of Gramian eigenvalues and Hankel singular values (paper Fig. 2a)",
        "",
        "![Fig. 2a](fig2a_gramians.png)",
        "",
        "Gramian factors are computed directly (square-root Smith doubling with QR) and the HSV as",
        "`svd(So' Sc)`, so values far below `1e-8` of the largest are resolved; the dotted line is the",
        "round-off floor of the last iteration, and values below it are plotted as computed.",
        "",
        "## 3. Cholesky estimates (paper Fig. 2b) and Theorem 1",
        "",
        "![Fig. 2b](fig2b_cholesky.png)",
        "",
        "delta_l comes from a generator-based LDL* of the Cauchy matrix (its diagonal equals the",
        "paper's product formula to the digits shown in the last column), with the standard bilinear",
        "transform `Ac = (A - I)(A + I)^-1`, `Bc = sqrt(2)(A + I)^-1 B`; the printed pair",
        "`(I + A)(A - I)`, `sqrt(2)(A + I)B` does not preserve the Gramian (a test shows it).",
        "",
        "| k | player | order | kappa_inf(X) | Theorem 1 holds for every l | bound / error (min, median) | max |diag(Delta) - delta| / delta_1 |",
        "|---|---|---|---|---|---|---|",
    ]
    for k, a in enumerate(analysis, start=1):
        for player in ("min", "max"):
            c = a[player].cholesky
            if c is None:
                lines.append(f"| {k} | {player} | {a[player].order} | - | {a[player].reason} | - | - |")
                continue
            loose = (f"{c.looseness.min():.1e}, {np.median(c.looseness):.1e}" if c.looseness.size else "all errors at round-off")
            lines.append(f"| {k} | {player} | {a[player].order} | {c.kappa:.1e} | { {True: 'yes', False: 'NO', None: 'n/a (A defective)'}[c.holds] } | "
                         f"{loose} | {c.ldl_diagonal_error:.1e} |")
    lines += [
        "",
        "The bound holds at every l but is loose by orders of magnitude, mainly through",
        "`kappa_inf(X)^2` and the factor `(m n)(n - l)`.",
        "",
        f"## 4. Table I: {settings.instances} random scalar games, K = {settings.iterations}, R2 margin {settings.r2_margin:g}",
        "",
        "| | ours <= 1e-5 | ours <= 1e-10 | paper <= 1e-5 | paper <= 1e-10 | naive sqrt(eig) <= 1e-5 | naive <= 1e-10 |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, _, _ in SPECTRA:
        a, b = table[name]
        pa, pb = PAPER_TABLE1[name]
        na, nb = table["naive_method"][name]
        lines.append(f"| {name} | {_fmt(a)} % | {_fmt(b)} % | {_fmt(pa)} % | {_fmt(pb)} % | {_fmt(na)} % | {_fmt(nb)} % |")
    status = ", ".join(f"{k}: {v}" for k, v in sorted(table["status"].items()))
    lines += [
        "",
        f"Instances: {status}. Wall time of this sweep: {table['seconds_wall']:.1f} s.",
        f"Belief models without Gramians (not Schur stable, so the Gramian is infinite): "
        f"{table['missing_gramians']} of {2 * settings.iterations * table['status'].get('completed', 0)}; they are left out of the percentages and counted here.",
        "Belief models that are stable but so close to instability that a spectrum's round-off floor",
        "exceeds 1e-11 (its values cannot be classified against 1e-10) are left out of that column: "
        + ", ".join(f"{k} {v}" for k, v in table["ill_conditioned"]["unreliable_systems"].items())
        + f" systems, from {len(table['ill_conditioned']['instances'])} games (listed in `table1.json`).",
        "",
        "**Choices the paper leaves open** (all are `SweepSettings` fields, stored with the results):",
        "instance i of seed s draws A, B1, B2, C1, C2 from `default_rng([s, i])` (standard normal); A is",
        f"rescaled to spectral radius {settings.spectral_radius} when larger; W, V1, V2, Q, R1 are 1;",
        "R2 = -margin × r with r the least value on the grid `10^(j/10)` for which every best response of all K",
        "iterations is bounded (found by scanning up from the k = 1 threshold, the squared H-infinity norm",
        f"of the maximiser's first model) and margin {settings.r2_margin:g}, the default (see \"Table I as a function",
        "of the R2 margin\" below).",
        "",
        "**Round-off.** Percentages count magnitudes as in the paper. Ours use the square-root method",
        "(Gramian eigenvalues are squared singular values of directly computed factors, HSV are",
        "`svd(So' Sc)`); nothing is clipped. A value is classified reliably against a threshold when the",
        "round-off floor of its computation is well below the threshold. The largest floor met in this",
        "sweep among the systems counted was "
        + ", ".join(f"{k} {v:.1e}" for k, v in table["round_off"]["largest_floor"].items()) + ". "
        + _reliability(table["round_off"]["largest_floor"]),
        "Values below their floor (counted as computed; their digits are not resolved): "
        + ", ".join(f"{k} {v}" for k, v in table["round_off"]["values_below_floor"].items()) + ".",
        "The naive columns use `eigvalsh` of the formed Gramians and `sqrt(|eig(Wc Wo)|)`, whose HSV",
        "floor is about 1e-8 of the largest value, above 1e-10: the naive HSV fractions below 1e-10",
        f"({_fmt(table['naive_method']['HSV_min'][1])} %, {_fmt(table['naive_method']['HSV_max'][1])} %) undercount against ours "
        f"({_fmt(table['HSV_min'][1])} %, {_fmt(table['HSV_max'][1])} %). The paper's HSV",
        "column at 1e-10 (20.43 %, 36.65 %) lies far below its own Gramian columns in the same direction, which",
        "suggests a computation with such a floor, although our naive count reproduces its values at no",
        "margin (see \"Table I as a function of the R2 margin\").",
        "",
        _comparison(table),
        "",
        *_margin_section(margin_tables, sensitivity, settings, paired),
        f"### Sensitivity to K and to the sampling (R2 margin {settings.r2_margin:g})",
        "",
        "| K | seed | Wc_min | Wo_min | Wc_max | Wo_max | HSV_min | HSV_max | completed | converged |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (k, seed), t in sorted(sensitivity.items()):
        cells = " | ".join(f"{_fmt(t[name][0])} / {_fmt(t[name][1])}" for name, _, _ in SPECTRA)
        lines.append(f"| {k} | {seed} | {cells} | {t['status'].get('completed', 0)} | {t['converged']}/{t['instances']} |")
    spread = max((abs(sensitivity[k, a][name][j] - sensitivity[k, b][name][j])
                  for (k, a) in sensitivity for (k2, b) in sensitivity if k2 == k
                  for name, _, _ in SPECTRA for j in (0, 1)
                  if sensitivity[k, a][name][j] is not None and sensitivity[k, b][name][j] is not None), default=0.0)
    lines += [
        "",
        "Each cell is `% <= 1e-5 / % <= 1e-10`. The fractions grow with K (a game with K iterations has",
        f"belief states up to order 2Kn); between seeds at the same K they differ by at most {spread:.1f} points.",
        "Games that did not complete are listed with their reason in that sweep's `table1.json`.",
        "",
        "## 5. Do the costs converge in all cases? Convergence against the margin on R2",
        "",
        "![Fig. 3](fig3_margin.png)",
        "",
        "A game counts as converged when its relative gap `(cost_max - cost_min)/max(1, |cost_max|)` falls",
        f"below {settings.convergence_tol:g} within K = {settings.iterations}.",
        "",
        "| margin | completed | converged within K | median k of convergence | median final relative gap | 95th percentile |",
        "|---|---|---|---|---|---|",
    ]
    for m in MARGINS:
        t, recs = margin_tables[m], margin_records[m]
        gaps = [r["gap_rel"][-1] for r in recs if r["status"] == "completed"]
        med = t["converged_at_median"]
        lines.append(f"| {m:g} | {t['status'].get('completed', 0)}/{t['instances']} | {t['converged']} | "
                     f"{'-' if med is None else f'{med:g}'} | {_quantile(gaps, 50)} | {_quantile(gaps, 95)} |")
    first, rest = margin_tables[MARGINS[0]], [margin_tables[m] for m in MARGINS[1:]]
    failed = sum(t["instances"] - t["status"].get("completed", 0) for t in margin_tables.values())
    lines += [
        "",
        f"At the least bounded R2 (margin 1), {first['converged']} of {first['instances']} games reach the tolerance",
        f"within K; with margins {', '.join(f'{m:g}' for m in MARGINS[1:])} the counts are "
        f"{', '.join(str(t['converged']) for t in rest)}. The paper's claim that the costs converge rapidly in",
        "all cases holds here once R2 keeps a margin from the boundedness threshold; at the threshold",
        "itself the contraction of the gap can be slow. Across these sweeps "
        f"{failed} game(s) failed; each is listed with its reason in its sweep's `table1.json` under `failures`.",
        "",
    ]
    return "\n".join(lines)
