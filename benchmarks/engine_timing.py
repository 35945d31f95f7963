"""YADE's timer for the benchmarks' YADE-side scripts (``bare_shear.py``, ``tiled_cell.py``; standard library
only): each engine's ``execTime`` (ns, the same as ``timingInfo.nsec``) summed by class name."""


def start(omega, timing):
    """Switch YADE's timer on (``timing``) or off and zero every engine's counters."""
    omega.timingEnabled = timing
    for e in omega.engines:
        e.execTime, e.execCount = 0, 0


def nanoseconds(omega):
    """Class name -> nanoseconds its engines spent since :func:`start`."""
    nsec = {}
    for e in omega.engines:
        name = type(e).__name__
        nsec[name] = nsec.get(name, 0) + int(e.execTime)
    return nsec
