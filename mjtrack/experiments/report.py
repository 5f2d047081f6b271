"""``report.html``: the tables, figures and videos that ``reproduce`` and ``compare`` wrote
into their output folder, on one page a browser opens from the folder itself.

The page is self-contained: its style is inline, it loads no script, font or style from
the network, and it links the folder's own files by relative paths (each figure's PNG, with
its SVG and PDF beside it; each video's MP4), so the folder can be moved or archived whole."""

import html
from collections.abc import Iterable
from pathlib import Path
from urllib.parse import quote

from mjtrack import outputs
from mjtrack.experiments.ensemble import format_stat

STYLE = """
body { font: 15px/1.45 "DejaVu Sans", "Helvetica Neue", Arial, sans-serif; color: #1e1e1e;
       max-width: 1100px; margin: 2em auto; padding: 0 1em; background: #fbfbf9; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.25em; margin-top: 2em; border-bottom: 1px solid #ddd; }
p.meta { color: #555; margin-top: 0; }
table { border-collapse: collapse; margin: 0.8em 0 1.2em; font-size: 0.92em; }
th, td { padding: 0.3em 0.7em; border-bottom: 1px solid #e4e4e4; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { background: #f0efeb; font-weight: 600; }
figure { margin: 1.2em 0; }
figure img, figure video { max-width: 100%; max-height: 760px; width: auto; height: auto;
                           border: 1px solid #e4e4e4;
                           background: white; }
figcaption { color: #444; font-size: 0.92em; margin-top: 0.3em; }
figcaption a { color: #1565c0; }
"""

SUMMARY_COLUMNS = (
    ("runs", lambda arm: str(arm["seeds"])),
    ("sensors lost", lambda arm: format_stat(arm["failures"])),
    ("final Δ", lambda arm: format_stat(arm["final_delta"])),
    ("mean team Tr(P) [m²]", lambda arm: format_stat(arm["mean_trace_P"])),
    ("mean distance [m]", lambda arm: format_stat(arm["mean_distance"])),
    ("closest robot [m]", lambda arm: format_stat(arm["closest_robot_distance"])),
    ("unobservable runs", lambda arm: f"{arm['unobservable_runs']}/{arm['seeds']}"),
    ("runs losing a robot", lambda arm: f"{arm['runs_losing_a_robot']}/{arm['seeds']}"),
)
"""The columns of an arm's row: ensemble figures as mean ± std over its runs."""
OBSTACLE_COLUMNS = (
    ("steps with a target unseen", lambda arm: format_stat(arm["unseen_steps"])),
    ("longest unseen stretch", lambda arm: format_stat(arm["longest_unseen"])),
    ("robot–obstacle contacts", lambda arm: format_stat(arm["obstacle_contacts"])),
    ("detections blocked", lambda arm: format_stat(arm["blocked_detection_share"])),
)
"""The obstacles experiment's further columns (MODEL.md §13): steps in which a target was seen
by no robot, the longest such stretch, (robot, step) contacts with an obstacle and the share
of detection draws an obstacle hid."""


def text(value) -> str:
    return html.escape(str(value), quote=True)


def link(folder: Path, path: Path) -> str:
    """``path`` relative to ``folder``, quoted for an attribute."""
    return quote(path.relative_to(folder).as_posix())


def table(header: Iterable[str], rows: Iterable[Iterable[str]]) -> str:
    head = "".join(f"<th>{text(cell)}</th>" for cell in header)
    body = "".join("<tr>" + "".join(f"<td>{text(cell)}</td>" for cell in row) + "</tr>"
                   for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def arms_table(arms: dict[str, dict], extra=()) -> str:
    """A row per arm of :data:`SUMMARY_COLUMNS` and ``extra`` (name, cell of arm) columns."""
    columns = (*SUMMARY_COLUMNS, *extra)
    return table(("arm", *(name for name, _ in columns)),
                 ((label, *(cell(arm) for _, cell in columns)) for label, arm in arms.items()))


def figure(folder: Path, path: Path, caption: str) -> str:
    """A figure's PNG with links to its SVG and PDF; '' when it was not drawn."""
    if not path.exists():
        return ""
    vectors = " · ".join(f'<a href="{link(folder, path.with_suffix(s))}">{s[1:].upper()}</a>'
                         for s in (".svg", ".pdf") if path.with_suffix(s).exists())
    return (f'<figure><img src="{link(folder, path)}" alt="{text(caption)}">'
            f"<figcaption>{text(caption)}{' — ' + vectors if vectors else ''}"
            "</figcaption></figure>")


def video(folder: Path, path: Path, caption: str) -> str:
    """A video player for ``path``; '' when it was not made."""
    if not path.exists():
        return ""
    return (f'<figure><video controls muted preload="metadata" '
            f'src="{link(folder, path)}"></video>'
            f'<figcaption>{text(caption)} — <a href="{link(folder, path)}">MP4</a>'
            "</figcaption></figure>")


def page(title: str, meta: dict, sections: list[str]) -> str:
    versions = meta.get("versions", {})
    facts = [f"finished {meta.get('finished', '?')}",
             f"mjtrack {versions.get('mjtrack', '?')}"
             + (f" ({versions['git'][:10]})" if versions.get("git") else ""),
             f"MuJoCo {versions.get('mujoco', '?')}", str(meta.get("machine", "?"))]
    if meta.get("wall_s") is not None:
        facts.append(f"{meta['wall_s']:.0f} s wall")
    if meta.get("interrupted"):
        facts.append(f"interrupted during {meta['interrupted']}")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{text(title)}</title><style>{STYLE}</style></head><body>"
            f"<h1>{text(title)}</h1><p class=\"meta\">{text(' · '.join(facts))}</p>"
            + "".join(sections) + "</body></html>\n")


