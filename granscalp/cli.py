"""The command line: the only module that prints and exits.

Every error a user can act on is one line on stderr, ``error: ...``, with exit
code 2 (bad input, refused) or 1 (runs that did not complete); ``--debug``
shows the traceback instead.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import signal
import sys
from pathlib import Path

import click
import pandas as pd

from . import (
    __version__,
    campaign,
    compaction_model,
    compare,
    config,
    engine,
    execute,
    grading,
    plan,
    points,
    psd,
    scatter,
    state,
    status,
    store,
    summary,
    sweep,
)
from .errors import ConfigError, GranscalpError
from .state import RunState
from .yade_scripts.contract import RESUMABLE

FORMATS = click.Choice(["table", "csv", "json"])
#: The psd command's defaults: the config's own (``sample``).
SAMPLE = config.defaults(config.Sample)


class OneLineErrors(click.Group):
    """A click group whose usage errors are one line (``error: ...``), exit code 2."""

    def main(self, *args, **kwargs):
        kwargs["standalone_mode"] = False
        try:
            return super().main(*args, **kwargs)
        except click.exceptions.Exit as exc:
            sys.exit(exc.exit_code)
        except click.Abort:
            click.echo("error: aborted", err=True)
            sys.exit(130)
        except click.ClickException as exc:
            click.echo(f"error: {exc.format_message()}", err=True)
            sys.exit(2)


def _emit(frame: pd.DataFrame, fmt: str) -> None:
    if fmt == "csv":
        click.echo(frame.to_csv(index=False), nl=False)
    elif fmt == "json":
        click.echo(frame.to_json(orient="records", indent=1))
    else:
        with pd.option_context("display.max_rows", None, "display.max_columns", None, "display.width", 250):
            click.echo(frame.to_string(index=False, float_format=lambda v: f"{v:.4g}"))


def handle_errors(func):
    """Turn granscalp's errors into one line on stderr and exit code 2 (tracebacks with --debug)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        ctx = click.get_current_context()
        try:
            return func(*args, **kwargs)
        except GranscalpError as exc:
            if ctx.find_root().params.get("debug"):
                raise
            click.echo(f"error: {exc}", err=True)
            sys.exit(2)

    return wrapper


@click.group(cls=OneLineErrors)
@click.version_option(__version__, prog_name="granscalp")
@click.option("--debug", is_flag=True, help="Show full tracebacks.")
def main(debug: bool) -> None:
    """granscalp: PSD sweeps of 2D biaxial DEM tests with YADE."""


@main.command("sweep", short_help="Run (or resume) every run of a campaign.")
@click.argument("config_path", metavar="CONFIG", type=click.Path(dir_okay=False))
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="Override a config key (YAML value).")
@click.option("--out", type=click.Path(file_okay=False), help="Output folder (default: campaign.out).")
@click.option("--jobs", type=click.IntRange(min=1), help="Runs at a time (default: execution.jobs).")
@click.option("--backend", type=click.Choice(list(execute.BACKENDS)), help="Default: execution.backend.")
@click.option("--retry-failed", is_flag=True, help="Start failed runs again (up to execution.max_attempts).")
@click.option("--yes", is_flag=True, help="Confirm a sweep larger than execution.confirm_above runs.")
@click.option("--dry-run", is_flag=True, help="Validate, list the runs (and the Slurm script); write nothing.")
@handle_errors
def sweep_cmd(config_path, overrides, out, jobs, backend, retry_failed, yes, dry_run) -> None:
    """Expand CONFIG's sweep and run every run not yet complete (re-running resumes)."""
    cfg = config.load(config_path, overrides)
    folder = campaign.out_dir(cfg, out)
    runner = execute.make_backend(backend or cfg.execution.backend, cfg, jobs)
    if dry_run:
        _print_dry_run(cfg, execute.preview(cfg, folder, runner, retry_failed))
        return
    code = _execute(cfg, folder, runner, retry_failed=retry_failed, confirmed=yes)
    if code:
        sys.exit(code)


