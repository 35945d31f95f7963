"""A bare YADE shear on a run's saved packing: the same engines, walls driven as granscalp drives them, and a
controller that only sets the lateral forces (no guards, no series, no exports, no progress).

Run by YADE's interpreter:  python3 bare_shear.py MODULE_PATH RUN_DIR STEPS [timing]  -> prints JSON
{steps, seconds, threads}.  The baseline of ``benchmarks.run overhead``.  With ``timing``, YADE's timer is on
(``O.timingEnabled``: it costs time itself, so such a run is only for the shares) and the JSON adds each engine's
nanoseconds (``execTime``, the same as ``timingInfo.nsec``) and its share of their sum, by class name.  The
threads are OpenMP's (OMP_NUM_THREADS).
"""

import json
import math
import sys
import time

sys.path.insert(1, sys.argv[1])
import engine_timing  # noqa: E402  (beside this script)
import yade  # noqa: E402
from yade.minieigenHP import Vector3  # noqa: E402

O = yade.Omega()  # noqa: E741  (YADE's own name)
run_dir, steps = sys.argv[2], int(sys.argv[3])
timing = len(sys.argv) > 4 and sys.argv[4] == "timing"
params = json.load(open(run_dir + "/params.json"))
info = json.load(open(run_dir + "/engine.json"))
O.load(params["packing"]["path"])
if info.get("contacts_redetected"):
    O.interactions.clear()
mu = float(params["material"]["friction"])
O.materials[0].frictionAngle = math.atan(mu)
p, t = float(params["loading"]["confining_pressure"]), float(params["sample"]["thickness"])
walls = dict((e.ids[0], e) for e in O.engines if type(e).__name__ == "ForceEngine")
LEFT, RIGHT, BOTTOM, TOP = 0, 1, 2, 3


def control():
    fx = p * t * (O.bodies[TOP].state.pos[1] - O.bodies[BOTTOM].state.pos[1])
    walls[LEFT].force = Vector3(fx, 0, 0)
    walls[RIGHT].force = Vector3(-fx, 0, 0)


for e in O.engines:
    if type(e).__name__ == "PyRunner":
        e.command = "control()"
height = O.bodies[TOP].state.pos[1] - O.bodies[BOTTOM].state.pos[1]
for wid, dofs in ((LEFT, "yzXYZ"), (RIGHT, "yzXYZ")):
    O.bodies[wid].state.blockedDOFs = dofs
for wid, sign in ((BOTTOM, 1.0), (TOP, -1.0)):
    walls[wid].force = Vector3(0, 0, 0)
    O.bodies[wid].state.blockedDOFs = "xyzXYZ"
    O.bodies[wid].state.vel = Vector3(0, sign * 0.5 * info["strain_rate"] * height, 0)
control()
engine_timing.start(O, timing)
t0 = time.time()
O.run(steps, True)
result = {"steps": steps, "seconds": time.time() - t0, "threads": O.numThreads}
if timing:
    nsec = engine_timing.nanoseconds(O)
    total = float(sum(nsec.values()))
    result.update(nsec=nsec, share=dict((k, v / total) for k, v in nsec.items()))
print(json.dumps(result))
