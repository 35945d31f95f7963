"""``growth``: compaction by growing the disks against the walls' servo, in steps, overshoot, phi and z, on the
same placed disks (issue 23's lead; ``benchmarks/grown_packing.py``)."""

from __future__ import annotations

import shutil

import pandas as pd

from granscalp import campaign, config, engine, sweep

from .common import BASE, OUT, yade_script

#: (method, inertial number of the growth, global damping over the compaction, growth gain, the growth's
#: unbalanced force over the compaction's); the first is the engine's compaction as it is, the reference of
#: every ratio.
SETTINGS = (
    ("servo", 0.0, 0.0, 0.0, 0.0),
    ("servo", 0.0, 0.3, 0.0, 0.0),
    ("growth", 0.1, 0.0, 2.0, 5.0),
    ("growth", 0.1, 0.3, 2.0, 5.0),
    ("growth", 0.1, 0.0, 2.0, 1.0),
)


def growth(sizes=(1000, 10000), spans=(0.2, 0.8), settings=SETTINGS, seed: int = 1) -> dict[str, pd.DataFrame]:
    """For each size and size span, every setting of ``settings`` from the one placement of ``seed``; one thread,
    one run at a time.  Each row's steps over those of the first setting at its size and span
    (``steps_over_reference``), and its phi and z less that setting's."""
    build = engine.find_build("double")
    rows = []
    for n in sizes:
        for s in spans:
            raw = {
                **BASE,
                "sample": {**BASE["sample"], "n_particles": n, "size_span": s, "seed": seed},
                "compaction": {"max_steps": 1_000_000, "reuse": False},
                "sweep": {"grid": {"s": [s]}},
            }
            (spec,) = sweep.expand(config.from_dict(raw, "growth"))
            for index, (method, inertial, damping, gain, unbalanced) in enumerate(settings):
                name = f"n{n}_s{s}_{method}_I{inertial:g}_d{damping:g}_g{gain:g}_u{unbalanced:g}"
                run_dir = OUT / "growth" / name
                shutil.rmtree(run_dir, ignore_errors=True)
                campaign.prepare_run(run_dir, spec, build)
                args = [str(run_dir.resolve()), method, *(repr(v) for v in (inertial, damping, gain, unbalanced))]
                row = {**yade_script("grown_packing.py", args), "setting": index}
                print(
                    f"growth: N={n} s={s} {method} I={inertial:g} damping={damping:g} gain={gain:g} u={unbalanced:g}: "
                    f"{row['steps']} steps (growth {row['steps_growth']}, at p from {row['growth_steps_to_p']}), "
                    f"overshoot {row['overshoot_contact']:+.2f}, phi {row['phi']:.4f}, z {row['z']:.3f}, "
                    f"{row['seconds']:.0f} s",
                    flush=True,
                )
                rows.append(row)
    table = pd.DataFrame(rows)
    reference = table[table["setting"] == 0].set_index(["n", "size_span"])
    key = list(zip(table["n"], table["size_span"]))
    for column, how in (("steps", "over"), ("phi", "less"), ("z", "less")):
        ref = reference.loc[key, column].to_numpy()
        values = table[column].to_numpy()
        table[f"{column}_{how}_reference"] = values / ref if how == "over" else values - ref
    return {"growth": table}
