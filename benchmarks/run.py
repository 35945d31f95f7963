"""`make bench`: speed and accuracy, as ratios measured side by side in one run.

    python -m benchmarks.run [scaling] [overhead] [overhead_10k] [accuracy] ...   (default: all but OPTIONAL)

Each engine benchmark runs the real engine on one small scene, one run at a
time (so the runs share the machine equally), and reports wall times as
ratios to a reference measured in the same invocation.  Nothing here asserts
a time.  Tables are printed and written to runs/bench/<name>.csv.

One module a question (``benchmarks/<name>.py``); what they share, and the one
way a benchmark runs a config (``run_config``), is ``benchmarks/common.py``.
"""

from __future__ import annotations

import sys

from .accuracy import accuracy
from .cell import cell
from .common import BASE, OUT, write_table
from .drive import drive
from .effects import effects
from .growth import growth
from .jobs import jobs
from .locality import hugepages, locality
from .overhead import overhead, overhead_10k
from .precision import precision
from .reduction import reduction
from .reload import reload
from .reuse import reuse
from .scaling import scaling, scaling_30k_s08, scaling_70k, scaling_70k_s08
from .series import series
from .threads import threads
from .timestep import timestep

BENCHMARKS = {
    "scaling": scaling,
    "scaling_70k": scaling_70k,
    "scaling_30k_s08": scaling_30k_s08,
    "scaling_70k_s08": scaling_70k_s08,
    "jobs": jobs,
    "overhead": overhead,
    "overhead_10k": overhead_10k,
    "reload": reload,
    "precision": precision,
    "timestep": timestep,
    "accuracy": accuracy,
    "effects": effects,
    "drive": drive,
    "cell": cell,
    "locality": locality,
    "hugepages": hugepages,
    "threads": threads,
    "growth": growth,
    "reuse": reuse,
    "reduction": reduction,
    "series": series,
}


#: Run only when named (too long for ``make bench``).
OPTIONAL = {"scaling_70k", "scaling_30k_s08", "scaling_70k_s08", "growth", "hugepages", "threads"}

#: The scene of each benchmark, printed above its tables (the rest: BASE's scene).
SCENES = {
    "reduction": "100,000 synthetic contacts",
    "series": "1000 disks, s = 0.5, to 5 % axial strain",
    "timestep": "300 disks, fixed dt, compaction to rest then 2 % shear",
    "precision": "100 disks, s = 0.5, to 4 % axial strain (mpfr150: 0.4 %)",
    "reload": "4000 and 10,000 disks, s = 0.5, 0.6 % axial strain on one shared packing",
    "overhead": "2000 disks, s = 0.5, 1 % axial strain",
    "overhead_10k": "10,000 disks, s = 0.2, 0.5 % axial strain",
    "scaling": "1,000-30,000 disks, s = 0.2 and 0.8, 4.5 % (1,000) to 0.3 % (30,000) axial strain",
    "scaling_70k": "70,000 disks, s = 0.2, 0.2 % axial strain; reload on its packing",
    "scaling_30k_s08": "30,000 disks, s = 0.8, 0.3 % axial strain",
    "scaling_70k_s08": "70,000 disks, s = 0.8, 0.2 % axial strain",
    "jobs": "4 runs of 600 disks, 4 % axial strain",
    "drive": "400 and 2000 disks, s = 0.5, 2 % axial strain; the paper's walls and the absorbing walls on one packing",
    "cell": "400 and 2000 disks, s = 0.5, 2 % axial strain; the paper's walls and the periodic cell, each its packing",
    "locality": "a 1,000-disk periodic packing (s = 0.5) tiled to 1,000-64,000 disks, ids random or along x",
    "hugepages": "the locality probe, ids along x, 1,000 and 64,000 disks, malloc's heap in huge pages or not",
    "threads": "the locality probe, ids along x, 1,000-64,000 disks, 1 and 2 threads, YADE's timer on",
    "growth": "1,000 and 10,000 disks, s = 0.2 and 0.8: the walls' servo against growth, one placement each",
}


def main(argv: list[str]) -> int:
    names = argv or [name for name in BENCHMARKS if name not in OPTIONAL]
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        print(f"error: unknown benchmark {unknown[0]!r}; expected one of {', '.join(BENCHMARKS)}", file=sys.stderr)
        return 2
    OUT.mkdir(parents=True, exist_ok=True)
    for name in names:
        scene = SCENES.get(name, f"{BASE['sample']['n_particles']} disks, s = 0.5, to 6 % axial strain")
        for title, table in BENCHMARKS[name]().items():
            write_table(title, table, scene)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
