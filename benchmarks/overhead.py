"""``overhead`` and ``overhead_10k``: granscalp's shear against a bare YADE loop of the same engines on the
same packing, and what each of its periodic tasks costs."""

from __future__ import annotations

import pandas as pd

from .common import BASE, OUT, bare, run_config, run_sequentially, shear_row
from .scaling import scaling_config


def overhead(
    sizes=(2000,), strain: float = 0.01, title: str = "overhead", span: float = 0.5, on_scaling_packing: bool = False
) -> dict[str, pd.DataFrame]:
    """Steps/s of granscalp's shear against a bare YADE loop of the same engines on the same packing, and what
    each of granscalp's periodic tasks costs (each variant leaves one out), one run at a time, bare first and
    last.  Every variant runs in one folder, so all share the packing the first one makes (with
    ``on_scaling_packing``, the folder and packing of ``scaling`` at that N and s)."""
    rows = []
    for n in sizes:
        loading = {"axial_strain": strain, "export_interval": strain / 5, "steady_state_start": strain / 2}
        if on_scaling_packing:
            raw = {**scaling_config(n, span), "loading": loading}
            folder = OUT / "scaling" / f"n{n}_s{span}"
        else:
            raw = {
                **BASE,
                "sample": {**BASE["sample"], "n_particles": n, "seed": 1},
                "loading": loading,
                "compaction": {"max_steps": 5_000_000},
                "sweep": {"grid": {"s": [span]}},
            }
            folder = OUT / "overhead" / f"n{n}"
        (default,) = run_config(raw, folder).runs
        run_dir, steps = default.dir, int(shear_row(default)["shear_steps"])
        speed, foreign = bare(run_dir, steps)
        rows.append({"n_particles": n, "variant": "bare YADE", "shear_steps_per_s": speed, "foreign_cores": foreign})
        variants = (
            ("granscalp", {}),
            ("no dense series", {"engine": {"history_period": 10**9}}),
            ("no guards", {"guards": {"check_period": 10**9}}),
            ("2 exports, not 5", {"loading": {**raw["loading"], "export_interval": strain / 2}}),
            ("granscalp (again)", {}),
        )
        for label, change in variants:
            (row,) = run_sequentially({**raw, **change}, folder)
            rows.append(
                {
                    "n_particles": n,
                    "variant": label,
                    "shear_steps_per_s": row["shear_steps_per_s"],
                    "foreign_cores": row["foreign_cores"],
                }
            )
        speed, foreign = bare(run_dir, steps)
        rows.append(
            {"n_particles": n, "variant": "bare YADE (again)", "shear_steps_per_s": speed, "foreign_cores": foreign}
        )
    table = pd.DataFrame(rows)
    bare_mean = table[table["variant"].str.startswith("bare")].groupby("n_particles")["shear_steps_per_s"].mean()
    table["ratio_to_bare"] = table["shear_steps_per_s"] / table["n_particles"].map(bare_mean)
    return {title: table}


def overhead_10k() -> dict[str, pd.DataFrame]:
    """The overhead benchmark at 10,000 disks, s = 0.2, 0.5 % of shear (~2,700 steps), on the packing of
    ``scaling`` (one compaction at 10,000 disks less); then granscalp against bare YADE alone, alternated four
    times each (bare, granscalp, granscalp, bare, ...), with two exports in the 0.5 % (4x the paper's density)."""
    tables = overhead(sizes=(10000,), strain=0.005, title="overhead_10k", span=0.2, on_scaling_packing=True)
    return {**tables, "overhead_10k_alternated": overhead_alternated(10000, 0.2, 0.005)}


def overhead_alternated(n: int, span: float, strain: float) -> pd.DataFrame:
    """Shear steps/s of granscalp (two exports in the shear: the fewest a config allows) and of the bare loop on
    the packing of ``scaling`` at (n, span), alternated bare, granscalp, granscalp, bare, twice; each against the
    mean of the bare runs."""
    raw = {
        **scaling_config(n, span),
        "loading": {"axial_strain": strain, "export_interval": strain / 2, "steady_state_start": strain / 2},
    }
    folder = OUT / "scaling" / f"n{n}_s{span}"
    (first,) = run_config(raw, folder).runs  # not counted: it makes sure of the packing and gives the steps
    run_dir, steps = first.dir, int(shear_row(first)["shear_steps"])
    rows = []
    for k, variant in enumerate(["bare YADE", "granscalp", "granscalp", "bare YADE"] * 2):
        if variant == "bare YADE":
            speed, foreign = bare(run_dir, steps)
        else:
            (row,) = run_sequentially(raw, folder)
            speed, foreign = row["shear_steps_per_s"], row["foreign_cores"]
        rows.append(
            {"n_particles": n, "order": k, "variant": variant, "shear_steps_per_s": speed, "foreign_cores": foreign}
        )
    table = pd.DataFrame(rows)
    bare_mean = table.loc[table["variant"] == "bare YADE", "shear_steps_per_s"].mean()
    table["ratio_to_bare_mean"] = table["shear_steps_per_s"] / bare_mean
    return table
