"""Checkpoints of a run, in its folder: numbered directories, each complete or absent (standard library only).

Layout::

    <run>/checkpoints/<seq>/scene.yade.gz   the scene (O.save): bodies, contacts, engines, iteration, time
    <run>/checkpoints/<seq>/history.npz     the dense series and energies so far (the engine's format)
    <run>/checkpoints/<seq>/state.json      the controller's state, and each file's size and SHA-256

A checkpoint is written under a temporary name and renamed when whole; ``state.json`` is its last file, so a
directory without it, or with a file whose size or hash differs from it, is torn or corrupt and is passed
over for the previous one.  The newest ``KEEP`` are kept.  The engine writes and reads checkpoints; the
host reads them (``granscalp status``) and keeps them when it restarts a run.
"""

import hashlib
import json
import os
import shutil
import time

FOLDER = "checkpoints"
STATE = "state.json"
KEEP = 2


def digest(path):
    """SHA-256 (hex) of a file, read in chunks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def begin(run_dir, seq):
    """An empty temporary directory for checkpoint ``seq``; write its files there, then :func:`commit`."""
    tmp = os.path.join(run_dir, FOLDER, ".tmp%04d" % seq)
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    return tmp


def commit(run_dir, tmp, seq, state):
    """Seal ``tmp`` as checkpoint ``seq`` (files listed with their sizes and hashes); keep the newest KEEP."""
    files = {}
    for name in sorted(os.listdir(tmp)):
        path = os.path.join(tmp, name)
        files[name] = {"size": os.path.getsize(path), "sha256": digest(path)}
    state = dict(state, seq=seq, written=time.time(), files=files)
    with open(os.path.join(tmp, STATE), "w") as fh:
        json.dump(state, fh, default=float)
        fh.flush()
        os.fsync(fh.fileno())
    final = os.path.join(run_dir, FOLDER, "%04d" % seq)
    shutil.rmtree(final, ignore_errors=True)
    os.replace(tmp, final)
    for old in sequence(run_dir)[KEEP:]:
        shutil.rmtree(os.path.join(run_dir, FOLDER, old), ignore_errors=True)
    return final


def sequence(run_dir):
    """Names of the sealed checkpoint directories, newest first."""
    folder = os.path.join(run_dir, FOLDER)
    if not os.path.isdir(folder):
        return []
    return sorted((n for n in os.listdir(folder) if n.isdigit()), reverse=True)


def problem(path, verify=True):
    """Why the checkpoint in ``path`` cannot be used (None if it can): no state, a missing, short or altered file."""
    try:
        with open(os.path.join(path, STATE)) as fh:
            state = json.load(fh)
    except (OSError, ValueError) as exc:
        return "no readable %s (%s)" % (STATE, type(exc).__name__)
    for name, want in state.get("files", {}).items():
        file = os.path.join(path, name)
        if not os.path.isfile(file):
            return "%s is missing" % name
        if os.path.getsize(file) != want["size"]:
            return "%s has %d bytes, %d expected" % (name, os.path.getsize(file), want["size"])
        if verify and digest(file) != want["sha256"]:
            return "%s does not match its SHA-256" % name
    if "scene.yade.gz" not in state.get("files", {}):
        return "it lists no scene"
    return None


def latest(run_dir, verify=True):
    """The newest usable checkpoint: (path, state) or (None, None), and the problems of newer ones."""
    problems = []
    for name in sequence(run_dir):
        path = os.path.join(run_dir, FOLDER, name)
        why = problem(path, verify)
        if why is None:
            with open(os.path.join(path, STATE)) as fh:
                return path, json.load(fh), problems
        problems.append("checkpoint %s: %s" % (name, why))
    return None, None, problems
