"""The paper's figures, from ensembles (matplotlib, PNG)."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mjtrack.experiments.ensemble import Ensemble  # noqa: E402
from mjtrack.plots import failure_lines, save_png, trace_per_target, trails  # noqa: E402
from mjtrack.sim.log import EpisodeLog  # noqa: E402
from mjtrack.sim.metrics import nearest_target_distance  # noqa: E402

ARM_COLOURS = {"risk-aware": "tab:blue", "no-risk": "tab:red", "robot-risk": "tab:green"}
PALETTE = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
           "tab:pink", "tab:gray", "tab:olive", "tab:cyan")


def arm_colours(arms) -> dict[str, str]:
    """One colour per arm: the paper's arms keep theirs in every figure, any other arm takes
    the next palette colour that no arm of the figure has, so no two arms share one (up to
    ten arms; beyond, the palette repeats)."""
    taken = {ARM_COLOURS[arm] for arm in arms if arm in ARM_COLOURS}
    free = iter([c for c in PALETTE if c not in taken] or PALETTE)
    out = {}
    for arm in arms:
        if arm in ARM_COLOURS:
            out[arm] = ARM_COLOURS[arm]
        else:
            out[arm] = next(free, None) or PALETTE[len(out) % len(PALETTE)]
    return out


def trails_side_by_side(logs: dict[str, EpisodeLog], path: Path) -> Path:
    """The paper's motion-trail figure: one top view per arm, on the same seed."""
    fig, axes = plt.subplots(1, len(logs), figsize=(6.5 * len(logs), 5.5), squeeze=False)
    for ax, (arm, log) in zip(axes[0], logs.items(), strict=True):
        trails(log, ax)
        ax.set_title(f"{arm} · {log.scenario} · seed {log.seed}", fontsize=10)
    return save_png(fig, path)


def traces_per_arm(logs: dict[str, EpisodeLog], path: Path) -> Path:
    """Tr(P_j) of each target over time, one panel per arm, failures marked."""
    fig, axes = plt.subplots(len(logs), 1, figsize=(7, 3 * len(logs)), sharex=True,
                             squeeze=False)
    for ax, (arm, log) in zip(axes[:, 0], logs.items(), strict=True):
        trace_per_target(log, ax)
        ax.set_title(arm, fontsize=9)
    axes[-1, 0].set_xlabel("step")
    return save_png(fig, path)


def comparison(logs: dict[str, EpisodeLog], path: Path) -> Path:
    """The paper's comparison figure: total tracking error and Δ over time for both arms of
    one run, failures marked in each arm's colour."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    colours = arm_colours(logs)
    for arm, log in logs.items():
        colour = colours[arm]
        top.semilogy(log.filter_trace().sum(axis=1), color=colour, label=arm)
        bottom.step(np.arange(len(log.delta)), log.delta, where="post", color=colour,
                    label=arm)
        for ax in (top, bottom):
            failure_lines(log, ax, colour, f"{arm} failure" if ax is top else None)
    top.set_ylabel("total tracking error Tr(P)")
    bottom.set_ylabel("sensing margin Δ")
    bottom.axhline(0, color="k", lw=0.6)
    bottom.set_xlabel("step")
    top.legend(fontsize=7)
    bottom.legend(fontsize=7)
    return save_png(fig, path)


def distances(logs: dict[str, EpisodeLog], path: Path) -> Path:
    """Each robot's distance to its nearest true target over time, per arm: risk-aware
    keeps its distance; with the paper's additive SOG one robot may still go close while
    another stays far and covers the team's safety (MODEL.md §8)."""
    fig, axes = plt.subplots(1, len(logs), figsize=(6 * len(logs), 3.5), sharey=True,
                             squeeze=False)
    for ax, (arm, log) in zip(axes[0], logs.items(), strict=True):
        distance = nearest_target_distance(log.robots, log.targets)
        for i in range(distance.shape[1]):
            ax.plot(distance[:, i], label=f"robot {i + 1}")
        ax.set_title(arm, fontsize=9)
        ax.set_xlabel("step")
        ax.legend(fontsize=7)
    axes[0, 0].set_ylabel("distance to nearest target")
    return save_png(fig, path)


def _band(ax, band: dict, colour, label, log_scale=False):
    """Mean and ±1 std; on a log axis the lower edge stops at the lowest run, where
    mean − std would reach below zero."""
    mean, std = band["mean"], band["std"]
    steps = np.arange(len(mean))
    low = np.maximum(mean - std, band["min"]) if log_scale else mean - std
    ax.plot(steps, mean, color=colour, label=label)
    ax.fill_between(steps, low, mean + std, color=colour, alpha=0.25, lw=0)


def ensemble_bands(ensemble: Ensemble, path: Path) -> Path:
    """The paper's ensemble figure: mean ± 1 std over runs of the team tracking error and
    of Δ for each arm, and of the sensors lost so far."""
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    colours = arm_colours(ensemble.arms)
    for arm in ensemble.arms:
        if not ensemble.runs[arm]:
            continue
        bands = ensemble.bands(arm)
        colour = colours[arm]
        label = f"{arm} ({len(ensemble.runs[arm])} runs)"
        _band(axes[0], bands["team_trace_P"], colour, label, log_scale=True)
        _band(axes[1], bands["delta"], colour, label)
        _band(axes[2], bands["failures"], colour, label)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("team tracking error Tr(P)")
    axes[1].set_ylabel("sensing margin Δ")
    axes[1].axhline(0, color="k", lw=0.6)
    axes[2].set_ylabel("sensors lost")
    axes[2].set_xlabel("step")
    axes[0].set_title(f"{ensemble.scenario}: mean ± 1 std over runs (on the log axis the "
                      "band stops at the lowest run)", fontsize=9)
    for ax in axes:
        ax.legend(fontsize=7, loc="best")
    return save_png(fig, path)


def tradeoff(curves: dict[str, dict], path: Path) -> Path:
    """The paper's trade-off figure: Tr(P)⁻¹ and Tr(O_Π) of the generated configurations
    against the hand-fixed Δ, failures off and on (mean ± 1 std over runs)."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    styles = {"failures_off": ("k", "o-", "failures off"),
              "failures_on": ("tab:orange", "s--", "failures on")}
    for name, curve in curves.items():
        colour, style, label = styles[name]
        delta = np.array(curve["delta"])
        for ax, key in ((left, "tracking_quality"), (right, "safety")):
            ax.errorbar(delta, curve[key], yerr=curve[f"{key}_std"], fmt=style, color=colour,
                        ms=4, capsize=2, label=label)
    left.set_ylabel("tracking quality Tr(P)⁻¹")
    right.set_ylabel("safety Tr(O_Π)")
    for ax in (left, right):
        ax.set_xscale("log")
        ax.set_xlabel("sensing margin Δ (fixed)")
        ax.legend(fontsize=8)
    return save_png(fig, path)
