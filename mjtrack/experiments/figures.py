"""The paper's figures, from ensembles and from run 0 of each arm (matplotlib, in
:mod:`mjtrack.style`; PNG with SVG and PDF beside). Panels of one figure share their axis
ranges and their one legend; each arm keeps its colour, line style and marker."""

from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D

from mjtrack import style
from mjtrack.experiments.ensemble import Ensemble
from mjtrack.plots import (
    field_peak,
    plane_limits,
    risk_colour_bar,
    step_label,
    trace_per_target,
    trails,
)
from mjtrack.sim.log import EpisodeLog
from mjtrack.sim.metrics import nearest_target_distance


def run_zero(logs: dict[str, EpisodeLog]) -> str:
    """What the runs shown are, for a caption: run 0 of each arm, with its seed."""
    log = next(iter(logs.values()))
    seeds = {log.seed for log in logs.values()}
    if len(seeds) == 1:
        return (f"{log.scenario}, run 0 of each arm\nrun seed {log.seed} in every arm: the "
                "same target motion and noise")
    return f"{log.scenario}, run 0 of each arm\nrun seeds " + ", ".join(
        f"{arm} {log.seed}" for arm, log in logs.items())


@style.styled
def trails_side_by_side(logs: dict[str, EpisodeLog], path: Path) -> Path:
    """The paper's motion-trail figure: one top view per arm, on the same seed, over one
    range of the plane and one colour scale of the risk field at the last step."""
    limits, peak = plane_limits(logs.values()), field_peak(logs.values())
    (x0, x1), (y0, y1) = limits
    panel = 3.6
    fig = style.figure(panel * len(logs) * (x1 - x0) / (y1 - y0) + 1.2, panel + 1.1)
    axes = fig.subplots(1, len(logs), squeeze=False, sharex=True, sharey=True)[0]
    for ax, (arm, log) in zip(axes, logs.items(), strict=True):
        image, handles = trails(log, ax, limits, peak)
        ax.set_title(arm)
    for ax in axes[1:]:
        ax.set_ylabel("")
    risk_colour_bar(fig, image, list(axes), log)
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 7))
    fig.suptitle(run_zero(logs))
    return style.save(fig, path)


@style.styled
def traces_per_arm(logs: dict[str, EpisodeLog], path: Path) -> Path:
    """Tr(P_j) of each target over time, one panel per arm on one scale, failures marked."""
    fig = style.figure(7, 2.3 * len(logs) + 0.8)
    axes = fig.subplots(len(logs), 1, sharex=True, sharey=True, squeeze=False)[:, 0]
    for ax, (arm, log) in zip(axes, logs.items(), strict=True):
        trace_per_target(log, ax)
        ax.set_title(arm)
    axes[-1].set_xlabel(step_label(log))
    handles, labels = axes[0].get_legend_handles_labels()
    for ax in axes[1:]:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels))
    fig.suptitle(run_zero(logs))
    return style.save(fig, path)


@style.styled
def comparison(logs: dict[str, EpisodeLog], path: Path) -> Path:
    """The paper's comparison figure: total tracking error and Δ over time for each arm of
    one run; a sensor lost is a marker of the arm on its Δ curve."""
    fig = style.figure(7, 5.6)
    top, bottom = fig.subplots(2, 1, sharex=True)
    styles = style.arm_styles(logs)
    total = {arm: log.filter_trace().sum(axis=1) for arm, log in logs.items()}
    for arm, log in logs.items():
        colour, line, marker = styles[arm]
        top.plot(total[arm], color=colour, ls=line, label=arm)
        steps = np.arange(len(log.delta))
        bottom.step(steps, log.delta, where="post", color=colour, ls=line)
        if len(log.failures):
            lost = np.unique(log.failures[:, 0]) + 1
            bottom.plot(lost, log.delta[lost], marker, color=colour, ms=5, ls="")
    if style.spans_decades(*total.values()):
        top.set_yscale("log")
    top.set_ylabel(r"team tracking error $\mathrm{Tr}(P)$ [m²]")
    bottom.set_ylabel(r"sensing margin $\Delta$")
    bottom.axhline(0, color="k", lw=0.6)
    bottom.set_xlabel(step_label(log))
    handles = [Line2D([], [], color=c, ls=ls, marker=m, label=arm)
               for arm, (c, ls, m) in styles.items()]
    handles.append(Line2D([], [], color="0.3", marker="o", ls="", label="marker: sensor lost"))
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles))
    fig.suptitle(run_zero(logs))
    return style.save(fig, path)


@style.styled
def distances(logs: dict[str, EpisodeLog], path: Path) -> Path:
    """Each robot's distance to its nearest true target over time, per arm: risk-aware
    keeps its distance; with the paper's additive SOG one robot may still go close while
    another stays far and covers the team's safety (the SOG sums over robots)."""
    fig = style.figure(2.6 * len(logs) + 0.6, 3.0)
    axes = fig.subplots(1, len(logs), sharex=True, sharey=True, squeeze=False)[0]
    for ax, (arm, log) in zip(axes, logs.items(), strict=True):
        distance = nearest_target_distance(log.robots, log.targets)
        for i in range(distance.shape[1]):
            ax.plot(distance[:, i], color=style.ROBOT_COLOURS[i % len(style.ROBOT_COLOURS)],
                    label=f"robot r{i + 1}")
        ax.set_title(arm)
        ax.set_xlabel(step_label(log))
    axes[0].set_ylabel("distance to nearest target [m]")
    axes[0].set_ylim(bottom=0)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels))
    fig.suptitle(run_zero(logs))
    return style.save(fig, path)


