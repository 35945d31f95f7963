"""The checkpointer: when to checkpoint, and writing and reading checkpoints (YADE).

A checkpoint is the scene (``O.save``), the dense series (the recorder's ``history.npz``) and the engine's
state (``run_state.EngineState``, serialised whole), sealed by ``checkpoint.commit``.  It is due every
``checkpoint.minutes`` of a compaction or shear, or at once on SIGTERM or SIGUSR1 (a scheduler's warning).
"""

import os
import shutil
import signal
import sys
import time

import checkpoint
from contract import HISTORY_FILE

#: Stages a run checkpoints in (periodically and on a signal) and resumes from; deposition, fixed and short, is
#: run again.
CHECKPOINTED_STAGES = ("compaction", "shear")
#: The scene's file in a checkpoint.
SCENE_FILE = "scene.yade.gz"


class Checkpointer:
    """Checkpoints of one run, in the current folder.

    Parameters
    ----------
    state : run_state.EngineState
        What a checkpoint saves beside the scene and the series (``checkpoint_s`` counted in its timings).
    omega : yade.wrapper.Omega
        The scene.
    recorder : recorder.Recorder
        Writes and reads the dense series.
    minutes : float or None
        Minutes between periodic checkpoints (None: only on a signal).
    """

    def __init__(self, state, omega, recorder, minutes):
        self.state = state
        self.O = omega
        self.recorder = recorder
        self.period_s = 60.0 * float(minutes) if minutes else None
        self.last = time.time()
        self.seq = 0
        self.elapsed_before = 0.0  # engine seconds spent before the checkpoint this process resumed from
        self.signalled = None
        for signum in (signal.SIGTERM, signal.SIGUSR1):
            signal.signal(signum, self.on_signal)

    def on_signal(self, signum, frame):
        """SIGTERM or SIGUSR1: checkpoint at the controller's next call, then stop."""
        self.signalled = signum

    def due(self, stage):
        """Why a checkpoint is due now ("signal" or "periodic"), or None."""
        if self.signalled is not None:
            return "signal"
        if stage in CHECKPOINTED_STAGES and self.period_s and time.time() - self.last >= self.period_s:
            return "periodic"
        return None

    def write(self, reason, strain, elapsed):
        """Save the scene, the series and the state as the next checkpoint (atomic; the newest two kept).

        Parameters
        ----------
        reason : str
            "signal" or "periodic".
        strain : float
            Axial strain now (for the host's display).
        elapsed : float
            Engine seconds over every process so far.
        """
        t0 = time.time()
        seq = self.seq + 1
        tmp = checkpoint.begin(".", seq)
        self.O.save(os.path.join(tmp, SCENE_FILE))
        self.recorder.write_history(os.path.join(tmp, HISTORY_FILE))
        saved = self.state.to_dict()
        saved.update(reason=reason, step=self.O.iter, strain=strain, elapsed_s=elapsed)
        checkpoint.commit(".", tmp, seq, saved)
        self.seq = seq
        self.last = time.time()
        timings = self.state.run.timings
        timings["checkpoint_s"] = timings.get("checkpoint_s", 0.0) + time.time() - t0

    def load(self):
        """Load the newest usable checkpoint (scene, series and state); False, with its folder removed, if
        there is none.  A checkpoint another engine version wrote (a field missing) is passed over."""
        path, saved, problems = checkpoint.latest(".")
        if path is not None and self.state.missing(saved):
            # Written by another version of this script: its controller state is not this one's.
            problems.append("checkpoint %04d: written by another engine version" % saved["seq"])
            path = None
        for text in problems:
            sys.stderr.write("engine: %s; passed over\n" % text)
        if path is None:
            if problems:
                sys.stderr.write("engine: no usable checkpoint; starting the run again\n")
            shutil.rmtree(checkpoint.FOLDER, ignore_errors=True)
            return False
        self.O.load(os.path.join(path, SCENE_FILE))
        self.recorder.read_history(os.path.join(path, HISTORY_FILE))
        self.state.load(saved)
        self.seq = int(saved["seq"])
        self.elapsed_before = float(saved["elapsed_s"])
        return True
