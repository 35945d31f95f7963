"""The contract between engine and host: run-folder file names, exit codes, engine-input keys, stage codes,
the exports' format version and column names.

One definition, used by both sides: the engine (``biaxial.py`` and its parts) imports this file from beside
itself in the run folder, the host imports it as ``granscalp.yade_scripts.contract``.  Plain Python: nothing
to import.  The host still checks every file it reads by these names.
"""

# ------------------------------------------------------------------ the run folder
#: What the host writes for the engine: every parameter as data (the engine evaluates none of it).
PARAMS_FILE = "params.json"
#: The engine's output (stdout and stderr).
LOG_FILE = "engine.log"
#: The engine's latest progress record (stage, step, strain), rewritten about once a second.
PROGRESS_FILE = "progress.json"
#: The dense series of every stage and the count of each periodic task's runs per stage.
HISTORY_FILE = "history.npz"
#: What the engine did (version, precision, steps, timings, exports, peak memory); written last.
ENGINE_FILE = "engine.json"
#: A tripped guard's diagnostic (stage, step, strain, guard, values).
GUARD_FILE = "guard.json"
#: The snapshots' folder and the name of snapshot ``index`` in it.
SNAPSHOT_FOLDER = "snapshots"
SNAPSHOT_NAME = "snap_%04d.npz"
SNAPSHOT_GLOB = "snap_*.npz"
#: A packing made by this run (when packings are not shared between runs).
OWN_PACKING_FILE = "packing.yade.gz"

# ------------------------------------------------------------------ exit codes
#: The run completed.
COMPLETED = 0
#: A failure with its message in the log (a compaction that did not converge, a bad input).
FAILED = 1
#: A guard tripped: ``guard.json`` holds the diagnostic; the host marks the run ``unstable``.
UNSTABLE = 3
#: The engine checkpointed on a signal and stopped: unfinished, resumable.
RESUMABLE = 4

# ------------------------------------------------------------------ the engine's input
#: Top-level keys of ``params.json``, in any order (granscalp.campaign.engine_input writes exactly these, resolved: the
#: engine re-states no default).
ENGINE_INPUT_KEYS = (
    "sample",
    "material",
    "effects",
    "compaction",
    "loading",
    "engine",
    "diameters",
    "kn",
    "scene",
    "guards",
    "checkpoint",
    "packing",
)

# ------------------------------------------------------------------ the exports

#: Stage codes of the exports (each file also carries the names in its meta).
STAGES = ("placement", "compaction", "shear", "deposition")
#: Version of the export format: each file names its columns and this version.
EXPORT_FORMAT = 2
#: Columns of the contact table of a snapshot file: ids, centres (m), radii (m; 0 for a wall), unit normal
#: (from body 1 to body 2), contact point (m), normal and tangential force on body 2 as the law applied
#: them (N; the normal force includes the viscous part), overlap (m).
SNAPSHOT_CONTACT_COLUMNS = (
    "id1",
    "id2",
    "x1",
    "y1",
    "x2",
    "y2",
    "r1",
    "r2",
    "nx",
    "ny",
    "cx",
    "cy",
    "fnx",
    "fny",
    "ftx",
    "fty",
    "overlap",
)
#: Bodies: id, centre (m), radius (m), velocities (m/s, rad/s; nan unless exported), YADE's total force (N).
BODY_COLUMNS = ("id", "x", "y", "r", "vx", "vy", "wz", "fx", "fy")
#: Walls of a snapshot, one row each (left, right, bottom, top): position along the wall's axis (m),
#: YADE's own contact force on the wall along that axis (N: its force container less the applied force).  A
#: periodic cell has no walls: its rows are the cell's edges (0, W, 0, H) and the force the contacts' stress
#: transmits across each (-sxx H t, sxx H t, -syy W t, syy W t), as in the dense series.
WALL_COLUMNS = ("position", "force")
#: The dense series, one row every ``engine.history_period`` steps of every stage: stage code, step, step
#: within the stage, time (s), axial strain, time step (s), wall positions (m), YADE's contact force on each
#: wall (N), contact stress over all contacts (Pa, compression positive; as granscalp.reduce defines it),
#: real contacts, kinetic energy (J).
HISTORY_COLUMNS = (
    "stage",
    "step",
    "stage_step",
    "time",
    "strain",
    "dt",
    "x_left",
    "x_right",
    "y_bottom",
    "y_top",
    "f_left",
    "f_right",
    "f_bottom",
    "f_top",
    "sxx",
    "syy",
    "sxy",
    "n_contacts",
    "kinetic",
)
