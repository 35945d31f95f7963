"""Biaxial test of 2D frictional disks, run inside YADE's own Python.

Usage (by the host, from the run folder)::

    /usr/bin/python3 biaxial.py params.json

``params.json`` holds every parameter as data (see ``granscalp.scene``), every
value resolved by the host; this script never evaluates strings from it.  It
imports only what YADE's Python has: the standard library, numpy and yade, and
its own parts, copied beside it into the run folder (``granscalp.engine.SCRIPT_FILES``).
YADE is imported as a module, so no Python console and no XML-RPC server are
opened.  Nothing runs at import: :func:`main` runs the stages.

Parts
-----
- ``sequence``: the stage sequence and the controller YADE calls (``SCENE.control()``);
- ``boundary``: the walls and their control; ``drive``: the shear's start and absorbing walls (where asked);
  ``recorder``: dense series, energy, snapshots;
- ``guards``: numerical soundness (every stage, periodically and at its end); ``stop_rule``: when the
  shear stops; ``checkpointer``: checkpoints; ``schedule``: the periodic tasks; ``run_state``: what a
  checkpoint saves, one object;
- ``compaction``, ``packing`` (made or reused), ``assembly`` (the scene from its description),
  ``placement``, ``report`` (``engine.json``), ``files``, and the contract with the host (``contract``).

Stages
------
1. Random non-overlapping placement of the sampled disks in a loose box, then
   (``compaction.deposition_steps`` > 0) a deposition: walls fixed, grains free.
2. Isotropic compaction: the four walls are force-controlled at the confining
   pressure until the wall stresses match it and the packing is at rest.
3. Biaxial shear: top and bottom walls move at +-v/2 (constant axial strain
   rate from the inertial number); lateral walls stay force-controlled.

Outputs (in the current folder), every file written under a temporary name
and renamed:

- ``progress.json``: stage, step, axial strain (read by the host's display);
- ``snapshots/snap_NNNN.npz``: contacts, bodies and walls at one instant;
- ``history.npz``: the dense series of every stage (``HISTORY_COLUMNS``), with the
  count of each periodic task's runs per stage in its meta;
- ``engine.json``: YADE version and precision, OpenMP threads, step counts, timings, what each stage
  exported (count, seconds, contacts), this process's peak resident memory.
"""

import ctypes
import json
import os
import signal
import sys
import types

#: The stage sequence whose ``control`` the scene's PyRunner calls (its command is ``SCENE.control()``,
#: run in this module's namespace).
SCENE = None


def die_with_parent():
    """Ask Linux to kill this process when the process that started it dies (no orphan engines)."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:
        pass
    parent = os.environ.get("GRANSCALP_PARENT_PID")
    if parent and int(parent) != os.getppid():
        sys.exit("engine: the process that started this run is gone; not running")


def without_console():
    """Let YADE start without importing IPython.  ``yade.runtime`` imports it only to read its version number, for
    the launcher's console, which this engine never opens; the import is about half of YADE's start-up (measured:
    ``import yade`` 2.3-3.4 s with it, 1.5-1.7 s without).  The version is read from IPython's package metadata,
    so YADE sees the same number.  Where the metadata is missing, YADE imports IPython as before."""
    if "IPython" in sys.modules:
        return
    try:
        from importlib import metadata

        version = metadata.version("ipython")
    except Exception:
        return
    stub = types.ModuleType("IPython", "IPython's version only (biaxial.without_console): no console here.")
    stub.__version__ = version
    sys.modules["IPython"] = stub


def main(argv=None):
    """Run the biaxial test of ``params.json`` (``argv[1]``) in the current folder: resume from a checkpoint
    or prepare the packing, then shear, then write what the engine did."""
    global SCENE
    argv = sys.argv if argv is None else argv
    die_with_parent()
    with open(argv[1]) as fh:
        params = json.load(fh)
    import contract  # standard library only (beside this script)

    if sorted(params) != sorted(contract.ENGINE_INPUT_KEYS):
        sys.exit("engine: %s: expected keys %s, got %s" % (argv[1], contract.ENGINE_INPUT_KEYS, tuple(params)))
    sys.path.insert(1, params["engine"]["module_path"])
    without_console()
    import sequence  # after the path: it imports yade

    SCENE = sequence.Biaxial(params)
    resumed = SCENE.resume()
    if resumed != "shear":
        SCENE.packing.prepare(resumed=resumed == "compaction")
        SCENE.start_shear()
    SCENE.run_shear()
    SCENE.finish()


if __name__ == "__main__":
    main()