def _execute(cfg: config.Config, folder: Path, backend: execute.Backend, **options) -> int:
    """Run the campaign (``execute.execute``), showing its rounds and its outcome; the exit code (0 or 1).

    An interrupt of the local backend exits with code 130 (the campaign resumes on the next call).
    """

    def show_round(current: plan.Plan) -> None:
        if current.added_seeds:
            click.echo(f"{_targets(cfg)}: {current.added_seeds} more seeds for the points above them", err=True)
        for run_id, reason in current.refused.items():
            click.echo(f"refused {run_id}: {reason}", err=True)
        for line in current.note_lines():
            click.echo(line, err=True)

    try:
        outcome = execute.execute(cfg, folder, backend, on_round=show_round, **options)
    except execute.Interrupted as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(130)
    if outcome.message:
        click.echo(outcome.message)
    if outcome.table is None:
        return 0
    _emit(outcome.table[["run_id", "s", "b", "status", "qp_peak", "qp_star", "qp_star_sem", "wall_time_s"]], "table")
    click.echo(f"summary: {outcome.summary_path}")
    note = summary.drift_note(outcome.table)
    if note:
        click.echo(note)
    bad = outcome.incomplete
    if len(bad):
        hint = " (failed runs restart only with --retry-failed)" if (bad["status"] == RunState.FAILED).any() else ""
        click.echo(
            f"error: {len(bad)} of {len(outcome.table)} runs did not complete{hint}; see 'granscalp status {folder}'",
            err=True,
        )
    return outcome.exit_code


def _targets(cfg: config.Config) -> str:
    """The intervals a sweep's rounds add seeds for, as its output names them."""
    named = [("sweep.target_ci", cfg.sweep.target_ci), ("sweep.target_difference_ci", cfg.sweep.target_difference_ci)]
    return ", ".join(f"{key} {value:g}" for key, value in named if value is not None)


def _print_dry_run(cfg: config.Config, preview: execute.Preview) -> None:
    """The plan as a table, the refusals, the scenes and what the backend would do (a Slurm job script)."""
    folder = preview.folder
    if preview.plan is None:
        click.echo(
            f"{preview.n_runs} runs in {folder} (more than execution.confirm_above = {cfg.execution.confirm_above}: "
            f"the first {len(preview.first)} shown, states not read; dry run: nothing written)"
        )
        rows = [{"run_id": r.run_id, **r.swept, "seed": r.params["sample"]["seed"]} for r in preview.first]
        _emit(pd.DataFrame(rows), "table")
        return
    current, calibration = preview.plan, preview.calibration
    click.echo(f"{len(current.runs)} runs in {folder}, {len(current.todo)} to run (dry run: nothing written)")
    model, packings = preview.compaction_model, compaction_model.packings(preview.packings_to_make)
    click.echo(
        f"estimate: {preview.core_hours:.3g} core-hours for the runs to run: {preview.shear_core_hours:.3g} of "
        f"shear, {preview.compaction_core_hours:.3g} of compaction ({packings} to make; "
        f"their steps from a fit to {model['rows']} measured compactions, "
        f"+-{100 * math.expm1(model['residual_sd_log']):.0f} % a packing), at the rates of {calibration['source']} "
        f"({calibration.get('machine', '?')}, {calibration.get('measured', '?')})"
    )
    if preview.compaction_beyond:
        click.echo(f"compaction: priced beyond the measured compactions for {'; '.join(preview.compaction_beyond)}")
    click.echo(f"machine: {preview.machine['text']}")
    if preview.memory:
        click.echo(f"memory: {execute.memory_phrase(preview.memory)}, from granscalp/memory.json")
    if cfg.sweep.target_ci is not None or cfg.sweep.target_difference_ci is not None:
        click.echo(
            f"{_targets(cfg)}: points above them after these runs get more seeds "
            f"(up to sweep.max_replicates = {cfg.sweep.max_replicates} each)"
        )
    _emit(pd.DataFrame(preview.rows), "table")
    if preview.prediction:
        _print_prediction(cfg, preview.prediction)
    for run_id, reason in current.refused.items():
        click.echo(f"refused {run_id}: {reason}")
    for line in current.note_lines():
        click.echo(line)
    click.echo("\n" + "\n".join(_scene_lines(current.runs)))
    for text in preview.backend_text:
        click.echo(text)


