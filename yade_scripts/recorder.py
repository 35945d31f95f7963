"""The recorder: the dense series of every stage, the energy record and the snapshots (YADE).

- ``record``: one row of ``contract.HISTORY_COLUMNS`` (and, with energy tracking, YADE's energy terms);
- ``write_history`` / ``read_history``: ``history.npz`` with the count of each task's runs per stage;
- ``export_snapshot``: ``snapshots/snap_NNNN.npz``: contacts, bodies and walls at one instant, its cost
  counted per stage in ``exports``;
- ``contact_stress``: the contact stress over all contacts, as ``granscalp.reduce`` defines it.
"""

import json
import os
import time

import numpy as np
from contract import (
    BODY_COLUMNS,
    HISTORY_COLUMNS,
    HISTORY_FILE,
    SNAPSHOT_CONTACT_COLUMNS,
    SNAPSHOT_FOLDER,
    SNAPSHOT_NAME,
    STAGES,
    WALL_COLUMNS,
)
from files import save_table_npz
from yade import utils


class Recorder:
    """Dense series, energy and snapshots of one run.

    Parameters
    ----------
    state : run_state.EngineState
        The engine's state: the recorder keeps its place in ``state.recorder``, its seconds in
        ``state.run.timings`` and reads the task counts in ``state.schedule``.
    omega : yade.wrapper.Omega
        The scene.
    boundary : boundary.WallBox
        The walls (their positions).
    thickness : float
        Disk thickness (m).
    params : dict
        The engine's input (exports asked for, periods).
    """

    def __init__(self, state, omega, boundary, thickness, params):
        self.state = state
        self.O = omega
        self.boundary = boundary
        self.thickness = thickness
        self.params = params
        self.history = []
        self.energy = []
        os.makedirs(SNAPSHOT_FOLDER, exist_ok=True)

    # ------------------------------------------------------------ measures
    def contact_stress(self):
        """Contact stress over all contacts (Pa, compression positive), as ``granscalp.reduce`` defines it: the
        boundary's (``boundary.WallBox.contact_stress``, ``cell.PeriodicCell.contact_stress``)."""
        return self.boundary.contact_stress()

    # ------------------------------------------------------------ the dense series
    def record(self, stage, stage_step, strain, forces):
        """One row of the dense series (and of the energy record) at this instant."""
        O = self.O
        x0, x1, y0, y1 = self.boundary.box()
        sxx, syy, sxy = self.contact_stress()
        self.history.append(
            [STAGES.index(stage), O.iter, stage_step, O.time, strain, O.dt, x0, x1, y0, y1]
            + forces
            + [sxx, syy, sxy, O.interactions.countReal(), utils.kineticEnergy()]
        )
        if O.trackEnergy:
            self.energy.append(dict(O.energy.items(), step=O.iter, stage=STAGES.index(stage)))

    def write_history(self, path=HISTORY_FILE):
        """Write the dense series, the energy record and the task counts to ``path``."""
        names = sorted(set(k for row in self.energy for k in row))
        save_table_npz(
            path,
            history=(HISTORY_COLUMNS, self.history),
            energy=(names, [[row.get(k, 0.0) for k in names] for row in self.energy]),
            meta=(
                "meta",
                {
                    "task_runs": self.state.schedule.task_runs,
                    "periods": {
                        "history": int(self.params["engine"]["history_period"]),
                        "guards": int(self.params["guards"]["check_period"]),
                    },
                },
            ),
        )

    def read_history(self, path):
        """Continue the dense series, the energy record and the task counts of ``path``."""
        with np.load(path) as z:
            columns = [str(c) for c in z["history_columns"]]
            if tuple(columns) != HISTORY_COLUMNS:
                raise RuntimeError("%s: expected history columns %s, got %s" % (path, HISTORY_COLUMNS, columns))
            self.history = z["history"].tolist()
            names = [str(c) for c in z["energy_columns"]]
            self.energy = [dict(zip(names, row)) for row in z["energy"].tolist()]
            self.state.schedule.task_runs = json.loads(str(z["meta"]))["task_runs"]

    # ------------------------------------------------------------ snapshots
    def snapshot_path(self, index):
        """The file of snapshot ``index``."""
        return os.path.join(SNAPSHOT_FOLDER, SNAPSHOT_NAME % index)

    def export_snapshot(self, stage, strain, forces):
        """Write the next snapshot (contacts, bodies, walls); its cost is counted in ``exports``."""
        O, rec = self.O, self.state.recorder
        t0 = time.time()
        rows = []
        boundary = self.boundary
        first, periodic = boundary.first_grain, not boundary.wall_ids
        for i in O.interactions:
            if not i.isReal:
                continue
            b1, b2 = O.bodies[i.id1], O.bodies[i.id2]
            fn = i.phys.normalForce
            ft = i.phys.shearForce
            n = i.geom.normal
            cp = i.geom.contactPoint
            x1, x2 = b1.state.pos, b2.state.pos
            if periodic:  # body 1 in the cell; body 2 and the contact point where they are from it (image shift)
                moved = boundary.wrap(x1) - x1
                x2 = x2 + boundary.branch_shift(i) + moved
                x1, cp = x1 + moved, cp + moved
            r1 = b1.shape.radius if i.id1 >= first else 0.0
            r2 = b2.shape.radius if i.id2 >= first else 0.0
            rows.append(
                (i.id1, i.id2, x1[0], x1[1], x2[0], x2[1], r1, r2, n[0], n[1], cp[0], cp[1])
                + (fn[0], fn[1], ft[0], ft[1], i.geom.penetrationDepth)
            )
        velocities = "velocities" in self.params["scene"]["exports"]
        bodies = []
        for bid in range(first, len(O.bodies)):
            st = O.bodies[bid].state
            v = (st.vel[0], st.vel[1], st.angVel[2]) if velocities else (float("nan"),) * 3
            f = O.forces.f(bid, sync=True)
            pos = boundary.wrap(st.pos)
            bodies.append((bid, pos[0], pos[1], O.bodies[bid].shape.radius) + v + (f[0], f[1]))
        x0, x1, y0, y1 = self.boundary.box()
        name = self.snapshot_path(rec.snapshot_index)
        save_table_npz(
            name,
            contacts=(SNAPSHOT_CONTACT_COLUMNS, rows),
            bodies=(BODY_COLUMNS, bodies),
            walls=(WALL_COLUMNS, [[x0, forces[0]], [x1, forces[1]], [y0, forces[2]], [y1, forces[3]]]),
            meta=(
                "meta",
                {
                    "index": rec.snapshot_index,
                    "step": O.iter,
                    "time": O.time,
                    "strain": strain,
                    "stage": stage,
                    "stress_yade": list(self.contact_stress()),
                    "boundary": "periodic" if periodic else "walls",
                    "first_grain": first,
                },
            ),
        )
        rec.snapshot_index += 1
        seconds = time.time() - t0
        done = rec.exports.setdefault(stage, {"count": 0, "seconds": 0.0, "contacts": 0})
        done["count"] += 1
        done["seconds"] += seconds
        done["contacts"] += len(rows)
        timings = self.state.run.timings
        timings["export_s"] = timings.get("export_s", 0.0) + seconds
        return name

    def drop_snapshots(self, first=None):
        """Delete the snapshots of index ``first`` on (a resumed run exports them again), or (None) every file
        of the snapshots' folder (a fresh start exports every snapshot anew)."""
        for name in os.listdir(SNAPSHOT_FOLDER):
            if first is None or (name.startswith("snap_") and int(name[5:9]) >= first):
                os.remove(os.path.join(SNAPSHOT_FOLDER, name))
