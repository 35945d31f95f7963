"""A campaign folder: its resolved config, its runs' states, their preparation and their products.

Layout::

    <out>/campaign.yaml        resolved campaign (every run's parameters, versions)
    <out>/summary.csv          one row per run (see ``summary``)
    <out>/<run_id>/            one folder per run:
        params.json            the engine's input (parameters, diameters)
        biaxial.py             the exact engine script that ran
        engine.log             the engine's output
        status.json            state (see ``state``)
        result.h5              tables and attributes (written last, atomically)
"""

from __future__ import annotations

import dataclasses
import json
import platform
import shutil
from pathlib import Path

import numpy as np
import yaml

from . import __version__, engine, grading, psd, reduce, scene, state, store
from .config import Analysis, Config, Execution, Guards
from .errors import CampaignError, EngineError
from .state import RESULT_FILE, write_atomic
from .sweep import RunSpec, params_hash
from .yade_scripts import checkpoint, contract, steady
from .yade_scripts.kinematics import normal_stiffness


def out_dir(cfg: Config, override: str | None = None) -> Path:
    """The campaign's output folder: ``--out``, ``campaign.out`` or ``runs/<name>``."""
    return Path(override or cfg.campaign.out or f"runs/{cfg.campaign.name}")


def write_resolved(out: Path, cfg: Config, runs: list[RunSpec], build: engine.Build | None) -> None:
    """Write ``campaign.yaml``: the source, the versions and every run's resolved parameters."""
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "granscalp_version": __version__,
        "yade": {"build": build.name, "version": build.version} if build else None,
        "source": cfg.source,
        "campaign": {"name": cfg.campaign.name, "out": str(out)},
        "execution": {
            "jobs": cfg.execution.jobs,
            "timeout_s": cfg.execution.timeout_s,
            "checkpoint_minutes": cfg.execution.checkpoint_minutes,
        },
        "analysis": dataclasses.asdict(cfg.analysis),
        "guards": dataclasses.asdict(cfg.guards),
        "sweep": {
            "grid": cfg.sweep.grid,
            "replicates": cfg.sweep.replicates,
            "target_ci": cfg.sweep.target_ci,
            "target_difference_ci": cfg.sweep.target_difference_ci,
            "max_replicates": cfg.sweep.max_replicates,
        },
        "runs": [{"run_id": r.run_id, "swept": r.swept, "replicate": r.replicate, "params": r.params} for r in runs],
    }
    write_atomic(out / "campaign.yaml", yaml.safe_dump(doc, sort_keys=False))


def read_resolved(out: Path) -> dict:
    """The resolved campaign of a folder written by ``sweep``."""
    path = Path(out) / "campaign.yaml"
    if not path.is_file():
        raise CampaignError(f"campaign: expected {path} (written by 'granscalp sweep'), got no such file")
    return load_yaml(path.read_text())


#: libyaml's safe loader where PyYAML has it (the same documents, read ~10x faster: a resolved campaign holds every
#: run's diameters), else PyYAML's own.
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def load_yaml(text: str):
    """YAML data (safe: no tags that build objects) of ``text``."""
    return yaml.load(text, Loader=_SAFE_LOADER)  # noqa: S506 - a safe loader


def spec_of(doc: dict, run_id: str) -> RunSpec:
    """The RunSpec of ``run_id`` from a resolved campaign (``read_resolved``)."""
    for run in doc["runs"]:
        if run["run_id"] == run_id:
            return RunSpec(run["run_id"], run["params"], run["swept"], run["replicate"])
    raise CampaignError(f"run: expected a run id of this campaign, got {run_id!r}")


def diameters_for(params: dict) -> np.ndarray:
    """Sample the run's disk diameters (m) from its grading (beta or measured, modified) and its box."""
    s = params["sample"]
    curve = grading.curve_for(s)
    return psd.sample_diameters(curve, grading.disk_count(s, curve), s["n_classes"], s["seed"])


PACKINGS = "packings"


def campaign_section(out: Path, name: str, cls: type) -> dict:
    """A campaign-level section (analysis, guards) from ``campaign.yaml``, else its defaults."""
    resolved = Path(out) / "campaign.yaml"
    section = load_yaml(resolved.read_text()).get(name) if resolved.is_file() else None
    return section or dataclasses.asdict(cls())


def packing_path(out: Path, spec: RunSpec, key: str | None = None) -> Path:
    """Where ``spec``'s compacted packing is kept (absolute): with ``compaction.reuse``, the campaign's
    ``packings/<key>.yade.gz``, shared by every run that differs from it only in shear keys; else the run's own
    file.  ``key``: the preparation key, if already computed."""
    if not spec.params["compaction"]["reuse"]:
        return (Path(out) / spec.run_id / contract.OWN_PACKING_FILE).resolve()
    key = key or scene.preparation_key(spec.params, engine.script_hash())
    return (Path(out) / PACKINGS / f"{key}.yade.gz").resolve()


def engine_input(out: Path, spec: RunSpec) -> dict:
    """Everything the engine reads for ``spec``: parameters, diameters, scene, packing and guards; exactly the
    keys of ``contract.ENGINE_INPUT_KEYS``, every value resolved."""
    diameters = diameters_for(spec.params)
    key = scene.preparation_key(spec.params, engine.script_hash())
    data = {
        **spec.params,
        "diameters": [float(d) for d in diameters],
        "kn": normal_stiffness(spec.params),
        "scene": scene.assemble(spec.params, float(diameters.mean()) / 2.0),
        "guards": campaign_section(out, "guards", Guards),
        "checkpoint": {"minutes": campaign_section(out, "execution", Execution).get("checkpoint_minutes")},
        "packing": {
            "key": key,
            "reuse": spec.params["compaction"]["reuse"],
            "path": str(packing_path(out, spec, key)),
        },
    }
    if sorted(data) != sorted(contract.ENGINE_INPUT_KEYS):
        raise CampaignError(f"engine input: expected keys {contract.ENGINE_INPUT_KEYS}, got {tuple(data)}")
    return data


