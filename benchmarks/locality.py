"""``locality``: the shear's cost per particle-step against N, with the grains' ids in random order or along x
(the engine's ``placement.spatial_order``), on one periodic packing tiled into seamless cells (issue 23);
``hugepages``: the same probe, ids along x, with glibc's malloc asking for transparent huge pages or not."""

from __future__ import annotations

import json
import os
from contextlib import contextmanager
from pathlib import Path

import pandas as pd

from granscalp import engine, state, store

from .common import OUT, brief_shear, run_config, yade_script

#: glibc's tunable that makes malloc ask for transparent huge pages (``madvise``) on its heap (glibc >= 2.35).
HUGETLB = "glibc.malloc.hugetlb=1"


def tiled_packing() -> tuple[str, float]:
    """The probes' 1,000-disk packing, compacted in a periodic cell (s = 0.5): its path and its run's strain
    rate (1/s)."""
    raw = brief_shear(1000, {"grid": {"s": [0.5], "loading.boundary": ["periodic"]}})
    (run,) = run_config(raw, OUT / "locality").runs
    if run.final.get("status") != "completed":
        raise RuntimeError(f"locality: the periodic packing's run did not complete: {run.final}")
    packing = json.loads((run.dir / "params.json").read_text())["packing"]["path"]
    return packing, store.read_attrs(run.dir / state.RESULT_FILE)["engine"]["strain_rate"]


def tiled_shear(packing: str, rate: float, tiles: int, order: str, threads: int = 1, timing: bool = False) -> dict:
    """One row of ``benchmarks/tiled_cell.py``: the packing tiled ``tiles`` x ``tiles``, sheared for ~1.2e7
    particle-steps (at least 300 steps), with its rate in particle-steps per second."""
    steps = max(300, int(1.2e7 / (1000 * tiles * tiles)))
    args = [str(engine.SCRIPT_DIR), packing, str(tiles), order, str(steps), repr(rate)] + (["timing"] if timing else [])
    row = yade_script("tiled_cell.py", args, threads)
    row["particle_steps_per_s"] = row["n"] * row["steps"] / row["seconds"]
    return row


@contextmanager
def tunables(value: str | None):
    """The engine processes started inside see ``GLIBC_TUNABLES=value`` (None: unset)."""
    before = os.environ.pop("GLIBC_TUNABLES", None)
    if value is not None:
        os.environ["GLIBC_TUNABLES"] = value
    try:
        yield
    finally:
        os.environ.pop("GLIBC_TUNABLES", None)
        if before is not None:
            os.environ["GLIBC_TUNABLES"] = before


def locality(tiles=(1, 2, 4, 8), repeats: int = 2) -> dict[str, pd.DataFrame]:
    """A 1,000-disk packing compacted in a periodic cell (s = 0.5), tiled 1x1 to 8x8 (1,000 to 64,000 disks)
    and sheared at its run's strain rate, each size in both orders, alternated ``repeats`` times, one thread
    (``benchmarks/tiled_cell.py``).  Each row's rate over the random order's mean at its size
    (``ratio_to_random``) and over the mean at 1,000 disks in the same order (``ratio_to_1000``)."""
    packing, rate = tiled_packing()
    rows = []
    for repeat in range(repeats):
        for order in ("random", "x"):
            for t in tiles:
                row = {**tiled_shear(packing, rate, t, order), "repeat": repeat}
                print(f"locality: N={row['n']} {order}: {row['particle_steps_per_s']:.3g} particle-steps/s", flush=True)
                rows.append(row)
    table = pd.DataFrame(rows)
    mean = table.groupby(["n", "order"])["particle_steps_per_s"].mean()
    table["ratio_to_random"] = [r.particle_steps_per_s / mean[(r.n, "random")] for r in table.itertuples()]
    table["ratio_to_1000"] = [r.particle_steps_per_s / mean[(1000, r.order)] for r in table.itertuples()]
    return {"locality": table}


def hugepages(tiles=(1, 8), repeats: int = 3) -> dict[str, pd.DataFrame]:
    """The locality probe, ids along x, one thread, with malloc's heap in transparent huge pages
    (``GLIBC_TUNABLES=glibc.malloc.hugetlb=1``; the kernel's THP mode must be ``madvise`` or ``always``) or
    not, alternated ``repeats`` times per size.  ``ratio_to_off``: each row's rate over the mean without."""
    packing, rate = tiled_packing()
    thp = Path("/sys/kernel/mm/transparent_hugepage/enabled").read_text().strip()
    rows = []
    for repeat in range(repeats):
        for t in tiles:
            for huge in (False, True):
                with tunables(HUGETLB if huge else None):
                    row = {**tiled_shear(packing, rate, t, "x"), "hugetlb": huge, "thp": thp, "repeat": repeat}
                print(f"hugepages: N={row['n']} hugetlb={huge}: {row['particle_steps_per_s']:.3g}", flush=True)
                rows.append(row)
    table = pd.DataFrame(rows)
    off = table[~table.hugetlb].groupby("n")["particle_steps_per_s"].mean()
    table["ratio_to_off"] = table.particle_steps_per_s / table.n.map(off)
    return {"hugepages": table}