def _print_prediction(cfg: config.Config, prediction: list[dict]) -> None:
    """The seeds and core-hours the targets are predicted to need, from the scatter fitted against size."""
    click.echo(
        f"prediction for {_targets(cfg)}: the seed sd of (q/p)* at each point's size, {scatter.describe()}; "
        "the rounds use the scatter the runs measure"
    )
    frame = pd.DataFrame(prediction)
    _emit(frame, "table")
    known = frame["shear_core_h_predicted"].dropna()
    click.echo(
        f"predicted: {int(frame['seeds_predicted'].fillna(0).sum())} runs, {known.sum():.3g} core-hours of shear"
        + ("" if len(known) == len(frame) else f"; no fit for the drive of {len(frame) - len(known)} points")
    )


def _scene_lines(runs: list[sweep.RunSpec]) -> list[str]:
    """Effects and engine list of each distinct scene among ``runs``."""
    from . import scene

    lines, seen = [], {}
    for run in runs:
        if reason := grading.problem(run.params["sample"]):
            lines.append(f"no scene for {run.run_id}: {reason}")
            continue
        diameters = campaign.diameters_for(run.params)
        described = scene.assemble(run.params, float(diameters.mean()) / 2.0)
        text = "\n".join(scene.describe(described))
        if text in seen:
            seen[text].append(run.run_id)
            continue
        seen[text] = [run.run_id]
        lines.append(
            f"scene of {run.run_id}: effects: {', '.join(described['effects']) or 'none'}; "
            f"exports: {', '.join(described['exports'])}; "
            f"packing {scene.preparation_key(run.params, engine.script_hash())}"
        )
        lines += [f"  {line}" for line in scene.describe(described)]
    return lines


@main.command("scene", short_help="Show each run's effects and YADE engines.")
@click.argument("config_path", metavar="CONFIG", type=click.Path(dir_okay=False))
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="Override a config key (YAML value).")
@handle_errors
def scene_cmd(config_path: str, overrides: tuple[str, ...]) -> None:
    """The effects and the YADE engine list each run of CONFIG would use (nothing is run)."""
    cfg = config.load(config_path, overrides)
    click.echo("\n".join(_scene_lines(sweep.expand(cfg))))


@main.command("status", short_help="Show the state of every run.")
@click.argument("folder", type=click.Path(exists=True, file_okay=False))
@click.option("--format", "fmt", type=FORMATS, default="table")
@handle_errors
def status_cmd(folder: str, fmt: str) -> None:
    """State of every run of the campaign in FOLDER (merged with Slurm's, for submitted runs)."""
    rows, details = status.rows(Path(folder))
    _emit(pd.DataFrame(rows), fmt)
    if fmt == "table":
        counts = pd.Series([r["status"] for r in rows]).value_counts().to_dict()
        click.echo("\n" + ", ".join(f"{v} {k}" for k, v in counts.items()))
        for run_id, st in details.items():
            click.echo(f"\n{run_id}: {st.get('status')}: {st.get('reason')} (exit code {st.get('exit_code')})")
            click.echo("  " + "; ".join(f"{name}: {path}" for name, path in st["logs"].items()))
            for line in (st.get("log_tail") or "").splitlines():
                click.echo(f"  | {line}")


@main.command("summary", short_help="Tabulate steady-state results by run or point.")
@click.argument("folder", type=click.Path(exists=True, file_okay=False))
@click.option("--format", "fmt", type=FORMATS, default="table")
@click.option(
    "--by",
    type=click.Choice(["run", "point"]),
    default="run",
    help="One row per run, or per point (runs differing only in seed: means, seed scatter, 95 % intervals).",
)
@handle_errors
def summary_cmd(folder: str, fmt: str, by: str) -> None:
    """Steady-state results in FOLDER, by run or by point (written to FOLDER/summary.csv and points.csv)."""
    _write_summary(Path(folder), fmt, by)


def _write_summary(folder: Path, fmt: str, by: str = "run") -> tuple[pd.DataFrame, Path]:
    table = summary.build(folder)
    path = summary.write(folder, table)
    point_table = points.build(folder)
    points.write(folder, point_table)
    _emit(point_table if by == "point" else table, fmt)
    return table, path


