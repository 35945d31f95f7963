"""The command line: the only module that prints and exits."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import click
import numpy as np
import pandas as pd

from . import __version__, campaign, config, engine, psd, store, summary, sweep
from .errors import GranscalpError

FORMATS = click.Choice(["table", "csv", "json"])


def _emit(frame: pd.DataFrame, fmt: str) -> None:
    if fmt == "csv":
        click.echo(frame.to_csv(index=False), nl=False)
    elif fmt == "json":
        click.echo(frame.to_json(orient="records", indent=1))
    else:
        with pd.option_context("display.max_rows", None, "display.max_columns", None, "display.width", 200):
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


@click.group()
@click.version_option(__version__, prog_name="granscalp")
@click.option("--debug", is_flag=True, help="Show full tracebacks.")
def main(debug: bool) -> None:
    """granscalp: PSD sweeps of 2D biaxial DEM tests with YADE."""


@main.command("sweep")
@click.argument("config_path", metavar="CONFIG", type=click.Path(dir_okay=False))
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="Override a config key (YAML value).")
@click.option("--out", type=click.Path(file_okay=False), help="Output folder (default: campaign.out).")
@click.option("--jobs", type=click.IntRange(min=1), help="Runs at a time (default: execution.jobs).")
@click.option("--dry-run", is_flag=True, help="Validate and list the runs; run nothing, write nothing.")
@handle_errors
def sweep_cmd(config_path: str, overrides: tuple[str, ...], out: str | None, jobs: int | None, dry_run: bool) -> None:
    """Expand CONFIG's sweep and run every run not yet complete."""
    from . import launcher, progress

    cfg = config.load(config_path, overrides)
    runs = sweep.expand(cfg)
    folder = campaign.out_dir(cfg, out)
    if dry_run:
        rows = [
            {
                "run_id": r.run_id,
                **r.swept,
                "seed": r.params["sample"]["seed"],
                "complete": campaign.is_complete(folder / r.run_id),
            }
            for r in runs
        ]
        click.echo(f"{len(runs)} runs in {folder} (dry run: nothing written)")
        _emit(pd.DataFrame(rows), "table")
        return
    build = engine.find_build(cfg.engine.build)
    campaign.write_resolved(folder, cfg, runs, build)
    todo = [r for r in runs if not campaign.is_complete(folder / r.run_id)]
    reporter = progress.make_reporter()
    reporter.started(len(todo), len(runs) - len(todo))
    try:
        launcher.run_local(
            todo,
            folder,
            build,
            jobs or cfg.execution.jobs,
            reporter,
            timeout_s=cfg.execution.timeout_s,
            threads=cfg.engine.threads,
        )
    finally:
        reporter.close()
    table = summary.build(folder)
    path = summary.write(folder, table)
    _emit(table[["run_id", "s", "b", "status", "qp_peak", "qp_star", "qp_star_sem", "wall_time_s"]], "table")
    click.echo(f"summary: {path}")
    failed = int((table["status"] != "completed").sum())
    if failed:
        click.echo(f"error: {failed} of {len(table)} runs did not complete; see 'granscalp status {folder}'", err=True)
        sys.exit(1)


@main.command("status")
@click.argument("folder", type=click.Path(exists=True, file_okay=False))
@click.option("--format", "fmt", type=FORMATS, default="table")
@handle_errors
def status_cmd(folder: str, fmt: str) -> None:
    """State of every run of the campaign in FOLDER."""
    doc = campaign.read_resolved(Path(folder))
    rows = []
    for run in doc["runs"]:
        run_dir = Path(folder) / run["run_id"]
        st = campaign.read_status(run_dir)
        prog = engine.read_progress(run_dir) if st.get("status") == "running" else {}
        state = st.get("status", "pending")
        if state == "completed" and not campaign.is_complete(run_dir):
            state = "incomplete"  # flagged done, but its HDF5 product is missing or unreadable
        rows.append(
            {
                "run_id": run["run_id"],
                "status": state,
                "stage": prog.get("stage", ""),
                "axial_strain": prog.get("axial_strain", np.nan),
                "exit_code": st.get("exit_code"),
                "reason": st.get("reason", ""),
                "wall_time_s": st.get("wall_time_s", np.nan),
            }
        )
    frame = pd.DataFrame(rows)
    _emit(frame, fmt)
    if fmt == "table":
        for run, row in zip(doc["runs"], rows):
            if row["status"] == "failed":
                st = campaign.read_status(Path(folder) / run["run_id"])
                click.echo(f"\n{run['run_id']}: {st.get('reason')}; log {st.get('log')}; last lines:")
                click.echo(st.get("log_tail", ""))


