"""``granscalp report DIR``: one self-contained HTML file for a finished campaign, to hand on.

The answer first (a grading campaign's comparison sentences, else (q/p)* of every point with its interval), then
the tables with their intervals, the figures (the ones ``plot`` and ``compare`` write, embedded as PNG), and what
made them: granscalp's and YADE's versions and build, the engine scripts' hash, the machine, the core-hours used
and the resolved config.  Nothing is fetched: the file opens anywhere, offline.
"""

from __future__ import annotations

import base64
import datetime
import html
import platform
from pathlib import Path

import pandas as pd

from . import __version__, campaign, points, store, summary
from .errors import CampaignError
from .state import RESULT_FILE, write_atomic

REPORT_FILE = "report.html"
#: The points table's columns, in the report's order (those present).
POINT_COLUMNS = (
    "variant",
    "s",
    "a",
    "b",
    "curve",
    "boundary",
    "sample.n_particles",
    "n_replicates",
    "qp_star",
    "qp_star_ci95",
    "qp_peak",
    "qp_peak_ci95",
    *points.STATE_QUANTITIES,
    "cpu_time_s",
)
RUN_COLUMNS = (
    "run_id",
    "status",
    "seed",
    "n_particles",
    "qp_star",
    "qp_star_ci95",
    "qp_peak",
    "qp_drifting",
    "solid_fraction",
    "z",
    "wall_time_s",
)
COMPARE_COLUMNS = (
    "curve",
    "variant",
    "n_seeds_prototype",
    "n_seeds_variant",
    "qp_star_prototype",
    "qp_star_variant",
    "qp_star_difference",
    "qp_star_difference_ci95",
    "significant",
)
STYLE = """body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;font-size:85%;margin:1em 0}td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}
th{background:#eee}li{margin:.3em 0}img{max-width:min(100%,44em);border:1px solid #ddd;margin:.5em 0}
pre{background:#f6f6f6;padding:.5em;font-size:80%;overflow-x:auto}.answer li{font-size:110%}
.wide{overflow-x:auto}"""


def point_sentence(row: pd.Series, swept: list[str]) -> str:
    """A point's (q/p)* as one sentence (its 95 % interval includes the seed scatter where there are seeds), with
    the values that set it apart (s and b of a beta curve, the curve's name, and the other ``swept`` columns)."""
    where = [f"{k} = {row[k]:g}" for k in ("s", "b") if row.get("curve") == "beta" and k in row]
    if row.get("curve") not in ("beta", None):
        where.insert(0, f"curve {row['curve']}")
    where += [f"{HEADINGS.get(k, k)} = {row[k]}" for k in swept if pd.notna(row[k])]
    seeds = int(row["n_replicates"])
    over = f"{seeds} seeds" if bool(row["seed_scatter"]) else "1 seed, its own time-averaging error"
    at = ", ".join(where) or "the point"
    return f"(q/p)* = {row['qp_star']:.3f} +- {row['qp_star_ci95']:.3f} (95 %, {over}) at {at}."


#: Column headings as a reader says them (a column's code name elsewhere).
HEADINGS = {
    "qp_star": "(q/p)*",
    "qp_peak": "peak q/p",
    "solid_fraction": "phi",
    "n_replicates": "seeds",
    "sample.n_particles": "disks",
    "n_particles": "disks",
    "cpu_time_s": "CPU s",
    "wall_time_s": "wall s",
    "qp_drifting": "drifting",
    "n_seeds_prototype": "seeds, prototype",
    "n_seeds_variant": "seeds, variant",
    "qp_star_prototype": "(q/p)* prototype",
    "qp_star_variant": "(q/p)* variant",
    "qp_star_difference": "difference",
    "qp_star_difference_ci95": "+- 95 %",
}


#: A cell with no value (e.g. the peak's interval of a one-seed point, which has no seed scatter to give one).
NOT_DEFINED = "\u2013"


def _heading(column: str) -> str:
    if column in HEADINGS:
        return HEADINGS[column]
    if column.endswith("_ci95"):
        return f"{HEADINGS.get(column[:-5], column[:-5])} +- 95 %"
    return column


def _table(frame: pd.DataFrame, columns) -> str:
    shown = frame[[c for c in columns if c in frame]].rename(columns=_heading)
    text = shown.to_html(index=False, escape=True, float_format=lambda v: f"{v:.4g}", na_rep=NOT_DEFINED)
    return f'<div class="wide">{text}</div>'


