"""``memory_points``: the scaling benchmark's measured peaks as points of ``granscalp/memory.json``.

    python -m benchmarks.memory_points runs/bench/scaling.csv [runs/bench/scaling_host.csv] --label "scaling 2026-12-22"

Each completed run of ``scaling.csv`` gives an engine point (disks, threads, whether it made its packing, the peak
RSS of its ``engine.json``), each row of ``scaling_host.csv`` a host point (contacts of the snapshots it read, the
finalization's peak RSS).  The points already shipped with exactly that ``label`` are replaced (the host's only
when a host table is given), every other point is kept, and the fits (``granscalp.memory.load``) must still fit
before the file is written (atomically, one point a line).
"""

from __future__ import annotations

import argparse
import json
from datetime import date
from pathlib import Path

import pandas as pd

from granscalp import memory
from granscalp.state import write_atomic

#: The source tree's file (not an installed copy).
MEMORY_FILE = Path(__file__).resolve().parent.parent / "granscalp" / "memory.json"


def engine_points(table: pd.DataFrame, label: str) -> list[dict]:
    """One point per completed run of a ``scaling`` table."""
    done = table[table["status"] == "completed"]
    return [
        {
            "n_particles": int(r.n_particles),
            "threads": int(r.threads),
            "makes_packing": bool(r.packing == "made"),
            "peak_MB": round(float(r.peak_rss_MB)),
            "label": label,
            "run": f"scaling {int(r.n_particles):,} s={r.s:g}",
        }
        for r in done.itertuples()
    ]


def host_points(table: pd.DataFrame, label: str) -> list[dict]:
    """One point per row of a ``scaling_host`` table."""
    return [
        {
            "contacts": int(r.contacts),
            "snapshots": int(r.snapshots),
            "peak_MB": round(float(r.host_peak_rss_MB)),
            "label": label,
            "run": f"scaling {int(r.n_particles):,} s={r.s:g}",
        }
        for r in table.itertuples()
    ]


def merge(data: dict, engine: list[dict], host: list[dict] | None, label: str) -> dict:
    """``data`` with its engine points of ``label`` replaced by ``engine`` and, unless ``host`` is None, its host
    points of ``label`` by ``host``."""

    def others(points):
        return [p for p in points if p.get("label") != label]

    merged = {**data, "engine": others(data["engine"]) + engine}
    if host is not None:
        merged["host"] = others(data["host"]) + host
    return merged


def dumps(data: dict) -> str:
    """``memory.json``'s text: its keys, then one point a line."""
    lines = ["{"]
    head = [k for k in data if k not in ("engine", "host")]
    lines += [f" {json.dumps(k)}: {json.dumps(data[k])}," for k in head]
    for key in ("engine", "host"):
        points = ",\n".join(f"  {json.dumps(p)}" for p in data[key])
        lines.append(f' "{key}": [\n{points}\n ]' + ("," if key == "engine" else ""))
    return "\n".join(lines) + "\n}\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scaling", type=Path)
    parser.add_argument("host", type=Path, nargs="?")
    parser.add_argument("--label", required=True, help="the points' label: points with exactly this one are replaced")
    parser.add_argument("--out", type=Path, default=MEMORY_FILE)
    args = parser.parse_args(argv)
    data = json.loads(args.out.read_text())
    engine = engine_points(pd.read_csv(args.scaling), args.label)
    if not engine:
        parser.error(f"{args.scaling}: expected completed runs, found none")
    host = host_points(pd.read_csv(args.host), args.label) if args.host else None
    merged = merge(data, engine, host, args.label)
    merged["source"] = (
        f"{data['source']}; {args.label}: python -m benchmarks.memory_points ({date.today().isoformat()})"
    )
    fits = memory.fit_engine(merged["engine"]), memory.fit_host(merged["host"])  # refuses what cannot fit
    write_atomic(args.out, dumps(merged))
    print(f"{args.out}: {len(engine)} engine and {len(host or [])} host points labelled {args.label!r}")
    for name, fit in zip(("engine", "host"), fits):
        print(f"{name}: {fit}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