@main.command("summary")
@click.argument("folder", type=click.Path(exists=True, file_okay=False))
@click.option("--format", "fmt", type=FORMATS, default="table")
@handle_errors
def summary_cmd(folder: str, fmt: str) -> None:
    """Steady-state results of every run in FOLDER (also written to FOLDER/summary.csv)."""
    table = summary.build(Path(folder))
    summary.write(Path(folder), table)
    _emit(table, fmt)


@main.command("contacts")
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False))
@click.option("--strain", type=float, default=None, help="Axial strain of the snapshot (nearest); default last.")
@click.option("--format", "fmt", type=FORMATS, default="table")
@handle_errors
def contacts_cmd(run_dir: str, strain: float | None, fmt: str) -> None:
    """The contact list of a run's snapshot nearest to --strain."""
    path = Path(run_dir) / campaign.RESULT_FILE
    if not path.is_file():
        raise GranscalpError(f"contacts: expected {path} (a completed run), got no such file")
    snaps = store.snapshot_strains(path)
    if strain is None:
        key, found, stage = snaps[-1]
    else:
        key, found, stage = min(snaps, key=lambda k: abs(k[1] - strain))
    click.echo(f"# snapshot {key}: {stage}, axial strain {found:.4f}", err=True)
    _emit(store.read_snapshot_h5(path, key)["contacts"], fmt)


@main.command("psd")
@click.option("--s", "size_span", type=float, required=True, help="Size span s in [0, 1).")
@click.option("--a", "shape_a", type=float, default=1.0, show_default=True)
@click.option("--b", "shape_b", type=float, default=1.0, show_default=True)
@click.option("--n", "n_particles", type=int, default=1000, show_default=True)
@click.option("--classes", "n_classes", type=int, default=20, show_default=True)
@click.option("--d-max", type=float, default=0.15, show_default=True, help="Largest diameter (m).")
@click.option("--seed", type=int, default=1, show_default=True)
@click.option("--curve", is_flag=True, help="Print theoretical and sampled h(d) instead of the diameters.")
@click.option("--format", "fmt", type=FORMATS, default="table")
@handle_errors
def psd_cmd(size_span, shape_a, shape_b, n_particles, n_classes, d_max, seed, curve, fmt) -> None:
    """Sample a PSD (eqs. 1-3) and print the diameters (m), or the grading curves."""
    raw = {
        "sample": {
            "size_span": size_span,
            "shape_a": shape_a,
            "shape_b": shape_b,
            "n_particles": n_particles,
            "n_classes": n_classes,
            "d_max": d_max,
            "seed": seed,
        },
        "sweep": {"grid": {"s": [size_span]}},
    }
    sample = config.from_dict(raw).sample
    grading = psd.GradingCurve(sample.size_span, sample.shape_a, sample.shape_b, sample.d_max)
    d = psd.sample_diameters(grading, sample.n_particles, sample.n_classes, sample.seed)
    if curve:
        ds, hs = psd.sampled_curve(d)
        frame = pd.DataFrame({"d": ds, "h_sampled": hs, "h_theory": grading.h(ds)})
    else:
        frame = pd.DataFrame({"d": d})
    click.echo(
        f"# d_min {grading.d_min:.5g} m, d_max {grading.d_max:.5g} m, "
        f"fit max|h_sampled - h| = {psd.fit_error(grading, d):.4f}",
        err=True,
    )
    _emit(frame, fmt)


@main.command("plot")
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
