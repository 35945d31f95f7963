"""The compacted packing: loaded when a run of equal preparation made it, else made and saved (YADE).

Both paths continue from the saved files (scene, compacted snapshot, preparation history), so a reused
packing gives the same bits as a fresh one.  An flock serializes runs sharing a packing.
"""

import fcntl
import json
import math
import os
import shutil

import yade
from files import write_json_atomic

O = yade.Omega()
#: The grains' material id (the first material of a built or loaded scene).
GRAIN_MATERIAL = 0


class Packing:
    """Makes or loads the compacted packing of a stage sequence.

    Parameters
    ----------
    seq : sequence.Biaxial
        The stage sequence (build, deposition, compaction, recorder, run record).
    """

    def __init__(self, seq):
        self.seq = seq
        self.spec = seq.p["packing"]

    def prepare(self, resumed=False):
        """Make (or load) the packing, then switch every contact to the shearing friction.

        ``resumed``: a checkpoint's compaction is loaded; it goes on, unless the packing was made meanwhile.
        """
        seq, path = self.seq, self.spec["path"]
        stem = path[: -len(".yade.gz")]
        snapshot0 = seq.recorder.snapshot_path(0)
        if self.spec["reuse"]:
            os.makedirs(os.path.dirname(path), exist_ok=True)
            lock = open(path + ".lock", "w")
            fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if self.spec["reuse"] and os.path.exists(path):
                seq.run.packing_source = "reused"
            else:
                seq.run.packing_source = "made"
                if not resumed:
                    seq.build()
                    seq.deposit()
                seq.compaction.run(resumed)
                # The compacted state's snapshot and the preparation's history belong to the packing.
                seq.recorder.export_snapshot(seq.stage, 0.0, seq.run.last_wall_forces)
                os.replace(snapshot0, stem + ".snap.npz")
                seq.recorder.write_history(stem + ".history.npz")
                tmp = stem + ".tmp%d.yade.gz" % os.getpid()
                O.save(tmp)
                write_json_atomic(stem + ".json", seq.run.prep_info)
                os.replace(tmp, path)
        finally:
            if self.spec["reuse"]:
                fcntl.flock(lock, fcntl.LOCK_UN)
                lock.close()
        shutil.copyfile(stem + ".snap.npz", snapshot0)
        seq.state.recorder.snapshot_index = 1
        seq.recorder.read_history(stem + ".history.npz")
        O.load(path)
        seq.run.prep_info = json.load(open(stem + ".json"))
        seq.install_engines()
        if seq.redetect:
            # Contacts read back by O.load make every later step slower; detected afresh by the collider in
            # the first step, shear steps run 1.2x faster at 4,000 and 10,000 disks (benchmarks.run reload).  Only
            # where a contact holds no history: frictionless compaction, no 6D law (no tangential force,
            # no bond; the normal force follows from the overlap each step).
            O.interactions.clear()
        self.shearing_friction()

    def shearing_friction(self):
        """Switch to the shearing friction for every contact, old and new (walls: at most the wall friction)."""
        mu = float(self.seq.p["material"]["friction"])
        mu_wall = float(self.seq.p["effects"]["wall_friction"])
        first = self.seq.boundary.first_grain
        O.materials[GRAIN_MATERIAL].frictionAngle = math.atan(mu)
        for i in O.interactions:
            if i.isReal:
                i.phys.tangensOfFrictionAngle = mu if (i.id1 >= first and i.id2 >= first) else min(mu, mu_wall)
