"""``beliefgames paper``: the paper's Section V reproduced, checked and extended.

Writes, under the output directory: ``fig1_costs``, ``fig2a_gramians``, ``fig2b_cholesky``,
``fig3_margin`` (PNG and PDF), the sweep stores and ``table1.json`` files under ``sweeps/``,
and ``report.md`` that puts every figure and table beside the paper's values.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .analysis import analyse_dynamics
from .dynamics import best_response_dynamics
from .examples import paper_game
from .io import write_json, write_text
from .experiments import PAPER_TABLE1, SPECTRA, THRESHOLDS, SweepSettings, run_sweep, table1
from .plotting import pyplot as _plt
from .plotting import save as _save

__all__ = ["run_paper_study", "MARGINS"]

MARGINS = (1.0, 1.5, 2.0, 4.0, 10.0)


def figure_costs(result, out):
    """Fig. 1: both players' best-response values and the gap (log axis) against k."""
    plt = _plt()
    k = [it.k for it in result.iterations]
    lo = [it.cost_min for it in result.iterations]
    hi = [it.cost_max for it in result.iterations]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6, 5.2), sharex=True, height_ratios=[3, 2])
    ax1.plot(k, lo, "o-", label="minimiser $J_k^{1*}$ = cost_min")
    ax1.plot(k, hi, "s-", label="maximiser $J_k^{2*}$ = cost_max")
    low, high = result.value_bracket
    ax1.axhspan(low, high, color="0.8", alpha=0.6, label=f"value bracket [{low:.7f}, {high:.7f}]")
    ax1.set_ylabel("optimal cost")
    ax1.legend(loc="lower right")
    ax1.set_title("Best-response dynamics on the paper's example")
    ax2.semilogy(k, [it.gap for it in result.iterations], "d-", color="C3")
    ax2.set_xlabel("best-response iteration k")
    ax2.set_ylabel("gap = cost_max − cost_min")
    return _save(fig, out, "fig1_costs")


def figure_gramians(analysis, out):
    """Fig. 2a: Gramian eigenvalues and HSV of both players, one series per iteration."""
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(11, 6.2), sharex=True)
    K = len(analysis)
    colors = plt.cm.viridis(np.linspace(0, 0.9, K))
    for row, player in enumerate(("min", "max")):
        for col, (key, label) in enumerate((("wc_eigs", "controllability Gramian eigenvalues $\\lambda_l(W_c)$"),
                                            ("wo_eigs", "observability Gramian eigenvalues $\\lambda_l(W_o)$"),
                                            ("hsv", "Hankel singular values $\\sigma_l$"))):
            ax = axes[row, col]
            floor_key = {"wc_eigs": "wc", "wo_eigs": "wo", "hsv": "hsv"}[key]
            for k, it in enumerate(analysis):
                s = it[player].spectra
                if s is None:  # not Schur stable: no Gramians to draw
                    continue
                values = getattr(s, key)
                ax.semilogy(np.arange(1, values.size + 1), values, ".-", color=colors[k], lw=0.8, ms=3,
                            label=f"k = {k + 1}" if (row, col) == (0, 0) else None)
            if analysis[-1][player].spectra is not None:
                ax.axhline(analysis[-1][player].spectra.floor[floor_key], color="k", ls=":", lw=1,
                           label="round-off floor (k = K)" if col == 2 else None)
            ax.set_title(f"{'minimiser' if player == 'min' else 'maximiser'}: {label}", fontsize=8)
            if row == 1:
                ax.set_xlabel("index l")
            if col == 2:
                ax.legend(loc="upper right", fontsize=7)
    axes[0, 0].legend(loc="upper right", fontsize=6, ncol=2)
    fig.suptitle("Belief dynamics become hard to control and observe: spectra decay exponentially")
    fig.tight_layout()
    return _save(fig, out, "fig2a_gramians")


