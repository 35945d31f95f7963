"""Pure expansion of a campaign into run specifications (no I/O, no engine).

A run specification is the full, resolved parameter set of one run as plain
data, plus a deterministic id derived from it: the same parameters give the
same id on any machine, and any change of a parameter gives another id.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from .config import Config
from .errors import ConfigError

#: Short labels of swept keys used in run ids.
LABELS = {
    "sample.size_span": "s",
    "sample.shape_a": "a",
    "sample.shape_b": "b",
    "sample.n_particles": "n",
    "sample.seed": "seed",
}


@dataclass(frozen=True)
class RunSpec:
    """One run: its id, its resolved parameters and its swept values."""

    run_id: str
    params: dict[str, dict[str, Any]]
    swept: dict[str, Any]
    replicate: int

    def value(self, dotted: str) -> Any:
        section, name = dotted.split(".")
        return self.params[section][name]


def canonical_json(data: Any) -> str:
    """JSON text with sorted keys and no spaces: the basis of run ids."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), default=float)


def params_hash(data: Any) -> str:
    """SHA-256 (hex) of the canonical JSON of ``data``: the one content hash of parameters."""
    return hashlib.sha256(canonical_json(data).encode()).hexdigest()


def label_value(value: Any) -> Any:
    """A swept value as tables and ids show it: a measured grading curve by its name."""
    return value["name"] if isinstance(value, dict) and "name" in value else value


def run_id(params: dict, swept: dict[str, Any]) -> str:
    """Deterministic id: readable swept values plus a hash of all parameters."""
    digest = params_hash(params)[:10]
    parts = []
    others = [k for k in swept if k not in LABELS]
    # Readable labels for the PSD keys, and for at most two other swept keys (the hash tells runs apart).
    shown = {k: v for k, v in swept.items() if k in LABELS or (len(others) <= 2 and k in others)}
    shown.pop("sample.seed", None)  # the seed closes every id anyway
    for key, value in shown.items():
        label = LABELS.get(key, key.split(".")[-1])
        value = label_value(value)
        text = f"{value:g}" if isinstance(value, float) else str(value)
        parts.append(f"{label}{text}")
    parts.append(f"seed{params['sample']['seed']}")
    return "_".join(parts) + "-" + digest


def point_key(params: dict) -> str:
    """The id of a run's point (one setting of every non-seed parameter): its parameters' hash, seed left out."""
    unseeded = copy.deepcopy(params)
    unseeded["sample"]["seed"] = None
    return params_hash(unseeded)[:10]


def count(cfg: Config) -> int:
    """Number of runs of the sweep, from the lengths of its lists (nothing expanded)."""
    n = math.prod(len(v) for v in cfg.sweep.grid.values())
    if cfg.sweep.zip:
        n *= len(next(iter(cfg.sweep.zip.values())))
    return n * cfg.sweep.replicates


def iter_runs(cfg: Config, replicates: Mapping[str, int] | None = None) -> Iterator[RunSpec]:
    """The runs one at a time, in the order of :func:`expand` (for a look at the first rows of a huge sweep)."""
    base = cfg.base_run()
    keys = list(cfg.sweep.grid) + list(cfg.sweep.zip)
    zipped = list(zip(*cfg.sweep.zip.values())) or [()]
    for grid_combo, zip_combo in itertools.product(itertools.product(*cfg.sweep.grid.values()), zipped):
        combo = grid_combo + zip_combo
        point = copy.deepcopy(base)
        swept = {}
        for dotted, value in zip(keys, combo):
            section, name = dotted.split(".")
            point[section][name] = value
            swept[dotted] = value
        # Types as the config check made them (ints stay ints, floats floats).
        point = json.loads(canonical_json(point))
        n = max(cfg.sweep.replicates, (replicates or {}).get(point_key(point), 0))
        for replicate in range(n):
            params = copy.deepcopy(point)
            params["sample"]["seed"] = int(point["sample"]["seed"]) + replicate
            yield RunSpec(run_id(params, swept), params, swept, replicate)


def expand(cfg: Config, replicates: Mapping[str, int] | None = None) -> list[RunSpec]:
    """The cartesian product of ``sweep.grid``, times the rows of ``sweep.zip``, times the replicates' seeds.

    Parameters
    ----------
    cfg
        A validated campaign config.
    replicates
        Point id (:func:`point_key`) -> replicates of that point, where more than ``sweep.replicates``
        were planned (``sweep.target_ci`` adds them); other points get ``sweep.replicates``.

    Returns
    -------
    list of RunSpec
        In grid order (first key slowest), replicates innermost: replicate r has seed ``sample.seed + r``.
    """
    runs = list(iter_runs(cfg, replicates))
    first: dict[str, RunSpec] = {}
    for r in runs:
        if (other := first.setdefault(r.run_id, r)) is not r:
            raise ConfigError(
                f"sweep: expected distinct runs, got two with the same parameters ({_described(other)}; "
                f"{_described(r)}): a row of sweep.zip repeated, or sample.seed swept where sweep.replicates "
                "already adds seeds"
            )
    return runs


def _described(run: RunSpec) -> str:
    """A run as a one-line error names it: its swept values, its replicate and seed."""
    values = ", ".join(f"{k}={label_value(v)!r}" for k, v in run.swept.items())
    return f"{values}{', ' if values else ''}replicate {run.replicate}, seed {run.params['sample']['seed']}"
