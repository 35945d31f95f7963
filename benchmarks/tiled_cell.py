"""A periodic packing tiled T x T into one seamless cell, its grains given ids in random order or along x
(``placement.spatial_order``, the engine's), then sheared at a constant rate by the cell's velocity gradient.

Run by YADE's interpreter:  python3 tiled_cell.py MODULE_PATH SCRIPT_DIR PACKING TILES ORDER STEPS RATE [timing]
-> prints JSON {n, order, steps, seconds, contacts, interactions, collider_runs, threads}; with ``timing``, YADE's
timer is on (``O.timingEnabled``, which costs time itself) and the JSON adds each engine's nanoseconds
(``execTime``) by class name (``engine_timing``, as ``bare_shear.py``).  The scene is the
packing's own (its engines and materials; its controller switched off), so only the number of grains and their
order in memory change between rows: the probe of ``benchmarks.run locality``.  A tiled cell is in equilibrium
as its tile is (a walled packing tiled is not: its flat seams hold no contact and spring open).
"""

import json
import math
import sys
import time

sys.path.insert(1, sys.argv[1])
sys.path.insert(1, sys.argv[2])
import engine_timing  # noqa: E402  (beside this script)
import numpy as np  # noqa: E402
import yade  # noqa: E402
from placement import spatial_order  # noqa: E402
from yade import utils  # noqa: E402
from yade.minieigenHP import Matrix3, Vector3  # noqa: E402

O = yade.Omega()  # noqa: E741  (YADE's own name)
packing, tiles, order = sys.argv[3], int(sys.argv[4]), sys.argv[5]
steps, rate = int(sys.argv[6]), float(sys.argv[7])
timing = len(sys.argv) > 8 and sys.argv[8] == "timing"
O.load(packing)
if not O.periodic:
    sys.exit(f"tiled_cell: {packing} is not a periodic packing")
engines, materials, dt = list(O.engines), list(O.materials), O.dt
width, height, depth = (float(O.cell.hSize[i, i]) for i in range(3))
grains = list(O.bodies)
centres = np.array([[b.state.pos[0] % width, b.state.pos[1] % height] for b in grains])
radii = np.array([b.shape.radius for b in grains])
mass = np.array([[b.state.mass, b.state.inertia[0]] for b in grains])
shifts = [(i * width, j * height) for i in range(tiles) for j in range(tiles)]
centres = np.concatenate([centres + s for s in shifts])
radii, mass = np.tile(radii, tiles * tiles), np.tile(mass, (tiles * tiles, 1))
ids = np.random.default_rng(7).permutation(radii.size) if order == "random" else spatial_order(centres)
O.reset()
for m in materials:
    O.materials.append(m)
O.periodic = True
O.cell.setBox(tiles * width, tiles * height, depth)
bodies = []
for (x, y), r, (m, inertia) in zip(centres[ids], radii[ids], mass[ids]):
    b = utils.sphere(Vector3(float(x), float(y), 0.0), float(r), material=materials[0])
    b.state.mass, b.state.inertia, b.state.blockedDOFs, b.mask = m, Vector3(inertia, inertia, inertia), "zXY", 5
    bodies.append(b)
O.bodies.append(bodies)
O.engines = engines
for e in O.engines:
    if type(e).__name__ == "PyRunner":
        e.dead = True
O.dt = dt
O.cell.velGrad = Matrix3(rate, 0, 0, 0, -rate, 0, 0, 0, 0)
O.run(300, True)  # contacts detected, the start's transient past
collider = [e for e in O.engines if type(e).__name__ == "InsertionSortCollider"][0]
runs0 = collider.numAction
engine_timing.start(O, timing)
t0 = time.time()
O.run(steps, True)
seconds = time.time() - t0
if not (math.isfinite(O.dt) and math.isfinite(utils.kineticEnergy())):
    sys.exit("tiled_cell: the tiled cell blew up")
result = dict(n=int(radii.size), order=order, steps=steps, seconds=seconds, contacts=O.interactions.countReal())
result.update(interactions=len(O.interactions), collider_runs=collider.numAction - runs0, threads=O.numThreads)
if timing:
    result["nsec"] = engine_timing.nanoseconds(O)
print(json.dumps(result))