@main.command("collect", short_help="Build summary.csv after a Slurm submission.")
@click.argument("folder", type=click.Path(exists=True, file_okay=False))
@click.option("--format", "fmt", type=FORMATS, default="table")
@handle_errors
def collect_cmd(folder: str, fmt: str) -> None:
    """Build FOLDER/summary.csv from the runs' results (after a Slurm submission)."""
    table, path = _write_summary(Path(folder), fmt)
    current = table[table["status"] != RunState.STALE]
    done = int((current["status"] == RunState.COMPLETED).sum())
    click.echo(f"collect: {done} of {len(current)} runs completed; summary: {path}", err=True)
    if done < len(current):
        sys.exit(1)


@main.command("run-one", hidden=True)
@click.argument("folder", type=click.Path(exists=True, file_okay=False))
@click.argument("run_id")
@handle_errors
def run_one_cmd(folder: str, run_id: str) -> None:
    """Run one run of a resolved campaign in this process (what a Slurm task does)."""
    from . import launcher

    doc = campaign.read_resolved(Path(folder))
    spec = campaign.spec_of(doc, run_id)
    signal.signal(signal.SIGTERM, execute.raise_interrupt)
    stop_at = os.environ.get("GRANSCALP_STOP_AT")  # written by the job script: its own deadline
    final = launcher.run_one(
        spec,
        Path(folder),
        doc["execution"]["timeout_s"],
        stop_at=float(stop_at) if stop_at and stop_at.isdigit() else None,
    )
    click.echo(f"{run_id}: {final['status']} {final.get('reason', '')}")
    if final.get("exit_code") == RESUMABLE:
        sys.exit(RESUMABLE)  # unfinished, checkpointed: the job script requeues the task
    if final["status"] != RunState.COMPLETED:
        sys.exit(1)


@main.command("contacts", short_help="Print a snapshot's contact list.")
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False))
@click.option("--strain", type=float, default=None, help="Axial strain of the snapshot (nearest); default last.")
@click.option("--format", "fmt", type=FORMATS, default="table")
@handle_errors
def contacts_cmd(run_dir: str, strain: float | None, fmt: str) -> None:
    """The contact list of a run's snapshot nearest to --strain."""
    path = Path(run_dir) / state.RESULT_FILE
    if not state.product_ok(Path(run_dir)):
        raise GranscalpError(f"contacts: expected a completed run's {path}, got none (see 'granscalp status')")
    snaps = store.snapshot_strains(path)
    key, found, stage = snaps[-1] if strain is None else min(snaps, key=lambda k: abs(k[1] - strain))
    click.echo(f"# snapshot {key}: {stage}, axial strain {found:.4f}", err=True)
    _emit(store.read_snapshot_h5(path, key)["contacts"], fmt)


@main.command("psd", short_help="Sample a size distribution (beta curve or sieve CSV).")
@click.option("--s", "size_span", type=float, default=None, help="Size span s in [0, 1) (the beta curve).")
@click.option("--a", "shape_a", type=float, default=SAMPLE["shape_a"], show_default=True)
@click.option("--b", "shape_b", type=float, default=SAMPLE["shape_b"], show_default=True)
@click.option("--grading", "grading_csv", type=click.Path(dir_okay=False), help="A sieve CSV instead of s, a, b.")
@click.option("--n", "n_particles", type=int, default=SAMPLE["n_particles"], show_default=True)
@click.option("--classes", "n_classes", type=int, default=SAMPLE["n_classes"], show_default=True)
@click.option("--d-max", type=float, default=SAMPLE["d_max"], show_default=True, help="Largest diameter (m).")
@click.option("--seed", type=int, default=SAMPLE["seed"], show_default=True)
@click.option("--curve", is_flag=True, help="Print theoretical and sampled h(d) instead of the diameters.")
@click.option("--format", "fmt", type=FORMATS, default="table")
@handle_errors
def psd_cmd(size_span, shape_a, shape_b, grading_csv, n_particles, n_classes, d_max, seed, curve, fmt) -> None:
    """Sample a size distribution (the beta curve of eqs. 1-3, or a sieve CSV) and print the diameters (m),
    or the grading curves."""
    if (size_span is None) == (grading_csv is None):
        raise ConfigError(
            "psd: expected exactly one of --s (the beta curve) or --grading CSV, got "
            + ("both" if grading_csv else "neither")
        )
    raw = {
        "sample": {
            "size_span": SAMPLE["size_span"] if size_span is None else size_span,
            "shape_a": shape_a,
            "shape_b": shape_b,
            "grading": str(Path(grading_csv).resolve()) if grading_csv else None,
            "n_particles": n_particles,
            "n_classes": n_classes,
            "d_max": d_max,
            "seed": seed,
        },
        "sweep": {"grid": {"sample.seed": [seed]}},
    }
    sample = dataclasses.asdict(config.from_dict(raw).sample)
    shape = grading.curve_for(sample)
    d = psd.sample_diameters(shape, grading.disk_count(sample, shape), sample["n_classes"], sample["seed"])
    if curve:
        ds, hs = psd.sampled_curve(d)
        frame = pd.DataFrame({"d": ds, "h_sampled": hs, "h_theory": shape.h(ds)})
    else:
        frame = pd.DataFrame({"d": d})
    click.echo(
        f"# d_min {shape.d_min:.5g} m, d_max {shape.d_max:.5g} m, "
        f"fit max|h_sampled - h| = {psd.fit_error(shape, d):.4f}",
        err=True,
    )
    _emit(frame, fmt)