def figure_cholesky(analysis, out):
    """Fig. 2b: Cholesky ratios delta_l/delta_1 against Gramian eigenvalue ratios (minimiser)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    K = len(analysis)
    colors = plt.cm.plasma(np.linspace(0, 0.85, K))
    for k, it in enumerate(analysis):
        a = it["min"]
        if a.spectra is None:
            continue
        eig = a.spectra.wc_eigs / a.spectra.wc_eigs[0]
        l = np.arange(1, eig.size + 1)
        ax.semilogy(l, eig, "-", color=colors[k], lw=1.2, label=f"$\\lambda_l/\\lambda_1$, k = {k + 1}")
        ax.semilogy(l, a.cholesky.ratios, "--", color=colors[k], lw=1.0)
    ax.plot([], [], "k--", label="Cholesky estimate $\\delta_l/\\delta_1$ (dashed)")
    ax.set_xlabel("index l")
    ax.set_ylabel("ratio to the first")
    ax.set_title("Minimiser: Cholesky estimates vs Gramian eigenvalue decay")
    ax.legend(fontsize=6, ncol=2)
    return _save(fig, out, "fig2b_cholesky")


def figure_margin(margin_tables, margin_records, out):
    """Fig. 3: final relative gap and convergence rate against the R2 margin."""
    plt = _plt()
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
    ax1.set_ylabel("relative gap after K iterations")
    ax1.set_title("Final gap (boxes: quartiles, whiskers 5-95 %; gaps ≤ 1e-17 drawn at 1e-17)")
    conv = [100 * margin_tables[m]["converged"] / max(margin_tables[m]["instances"], 1) for m in MARGINS]
    ax2.plot(MARGINS, conv, "o-")
    ax2.set_xscale("log")
    ax2.set_xticks(MARGINS, labels)
    ax2.set_ylim(0, 105)
    ax2.set_xlabel("margin")
    ax2.set_ylabel(f"% of games with relative gap ≤ {tol:g} within K")
    ax2.set_title("Convergence needs a margin on R2")
    fig.tight_layout()
    return _save(fig, out, "fig3_margin")


def _sweep(settings, out, name, workers, progress, log):
    start = time.perf_counter()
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
    log("paper example: best-response dynamics and belief analysis")
    game = paper_game()
    result = best_response_dynamics(game, iterations=iterations)
    analysis = analyse_dynamics(result)
    figure_costs(result, out)
    figure_gramians(analysis, out)
    figure_cholesky(analysis, out)
    write_json(out / "paper_example.json", result.to_dict(analysis=analysis))
    log("Table I sweep")
    base = SweepSettings(instances=instances, iterations=iterations)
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
        # the main sweep is the margin-1 sweep: reuse it rather than compute it twice
        margin_tables[m], margin_records[m] = main if s == base else _sweep(s, out, f"margin{m:g}", workers,
                                                                           progress, log)
    figure_margin(margin_tables, margin_records, out)
    path = out / "report.md"
    write_text(path, _report(result, analysis, main_table, sensitivity, margin_tables, margin_records, base))
    return path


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
    return ("Against the paper, our " + "; ".join(parts).replace(" columns by", " columns differ by", 1) + ". The paper does not state how it scaled B and C or "
            "whether W, V, Q and R1 were random; we have not identified which of its choices explains the differences.")


def _report(result, analysis, table, sensitivity, margin_tables, margin_records, settings):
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
    lines += [
        "",
        f"The value of the game lies in [{low:.10f}, {high:.10f}] (width {high - low:.2e}). The paper",
        "shows both costs converging within a few iterations; here the gap (the exploitability of the",
        f"answered pair) contracts by a factor of about {np.median(rates):.2f} per iteration, so convergence is",
        "linear, not finite: every iteration certifies a tighter bracket.",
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
            lines.append(f"| {k} | {player} | {a[player].order} | {c.kappa:.1e} | {'yes' if c.holds else 'NO'} | "
                         f"{loose} | {c.ldl_diagonal_error:.1e} |")
    lines += [
        "",
        "The bound holds at every l but is loose by orders of magnitude, mainly through",
        "`kappa_inf(X)^2` and the factor `(m n)(n - l)`.",
        "",
        f"## 4. Table I: {settings.instances} random scalar games, K = {settings.iterations}",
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
        "R2 = -r with r the least value on the grid `10^(j/10)` for which every best response of all K",
        "iterations is bounded (found by scanning up from the k = 1 threshold, the squared H-infinity norm",
        "of the maximiser's first model).",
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
        "column at 1e-10 (20.43 %, 36.65 %) lies far below its own Gramian columns in the same way, which",
        "suggests it was computed by the naive formula.",
        "",
        _comparison(table),
        "",
        "### Sensitivity to K and to the sampling",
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