def _band(ax, band: dict, arm_style, label, log_scale=False):
    """Mean and ±1 std; on a log axis the lower edge stops at the lowest run, where
    mean − std would reach below zero."""
    colour, line, marker = arm_style
    mean, std = band["mean"], band["std"]
    steps = np.arange(len(mean))
    low = np.maximum(mean - std, band["min"]) if log_scale else mean - std
    ax.plot(steps, mean, color=colour, ls=line, marker=marker,
            markevery=max(1, len(steps) // 8), ms=4, label=label)
    ax.fill_between(steps, low, mean + std, color=colour, alpha=0.18, lw=0)


@style.styled
def ensemble_bands(ensemble: Ensemble, path: Path) -> Path:
    """The paper's ensemble figure: mean ± 1 std over runs of the team tracking error and
    of Δ for each arm, and of the sensors lost so far."""
    fig = style.figure(7, 7.4)
    axes = fig.subplots(3, 1, sharex=True)
    styles = style.arm_styles(ensemble.arms)
    drawn = [arm for arm in ensemble.arms if ensemble.runs[arm]]
    bands = {arm: ensemble.bands(arm) for arm in drawn}
    log_scale = style.spans_decades(*(b["team_trace_P"]["mean"] for b in bands.values()))
    for arm in drawn:
        label = f"{arm} ({len(ensemble.runs[arm])} runs)"
        _band(axes[0], bands[arm]["team_trace_P"], styles[arm], label, log_scale=log_scale)
        _band(axes[1], bands[arm]["delta"], styles[arm], label)
        _band(axes[2], bands[arm]["failures"], styles[arm], label)
    if log_scale:
        axes[0].set_yscale("log")
    axes[0].set_ylabel(r"team tracking error $\mathrm{Tr}(P)$ [m²]")
    axes[1].set_ylabel(r"sensing margin $\Delta$")
    axes[1].axhline(0, color="k", lw=0.6)
    axes[2].set_ylabel("sensors lost so far")
    axes[2].set_xlabel("control step")
    runs = {len(ensemble.runs[arm]) for arm in drawn}
    count = f"{runs.pop()} runs per arm" if len(runs) == 1 else "runs per arm as listed"
    fig.suptitle(f"{ensemble.scenario}: mean ± 1 std over {count} (paired seeds)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 3))
    return style.save(fig, path)


@style.styled
def unseen_per_arm(ensemble: Ensemble, path: Path) -> Path:
    """Among obstacles (MODEL.md §13): per step, the share of each arm's runs in which some
    target was seen by no robot, and over the steps so far the mean number of such steps
    (± 1 std over runs)."""
    fig = style.figure(7, 5.2)
    axes = fig.subplots(2, 1, sharex=True)
    styles = style.arm_styles(ensemble.arms)
    drawn = [arm for arm in ensemble.arms if ensemble.runs[arm]]
    for arm in drawn:
        unseen = np.stack([run.series["unseen_targets"] for run in ensemble.runs[arm]]) > 0
        colour, line, marker = styles[arm]
        label = f"{arm} ({len(unseen)} runs)"
        steps = np.arange(unseen.shape[1])
        axes[0].plot(steps, unseen.mean(axis=0), color=colour, ls=line, lw=1.0, label=label)
        running = np.cumsum(unseen, axis=1)
        _band(axes[1], {"mean": running.mean(axis=0), "std": running.std(axis=0),
                        "min": running.min(axis=0), "max": running.max(axis=0)},
              styles[arm], label)
    axes[0].set_ylabel("runs with a target\nseen by no robot")
    axes[0].set_ylim(-0.03, 1.03)
    axes[1].set_ylabel("steps with a target\nseen by no robot, so far")
    axes[1].set_xlabel("control step")
    fig.suptitle(f"{ensemble.scenario}: hard line of sight in the simulator (paired seeds)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 3))
    return style.save(fig, path)


@style.styled
def tradeoff(curves: dict[str, dict], path: Path) -> Path:
    """The paper's trade-off figure: Tr(P)⁻¹ and Tr(O_Π) of the generated configurations
    against the hand-fixed Δ, failures off and on (mean ± 1 std over runs)."""
    fig = style.figure(8, 3.6)
    left, right = fig.subplots(1, 2)
    styles = {"failures_off": ("k", "o-", "failures off"),
              "failures_on": (style.FAILURE_COLOUR, "s--", "failures on")}
    deltas = []
    for name, curve in curves.items():
        colour, line, label = styles[name]
        delta = np.array(curve["delta"])
        deltas.append(delta)
        for ax, key in ((left, "tracking_quality"), (right, "safety")):
            ax.errorbar(delta, curve[key], yerr=curve[f"{key}_std"], fmt=line, color=colour,
                        ms=4, capsize=2, label=label)
    left.set_ylabel(r"tracking quality $\mathrm{Tr}(P)^{-1}$ [m⁻²]")
    right.set_ylabel(r"safety $\mathrm{Tr}(O_\Pi)$")
    for ax in (left, right):
        if style.spans_decades(*deltas):
            ax.set_xscale("log")
        ax.set_xlabel(r"sensing margin $\Delta$ (fixed)")
    handles, labels = left.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels))
    fig.suptitle("trade-off: mean ± 1 std over runs per fixed Δ")
    return style.save(fig, path)
