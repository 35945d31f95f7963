"""Random sequential placement of the sampled disks in a loose box (numpy only)."""

import math

import numpy as np


def place_disks(radii, solid_fraction, aspect, rng):
    """Random sequential placement, largest disks first, without overlap.

    Returns the centres (m) and the box (x0, x1, y0, y1) (m).
    """
    area = float(np.sum(np.pi * radii**2))
    box_area = area / solid_fraction
    width = math.sqrt(box_area / aspect)
    height = width * aspect
    order = np.argsort(-radii)
    r_max = float(radii.max())
    cell = 2.0 * r_max
    nx, ny = int(width / cell) + 1, int(height / cell) + 1
    grid = {}
    centres = np.zeros((radii.size, 2))
    for count, i in enumerate(order):
        r = radii[i]
        for _attempt in range(20000):
            x = rng.uniform(r, width - r)
            y = rng.uniform(r, height - r)
            cx, cy = int(x / cell), int(y / cell)
            ok = True
            for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
                for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
                    for j in grid.get((gx, gy), ()):
                        dx = centres[j, 0] - x
                        dy = centres[j, 1] - y
                        if dx * dx + dy * dy < (radii[j] + r) ** 2:
                            ok = False
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                centres[i] = (x, y)
                grid.setdefault((cx, cy), []).append(i)
                break
        else:
            raise RuntimeError(
                "placement: could not place disk %d of %d at solid fraction %.2f; "
                "lower sample.initial_solid_fraction" % (count, radii.size, solid_fraction)
            )
    return centres, (0.0, width, 0.0, height)


def spatial_order(centres):
    """The order of the disks along x (YADE's collider sorts along x first): ids given in it put neighbours
    near each other in memory.  Measured on a seamless tiled cell (BENCHMARKS.md, ``benchmarks.run
    locality``): 1.4-1.5x the shear's particle-step rate at 64,000 disks over a random order, none at
    16,000 or fewer.  Returns the permutation (a stable argsort of the x of ``centres``, m)."""
    return np.argsort(np.asarray(centres)[:, 0], kind="stable")