def reproduction(folder, summary: dict) -> Path:
    """``report.html`` in ``folder`` for a ``reproduce`` run whose summary.json is
    ``summary``."""
    folder = Path(folder)
    meta = summary["meta"]
    sections = []
    for name, title in (("exp1", "Experiment 1: two robots, two targets"),
                        ("exp2", "Experiment 2")):
        if name not in summary:
            continue
        sub = folder / name
        seeds = meta["seeds"][name]
        parts = [f"<h2>{text(title)}</h2>",
                 f"<p>{seeds} paired runs per arm (run k of every arm has the same seed); "
                 "mean ± standard deviation over runs.</p>",
                 arms_table(summary[name]),
                 figure(folder, sub / "ensemble.png",
                        "Team tracking error, sensing margin and sensors lost: mean ± 1 std "
                        "over runs")]
        if name == "exp1":
            parts += [figure(folder, sub / "trails.png", "Run 0 of each arm: paths over the "
                             "risk field at the last step"),
                      video(folder, sub / "side_by_side.mp4", "Run 0 of each arm, side by "
                            "side, replayed from the logs"),
                      figure(folder, sub / "comparison.png", "Run 0: team tracking error "
                             "and sensing margin"),
                      figure(folder, sub / "trace_P.png", "Run 0: each target's tracking "
                             "error"),
                      figure(folder, sub / "distance.png", "Run 0: each robot's distance to "
                             "its nearest target")]
        sections.append("".join(parts))
    if "obstacles" in summary:
        sub = folder / "obstacles"
        sections.append("".join([
            "<h2>Obstacles: cluttered-exp1 (docs/model.md §13)</h2>",
            f"<p>{meta['seeds']['obstacles']} paired runs per arm; hard line of sight in the "
            "simulator; the arms: the program blind to the obstacles, soft visibility "
            "without the per-robot bound of §12, and the §13 program (soft visibility with "
            "that bound). Mean ± standard deviation over runs.</p>",
            arms_table(summary["obstacles"], extra=OBSTACLE_COLUMNS),
            figure(folder, sub / "unseen.png", "Targets seen by no robot: the share of runs "
                   "per step, and the steps so far (mean ± 1 std over runs)"),
            figure(folder, sub / "ensemble.png", "Team tracking error, sensing margin and "
                   "sensors lost: mean ± 1 std over runs"),
            figure(folder, sub / "trails.png", "Run 0 of each arm: paths among the "
                   "obstacles over the risk field at the last step"),
            video(folder, sub / "side_by_side.mp4", "Run 0 of each arm, side by side, "
                  "replayed from the logs: walls, sight lines, targets unseen")]))
    if "tradeoff" in summary:
        rows = []
        for mode, curve in summary["tradeoff"].items():
            for k, delta in enumerate(curve["delta"]):
                rows.append((mode.replace("_", " "), f"{delta:g}",
                             _stat(curve["tracking_quality"][k],
                                   curve["tracking_quality_std"][k]),
                             _stat(curve["safety"][k], curve["safety_std"][k]),
                             _number(curve["failures"][k])))
        sections.append(
            "<h2>Trade-off: fixed sensing margin Δ</h2>"
            f"<p>{meta['seeds']['tradeoff']} runs per Δ; mean ± std over runs.</p>"
            + table(("failures", "Δ", "Tr(P)⁻¹ [m⁻²]", "Tr(O_Π)", "sensors lost"), rows)
            + figure(folder, folder / "tradeoff" / "tradeoff.png",
                     "Tracking quality and safety against the fixed Δ"))
    return _write(folder, page("mjtrack reproduce: " + ", ".join(meta["experiments"]), meta,
                               sections))


def comparison(folder, result: dict, files: dict[str, tuple[Path, Path | None]]) -> Path:
    """``report.html`` in ``folder`` for a ``compare`` run whose compare.json is ``result``;
    ``files`` maps a scenario to its figure of bands and its side-by-side video (None when
    none was asked for)."""
    folder = Path(folder)
    meta = result["meta"]
    arms = ", ".join(meta["arms"])
    sections = []
    for name, scenario in meta["scenarios"].items():
        if name not in result:
            continue
        parts = [f"<h2>{text(name)}</h2>",
                 f"<p>{meta['seeds']} paired seeds per arm, {scenario['steps']} steps each; "
                 "mean ± standard deviation over runs.</p>",
                 arms_table(result[name], extra=(("median solve [ms]", lambda arm: _number(
                     arm["median_solve_ms"])),)),
                 figure(folder, files[name][0],
                        "Team tracking error, sensing margin and sensors lost: mean ± 1 std "
                        "over runs")]
        if files[name][1] is not None:
            parts.append(video(folder, files[name][1], "Run 0 of the first two arms, side "
                               "by side"))
        sections.append("".join(parts))
    return _write(folder, page(f"mjtrack compare: {arms}", meta, sections))


def _stat(mean, std) -> str:
    return format_stat({"mean": mean, "std": std})


def _number(value) -> str:
    return "n/a" if value is None else f"{value:.3g}"


def _write(folder: Path, document: str) -> Path:
    path = folder / "report.html"
    outputs.write_text(path, document)
    return path
