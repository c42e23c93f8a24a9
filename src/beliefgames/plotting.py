"""Figures shared by the command line: a non-interactive pyplot, saving as PNG and PDF,
the order study, and the closed-loop simulation (states, beliefs, running cost, positions)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["pyplot", "save", "figure_reduce", "figure_simulation", "figure_positions"]


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend with the project's style."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 110, "axes.grid": True, "grid.alpha": 0.3, "font.size": 9})
    return plt


def save(fig, out, name):
    """Write ``out/name.png`` and ``out/name.pdf``; returns both paths."""
    from .io import write_atomically

    out = Path(out)
    paths = []
    for ext in ("png", "pdf"):
        path = out / f"{name}.{ext}"
        write_atomically(path, lambda fh: fig.savefig(fh, format=ext, bbox_inches="tight"), binary=True)
        paths.append(path)
    pyplot().close(fig)
    return paths


def figure_reduce(rows, value, game, profile, rounds, out):
    """Relative exploitability (zero-sum) or NashConv of reduced profiles against the order."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    zero_sum = game.zero_sum
    word = "exploitability" if zero_sum else "NashConv"
    ok = [r for r in rows if r.nash_conv is not None and r.nash_conv.total is not None]
    ax.semilogy([r.order for r in ok], [max(r.nash_conv.total / abs(value), 1e-17) for r in ok], "o-",
                label=f"{word} / {'value' if zero_sum else 'largest |cost|'} of the reduced profile")
    bad = [r.order for r in rows if r.nash_conv is None or r.nash_conv.total is None]
    if bad:
        ax.plot(bad, [1.0] * len(bad), "rx", ms=8, label="unbounded or unstable")
    ax.axhline(1e-6, color="0.5", ls="--", lw=1, label="1e-6")
    ax.set_xlabel("order r of every strategy")
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # orders are whole numbers
    ax.set_ylabel(f"relative {word}")
    full = ", ".join(str(s.order) for s in profile.values())
    ax.set_title(f"Reduced strategies after {rounds} round(s) (full orders {full})")
    ax.legend(fontsize=8)
    return save(fig, out, "reduce")


_COLORS = ("C0", "C3", "C2", "C1", "C4", "C5", "C6")


def figure_simulation(sim, beliefs, out, labels=None):
    """Run 0's states with every best responder's estimate (±1 sigma), and the running average costs.

    ``beliefs`` maps player names to :class:`~beliefgames.simulation.Beliefs` (or None for a strategy
    without a belief model).  For a zero-sum game the cost panel shows J; otherwise every player's cost.
    """
    plt = pyplot()
    game = sim.game
    n = sim.x.shape[2]
    labels = labels or [f"x{i + 1}" for i in range(n)]
    T = np.arange(sim.x.shape[1])
    fig, axes = plt.subplots(n + 1, 1, figsize=(8, 1.8 * (n + 1)), sharex=True)
    role = {game.names[0]: "minimiser", game.names[1]: "maximiser"} if game.zero_sum else {}
    for i, ax in enumerate(axes[:-1]):
        ax.plot(T, sim.x[0, :, i], "k-", lw=1, label="true state")
        for (name, b), color in zip(beliefs.items(), _COLORS):
            if b is None:
                continue
            mean, sd = b.state[0, :, i], np.sqrt(b.state_cov[:, i, i])
            ax.plot(T, mean, color=color, lw=0.9, label=f"{role.get(name, name)}'s estimate")
            ax.fill_between(T, mean - sd, mean + sd, color=color, alpha=0.15)
        ax.set_ylabel(labels[i])
    axes[0].legend(loc="upper right", fontsize=7, ncol=4)
    axes[0].set_title("One simulated run: true state and each player's belief (±1σ bands)")
    ax = axes[-1]
    t = np.arange(1, sim.x.shape[1])
    shown = game.names[:1] if game.zero_sum else game.names
    averages, bands, ci = sim.running_averages, sim.running_ci95s, sim.ci95s
    positive = all(np.all(averages[name] > 0) for name in shown)
    for name, color in zip(shown, _COLORS[2:] if game.zero_sum else _COLORS):
        who = "J" if game.zero_sum else f"J_{name}"
        ax.plot(t, averages[name], color, label=f"running average of {who} over {sim.runs} runs")
        ax.fill_between(t, bands[name][:, 0], bands[name][:, 1], color=color, alpha=0.2)
        if sim.analytic_costs is not None:
            ax.axhline(sim.analytic_costs[name], color=color, ls="--", lw=1,
                       label=f"analytic {who} = {sim.analytic_costs[name]:.4f}")
        lo, hi = ci[name]
        ax.axhspan(lo, hi, xmin=sim.burn_in / t[-1], color=color, alpha=0.3,
                   label=f"{who} after t = {sim.burn_in}: {sim.average_costs[name]:.4f}, 95 % CI [{lo:.4f}, {hi:.4f}]")
    if positive:
        ax.set_yscale("log")
    ax.set_ylabel("average cost")
    ax.set_xlabel("time step t")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return save(fig, out, "simulation_states")


def _ellipse(ax, center, cov, color, scale=2.0):
    lam, U = np.linalg.eigh(cov)
    angle = np.linspace(0, 2 * np.pi, 60)
    pts = center[:, None] + scale * U @ (np.sqrt(np.clip(lam, 0, None))[:, None] * np.vstack([np.cos(angle), np.sin(angle)]))
    ax.plot(pts[0], pts[1], color=color, lw=0.8, alpha=0.8)


def figure_positions(positions, belief_min, belief_max, out, zoom_steps=150):
    """Absolute positions of pursuer and evader (run 0) with each player's estimate of the other:
    the whole run, and the first ``zoom_steps`` steps with 2-sigma covariance ellipses."""
    plt = pyplot()
    p, e = positions["pursuer"][0], positions["evader"][0]
    p_hat_e = p - belief_min.state[0, :, :2]  # the pursuer's estimate of the evader's position
    e_hat_p = e + belief_max.state[0, :, :2]  # the evader's estimate of the pursuer's position
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.5))
    zoom = min(zoom_steps, p.shape[0])
    every = max(1, zoom // 10)
    for ax, stop, title in ((axes[0], p.shape[0], f"whole run ({p.shape[0] - 1} steps)"),
                            (axes[1], zoom, f"first {zoom - 1} steps, 2σ ellipses every {every} steps")):
        ax.plot(p[:stop, 0], p[:stop, 1], "C0-", lw=1.5, label="pursuer")
        ax.plot(e[:stop, 0], e[:stop, 1], "C3-", lw=1.5, label="evader")
        ax.plot(p_hat_e[:stop, 0], p_hat_e[:stop, 1], "C0:", lw=1, label="pursuer's estimate of the evader")
        ax.plot(e_hat_p[:stop, 0], e_hat_p[:stop, 1], "C3:", lw=1, label="evader's estimate of the pursuer")
        ax.plot(*p[0], "C0o", ms=7)
        ax.plot(*e[0], "C3o", ms=7)
        ax.set_xlabel("position x")
        ax.set_ylabel("position y")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(title)
    for t in range(0, zoom, every):
        _ellipse(axes[1], p_hat_e[t], belief_min.state_cov[t, :2, :2], "C0")
        _ellipse(axes[1], e_hat_p[t], belief_max.state_cov[t, :2, :2], "C3")
    axes[0].legend(fontsize=8, loc="best")
    fig.suptitle("Pursuit-evasion, one run (dots: start; the evader absorbs the process noise)")
    fig.tight_layout()
    return save(fig, out, "simulation_positions")