def _figure(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<figure><img alt="{html.escape(path.stem)}" src="data:image/png;base64,{data}"></figure>'


#: Figures drawn per run (a packing, its force chains): the report shows those of its first run only.
PER_RUN = ("fig2_packing_", "fig4_forces_")


def shown_figures(paths: list[Path]) -> list[Path]:
    """The PNG figures the report embeds: every campaign figure, and the per-run pictures of the first run."""
    pngs = [p for p in paths if p.suffix == ".png"]
    runs = [p.stem[len(prefix) :] for p in pngs for prefix in PER_RUN if p.stem.startswith(prefix)]
    kept = {prefix + runs[0] for prefix in PER_RUN} if runs else set()
    return [p for p in pngs if not p.stem.startswith(PER_RUN) or p.stem in kept]


def _provenance(out: Path, table: pd.DataFrame) -> list[tuple[str, str]]:
    """What made the results: versions, build, the engine scripts' hashes, hosts and core-hours."""
    attrs = [store.read_attrs(p) for p in sorted(out.glob(f"*/{RESULT_FILE}"))]
    distinct = lambda key: ", ".join(sorted({str(a.get(key)) for a in attrs})) or "none"  # noqa: E731
    core_h = float(table["cpu_time_s"].sum()) / 3600.0 if "cpu_time_s" in table else float("nan")
    return [
        ("granscalp (runs / this report)", f"{distinct('granscalp_version')} / {__version__}"),
        ("YADE", f"{distinct('yade_version')} ({distinct('yade_precision')}, build {distinct('yade_build')})"),
        ("engine scripts (SHA-256)", distinct("engine_script_sha256")),
        ("machine of the runs", distinct("host")),
        ("machine of this report", f"{platform.node()} ({platform.platform()}, {platform.machine()})"),
        ("completed runs", str(len(attrs))),
        ("core-hours used (the points' CPU time)", f"{core_h:.3g}"),
        ("written", datetime.datetime.now().astimezone().isoformat(timespec="seconds")),
    ]


def _resolved_config(doc: dict) -> str:
    """``campaign.yaml`` without its runs' list, and the first run's resolved parameters (the others differ in the
    swept keys; its sampled diameters and engine list left out: they are in the run's folder)."""
    import yaml

    head = {k: v for k, v in doc.items() if k != "runs"}
    first = doc["runs"][0]
    params = {k: v for k, v in first["params"].items() if k not in ("diameters", "scene")}
    if isinstance(params.get("sample", {}).get("grading"), dict):
        params["sample"] = {**params["sample"], "grading": params["sample"]["grading"]["name"]}
    text = yaml.safe_dump(head, sort_keys=False)
    return text + f"# the first run, {first['run_id']}:\n" + yaml.safe_dump(params, sort_keys=False)


def build(out: Path) -> str:
    """The report of the campaign in ``out`` (its figures written first where they are missing)."""
    from . import plots

    out = Path(out)
    table = points.build(out)
    if table.empty:
        raise CampaignError(f"report: expected completed runs in {out}, got none")
    found = plots.comparison(out)  # None: not a grading campaign (no prototype and variants)
    compared = found[0] if found is not None else None
    figures = plots.plot_campaign(out, pictured=1, compared=found)  # one run's packing and forces
    runs = summary.build(out)
    doc = campaign.read_resolved(out)
    name = doc["campaign"]["name"]
    parts = [
        f"<h1>{html.escape(name)}: granscalp report</h1>",
        f"<p>Campaign folder <code>{html.escape(str(out))}</code>: {len(table)} points, {len(runs)} runs.</p>",
        "<h2>Answer</h2>",
        '<ul class="answer">',
    ]
    columns = list(table.columns)
    swept = columns[columns.index("boundary") + 1 : columns.index("n_replicates")]  # points.build's label columns
    if compared is not None:
        sentences = list(compared["sentence"])
    else:
        sentences = [point_sentence(r, swept) for _, r in table.iterrows()]
    parts += [f"<li>{html.escape(s)}</li>" for s in sentences]
    parts.append("</ul>")
    if note := summary.drift_note(runs):
        parts.append(f"<p>{html.escape(note)}</p>")
    if compared is not None:
        parts += ["<h2>Each variant against its prototype</h2>", _table(compared, COMPARE_COLUMNS)]
        labels = dict(zip(compared["variant_point"], compared["variant"]))
        labels.update(dict.fromkeys(compared["prototype_point"], "prototype"))
        table = table.assign(variant=table["point"].map(labels)).drop(columns=["s", "a", "b"], errors="ignore")
    parts += [
        "<h2>Points</h2><p>Mean over a point's seeds; +- 95 %: the 95 % interval of that mean (seed scatter "
        "included).  A point of one seed has no seed scatter: its (q/p)* interval is the run's own time-averaging "
        f"error, and its other intervals are shown as {NOT_DEFINED}.</p>",
        _table(table, POINT_COLUMNS),
        "<h2>Runs</h2>",
        _table(runs, RUN_COLUMNS),
    ]
    parts.append("<h2>Figures</h2>")
    parts += [_figure(p) for p in shown_figures(figures)]
    rows = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in _provenance(out, table))
    parts += [
        "<h2>What made these results</h2>",
        f"<table>{rows}</table>",
        "<h3>The resolved config</h3>",
        f"<pre>{html.escape(_resolved_config(doc))}</pre>",
    ]
    body = "\n".join(parts)
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(name)}: granscalp '
        f"report</title><style>{STYLE}</style></head><body>\n{body}\n</body></html>\n"
    )


def write(out: Path) -> Path:
    """Write ``out/report.html`` (to a temporary name, then renamed)."""
    path = Path(out) / REPORT_FILE
    write_atomic(path, build(out))
    return path
