"""The files between engine and host: their format version, stage codes and column names.

One definition, used by both sides: the engine (``biaxial.py``) imports this file from beside itself in
the run folder, the host (``granscalp.store``) imports it as ``granscalp.yade_scripts.exports``.  Plain
Python: nothing to import.  The host still checks every file it reads by these names.
"""

#: Stage codes of the exports (each file also carries the names in its meta).
STAGES = ("placement", "compaction", "shear", "deposition")
#: Version of the export format: each file names its columns and this version.
EXPORT_FORMAT = 2
#: Columns of the contact table of a snapshot: ids, centres (m), radii (m; 0 for a wall), unit normal
#: (from body 1 to body 2), contact point (m), normal and tangential force on body 2 as the law applied
#: them (N; the normal force includes the viscous part), overlap (m).
CONTACT_COLUMNS = (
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
#: YADE's own contact force on the wall along that axis (N: its force container less the applied force).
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