@main.group("grading", short_help="Grading curves: place a sieve CSV on the paper's (s, a, b) map.")
def grading_group() -> None:
    """Grading curves (sieve CSVs: size, percent passing by mass)."""


@grading_group.command("fit", short_help="Fit the paper's (s, a, b, d_max) to a sieve CSV; D10 ... Cc.")
@click.argument("curve_csv", metavar="CURVE.csv", type=click.Path(dir_okay=False))
@click.option(
    "--top-size-mm",
    type=click.FloatRange(min=0.0, min_open=True),
    default=None,
    help="The size 100 % passes (mm), beyond the largest sieve, where that sieve passes less.",
)
@click.option("--format", "fmt", type=FORMATS, default="table")
@handle_errors
def grading_fit_cmd(curve_csv: str, top_size_mm: float | None, fmt: str) -> None:
    """Fit the paper's beta curve (s, a, b, d_max) to a sieve sheet by least squares on the cumulative curve,
    with its residual, and print the engineers' D10, D30, D50, D60 (mm, read semi-log between sieves), Cu, Cc and
    the grading in words."""
    measured = grading.read_curve(curve_csv, None if top_size_mm is None else top_size_mm * 1e-3)
    fit = grading.fit_beta(measured)
    sizes = grading.characteristic_sizes(measured)
    row = {
        "curve": measured.name,
        "d_min_mm": measured.d_min * 1e3,
        "d_max_mm": measured.d_max * 1e3,
        "fines_not_simulated_percent": 100.0 * measured.fines_fraction,
        "s": fit["s"],
        "a": fit["a"],
        "b": fit["b"],
        "fit_d_max_mm": fit["d_max"] * 1e3,
        "fit_d_min_mm": fit["d_min"] * 1e3,
        "residual_rms": fit["residual_rms"],
        "residual_max": fit["residual_max"],
        **{f"{k}_mm": v * 1e3 for k, v in sizes.items() if k.startswith("D")},
        "Cu": sizes["Cu"],
        "Cc": sizes["Cc"],
        "grading": grading.grading_words(measured, sizes),
    }
    if fmt == "table":
        for key, value in row.items():
            click.echo(f"{key:28s} {value:.6g}" if isinstance(value, float) else f"{key:28s} {value}")
    else:
        _emit(pd.DataFrame([row]), fmt)


@main.command("report", short_help="Write one self-contained HTML report of a finished campaign.")
@click.argument("folder", type=click.Path(exists=True, file_okay=False))
@handle_errors
def report_cmd(folder: str) -> None:
    """Write FOLDER/report.html: the answer, the tables with their intervals, the figures embedded, and what made
    them (versions, engine scripts' hash, machine, core-hours, resolved config); one file, opens offline."""
    from . import report

    click.echo(f"report: {report.write(Path(folder))}")


