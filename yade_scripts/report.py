"""What the engine did, for ``engine.json``: versions, steps, timings, exports, memory, tasks (YADE)."""

import resource

import yade
import yade.config

O = yade.Omega()


def engine_record(seq):
    """The record of the stage sequence ``seq`` (sequence.Biaxial) at the end of its run."""
    run, stop = seq.run, seq.state.stop
    return {
        "yade_version": yade.config.version,
        "precision": yade.config.highPrecisionName,
        "precision_bits": yade.config.highPrecisionBits,
        "packing": run.packing_source,
        "packing_key": seq.p["packing"]["key"],
        "preparation": run.prep_info,
        "compaction_steps": run.prep_info.get("compaction_steps", 0) if run.packing_source == "made" else 0,
        "shear_steps": seq.shear_steps,
        "strain_rate": run.strain_rate,
        "kn": seq.kn,
        "dt_cap": seq.dt_cap,
        "dt_final": O.dt,
        "timings": run.timings,
        "threads": O.numThreads,  # as OpenMP gave them to YADE (OMP_NUM_THREADS = engine.threads)
        "n_snapshots": seq.state.recorder.snapshot_index,
        "exports": seq.state.recorder.exports,
        # Peak resident set size of this process (Linux: ru_maxrss in KiB), over every stage it ran.
        "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        "task_runs": seq.state.schedule.task_runs,
        "target": {
            "target_ci": stop.target_ci,
            "met": stop.target_met,
            "checks": stop.target_checks,
            "stop_strain": seq.ctl.axial_strain(),
        },
        "engines": [type(e).__name__ for e in O.engines],
        "checkpoints": seq.checkpointer.seq,
        "contacts_redetected": seq.redetect,
        "restarts": run.restarts,
        "drive": seq.drive.record(O.dt),
        "boundary": seq.p["loading"]["boundary"],
    }
