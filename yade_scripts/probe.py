"""This machine's speed, in a few seconds: a fixed scene (a periodic hexagonal lattice of SIDE x SIDE equal
frictional disks, each touching six, jiggled by seeded random velocities) run for a fixed number of steps, one
thread.  The dry run probes two sizes: 900 disks, which fit a core's cache, and 16,384, which do not (the rate
of a large scene falls where a machine's caches end, and machines of one kind differ there).

Run by YADE's interpreter:  python3 probe.py MODULE_PATH [STEPS [SIDE]]  -> prints JSON {disks, steps, seconds,
cpu_seconds, particle_steps_per_s}; untimed steps first, a fifteenth of STEPS but at least 20.  The rate is per
CPU second of the process, so that other processes sharing the cores change it little (README, "Estimates that
know the machine").  The dry run compares it with the rate its calibration recorded
(``granscalp.estimate.machine_check``): a calibration measured on another machine is told from this one's.
Imports only the standard library and yade.
"""

import json
import math
import random
import sys
import time

sys.path.insert(1, sys.argv[1])
import yade  # noqa: E402
import yade.wrapper as W  # noqa: E402
from yade import utils  # noqa: E402
from yade.minieigenHP import Vector3  # noqa: E402

#: Disks per row and rows (even, so that the lattice is periodic), radius (m), steps (timed), untimed steps.
SIDE, RADIUS, STEPS, WARMUP = 30, 0.01, 3000, 20


def build(side):
    """The lattice of ``side`` x ``side`` disks in its periodic cell, with its engines and a stable time step."""
    O = yade.Omega()  # noqa: E741  (YADE's own name)
    pitch = 2.0 * RADIUS * 0.999  # a slight overlap: every neighbour in contact from the first step
    row = pitch * math.sqrt(3.0) / 2.0
    O.periodic = True
    O.cell.setBox(side * pitch, side * row, 20.0 * RADIUS)
    mat = O.materials.append(W.FrictMat(young=1.0e8, poisson=0.5, frictionAngle=math.atan(0.4), density=2600.0))
    rng = random.Random(1)
    bodies = []
    for j in range(side):
        for i in range(side):
            b = utils.sphere(Vector3((i + 0.5 * (j % 2)) * pitch, j * row, 0.0), RADIUS, material=mat)
            b.state.blockedDOFs = "zXY"
            b.state.vel = Vector3(rng.gauss(0.0, 0.01), rng.gauss(0.0, 0.01), 0.0)
            bodies.append(b)
    O.bodies.append(bodies)
    O.engines = [
        W.ForceResetter(),
        W.InsertionSortCollider([W.Bo1_Sphere_Aabb()], verletDist=0.1 * RADIUS),
        W.InteractionLoop(
            [W.Ig2_Sphere_Sphere_ScGeom()],
            [W.Ip2_FrictMat_FrictMat_FrictPhys()],
            [W.Law2_ScGeom_FrictPhys_CundallStrack()],
        ),
        W.NewtonIntegrator(damping=0.0),
    ]
    O.dt = 0.3 * utils.PWaveTimeStep()
    return O


def main():
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else STEPS
    side = int(sys.argv[3]) if len(sys.argv) > 3 else SIDE
    if side < 2 or side % 2:
        raise SystemExit(f"probe: expected an even SIDE >= 2 (a periodic lattice), got {side}")
    O = build(side)  # noqa: E741
    O.run(max(WARMUP, steps // 15), True)  # contacts detected, caches warm
    t0, c0 = time.time(), time.process_time()
    O.run(steps, True)
    wall, cpu = time.time() - t0, time.process_time() - c0
    disks = side * side
    rate = disks * steps / cpu
    print(json.dumps(dict(disks=disks, steps=steps, seconds=wall, cpu_seconds=cpu, particle_steps_per_s=rate)))


if __name__ == "__main__":
    main()