@main.command("compare", short_help="Each modified grading against its prototype: (q/p)* change.")
@click.argument("folder", type=click.Path(file_okay=False))
@click.option("--format", "fmt", type=FORMATS, default="table", help="table: the sentences; csv/json: the table.")
@handle_errors
def compare_cmd(folder: str, fmt: str) -> None:
    """Compare each variant of a finished campaign (scalped, scalped and replaced, scaled, in a device) with its
    prototype: (q/p)* with its 95 % interval, the difference with its interval, the anisotropies side by side,
    and one sentence each.  Writes compare/compare.csv, compare/compare.json and the figures."""
    from . import plots

    out = Path(folder)
    table, gradings = compare.build(out)
    paths = compare.write(out, table)
    for name, entries in gradings.items():
        paths += plots.compare_gradings(out / "compare", name, entries)
    paths += plots.compare_strength(out / "compare", table)
    if fmt == "table":
        for text in table["sentence"]:
            click.echo(text)
        click.echo(f"wrote {len(paths)} files in {out / 'compare'}", err=True)
    else:
        _emit(table, fmt)


@main.command("accuracy", short_help="Run an accuracy-cost study and price its tolerances.")
@click.argument("config_path", metavar="CONFIG", type=click.Path(dir_okay=False))
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="Override a config key (YAML value).")
@click.option("--out", type=click.Path(file_okay=False), help="Output folder (default: campaign.out).")
@click.option("--jobs", type=click.IntRange(min=1), help="Runs at a time (default: execution.jobs).")
@click.option("--reduce-only", is_flag=True, help="Reduce the runs already in the folder; start none.")
@handle_errors
def accuracy_cmd(config_path, overrides, out, jobs, reduce_only) -> None:
    """Run (or resume) CONFIG's accuracy study, then write its table, cost model, prices and Pareto figure."""
    from . import accuracy

    cfg = config.load(config_path, overrides)
    if cfg.accuracy.knobs is None:
        raise ConfigError(f"accuracy.knobs: expected a mapping of parameter -> values in {config_path}, got none")
    folder = campaign.out_dir(cfg, out)
    code = 0
    if not reduce_only:
        # Some runs that did not complete (code 1): the others are reduced, then the exit code says so.
        code = _execute(cfg, folder, execute.make_backend(execute.LocalBackend.name, cfg, jobs), confirmed=True)
    paths = accuracy.write(folder, cfg)
    table = pd.read_csv(paths["accuracy"])
    click.echo("\n# accuracy (per setting)")
    _emit(table[accuracy.grid_columns(cfg)[:1] + list(accuracy.SHOWN)], "table")
    click.echo("\n# cost model: CPU s of the shear stage per run")
    _emit(pd.read_csv(paths["cost_model"]), "table")
    click.echo("\n# price of a tolerance")
    _emit(pd.read_csv(paths["price"]), "table")
    click.echo("\n" + "\n".join(f"{name}: {path}" for name, path in paths.items()))
    sys.exit(code)


@main.command("calibrate", short_help="Measure this machine's cost per particle-step.")
@click.option("--n", "sizes", type=click.IntRange(min=50), multiple=True, help="Disks (repeat; default 1000, 4000).")
@click.option(
    "--s", "size_span", type=click.FloatRange(0.0, 1.0, max_open=True), default=SAMPLE["size_span"], show_default=True
)
@click.option("--out", type=click.Path(file_okay=False), default="runs/calibration", show_default=True)
@handle_errors
def calibrate_cmd(sizes, size_span, out) -> None:
    """Time short shears at a few sizes, and the machine probes (~20 s); the dry run's core-hour estimates then use
    this machine's rates."""
    from . import estimate

    points = estimate.calibrate(sorted(set(sizes or (1000, 4000))), size_span, Path(out))
    path = estimate.write_calibration(points)
    _emit(pd.DataFrame(points), "table")
    recorded = json.loads(path.read_text())
    probes = (f"{recorded[key]:.3g} at {estimate.probe_disks(key):,} disks" for key in estimate.PROBES)
    click.echo("probes (particle-steps per CPU second): " + ", ".join(probes))
    click.echo(f"calibration: {path}")


@main.command("plot", short_help="Write the campaign's figures.")
@click.argument("folder", type=click.Path(exists=True, file_okay=False))
@handle_errors
def plot_cmd(folder: str) -> None:
    """Write the campaign's figures (PNG and PDF) to FOLDER/figures."""
    from . import plots

    paths = plots.plot_campaign(Path(folder))
    if not paths:
        raise GranscalpError(f"plot: expected completed runs in {folder}, got none")
    click.echo(f"{len(paths)} files in {Path(folder) / 'figures'}")


if __name__ == "__main__":
    main()