def prepare_run(run_dir: Path, spec: RunSpec, build: engine.Build) -> list[str]:
    """Sample the PSD and write the engine's inputs; return the engine command.

    A run that stopped with a checkpoint keeps it and its snapshots: the engine resumes from the newest
    usable one (and cleans up when none is).  An unstable run starts again from nothing.
    """
    resumable = run_dir.is_dir() and bool(checkpoint.sequence(str(run_dir)))
    if resumable and state.read_status(run_dir).get("status") == state.RunState.UNSTABLE:
        shutil.rmtree(run_dir / checkpoint.FOLDER, ignore_errors=True)
        resumable = False
    if run_dir.exists():
        for stale in (
            *(() if resumable else (contract.SNAPSHOT_FOLDER,)),
            contract.HISTORY_FILE,
            contract.ENGINE_FILE,
            contract.PROGRESS_FILE,
            contract.OWN_PACKING_FILE,
            contract.GUARD_FILE,
            RESULT_FILE,
        ):
            path = run_dir / stale
            if path.is_dir():
                for child in path.iterdir():
                    child.unlink()
            elif path.exists():
                path.unlink()
    return engine.prepare(run_dir, engine_input(run_dir.parent, spec), build)


def finalize_unstable(run_dir: Path, spec: RunSpec, wall_time_s: float) -> dict:
    """Keep an unstable run's diagnostic and what it exported in ``result.h5`` (no summary: not valid)."""
    diagnostic = json.loads((run_dir / contract.GUARD_FILE).read_text())
    snapshots = store.read_snapshots(run_dir)
    tables = store.read_history(run_dir)[0] if (run_dir / contract.HISTORY_FILE).is_file() else {}
    attrs = {
        "run_id": spec.run_id,
        "params": spec.params,
        "granscalp_version": __version__,
        "guard": diagnostic,
        "wall_time_s": wall_time_s,
    }
    store.write_run(run_dir / RESULT_FILE, attrs, snapshots, tables)
    return diagnostic


def wave_period_estimate(snapshots: list[dict], params: dict) -> float:
    """The affine fundamental period (s, ``reduce.wave_period_estimate``) of a run's compacted packing: its last
    compaction snapshot (or its first snapshot), at the configured kn and kt = stiffness_ratio kn."""
    compacted = [s for s in snapshots if s["stage"] == "compaction"] or snapshots[:1]
    kn = normal_stiffness(params)
    kt = kn * params["material"]["stiffness_ratio"]
    return reduce.wave_period_estimate(
        compacted[-1], kn, kt, params["sample"]["density"], params["sample"]["thickness"]
    )


def finalize_run(run_dir: Path, spec: RunSpec, build: engine.Build, wall_time_s: float) -> dict:
    """Parse the engine's exports, reduce them and write ``result.h5``; return the run summary."""
    snapshots = store.read_snapshots(run_dir)
    if not snapshots:
        raise EngineError(f"run {spec.run_id}: expected snapshots in {run_dir / 'snapshots'}, got none")
    tables, history_meta = store.read_history(run_dir)
    engine_info = json.loads((run_dir / contract.ENGINE_FILE).read_text())
    thickness = spec.params["sample"]["thickness"]
    analysis = campaign_section(run_dir.parent, "analysis", Analysis)
    reduced = reduce.reduce_snapshots(snapshots, thickness, **analysis)
    dense = reduce.series(tables["history"], thickness)
    period = wave_period_estimate(snapshots, spec.params)
    loading = spec.params["loading"]
    summary = reduce.steady_state(reduced, dense, loading["steady_state_start"], period)
    summary.update(reduce.compaction_overshoot(dense, loading["confining_pressure"]))
    summary.update(reduce.shear_start(dense, loading["steady_state_start"], loading["confining_pressure"]))
    summary["compaction_steps"] = engine_info.get("preparation", {}).get("compaction_steps")
    curve = grading.curve_for(spec.params["sample"])
    summary["psd_fit_error"] = psd.fit_error(curve, snapshots[0]["bodies"]["r"].to_numpy() * 2.0)
    summary["n_particles"] = int(len(snapshots[0]["bodies"]))
    summary["wall_time_s"] = wall_time_s
    target = engine_info.get("target") or {}
    summary["qp_star_ci95"] = steady.Z95 * summary["qp_star_sem"]
    summary["target_ci"] = target.get("target_ci")
    summary["target_met"] = bool(target.get("met")) if target.get("target_ci") is not None else None
    summary["strain_reached"] = target.get("stop_strain")
    summary["restarts"] = len(engine_info.get("restarts", []))
    summary["engine_time_s"] = engine_info["timings"]["total_s"]  # over every attempt, up to its checkpoint
    attrs = {
        "run_id": spec.run_id,
        "params": spec.params,
        "swept": spec.swept,
        "seed": spec.params["sample"]["seed"],
        "granscalp_version": __version__,
        "yade_version": engine_info["yade_version"],
        "yade_precision": engine_info["precision"],
        "yade_build": build.name,
        "engine": engine_info,
        "host": platform.node(),
        "params_hash": params_hash(spec.params),
        "engine_script_sha256": engine.script_hash(),
        "task_runs": history_meta["task_runs"],
        "summary": summary,
        "analysis": analysis,
    }
    store.write_run(run_dir / RESULT_FILE, attrs, snapshots, {**tables, "reduced": reduced, "series": dense})
    shutil.rmtree(run_dir / checkpoint.FOLDER, ignore_errors=True)  # the result holds everything now
    return summary
