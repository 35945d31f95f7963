"""The YADE engine: finding a precision build and running one run's engine process.

YADE is run as a Python module under its own interpreter (the launcher's
shebang, Debian's python3), never through the ``yade`` launcher: the launcher
opens a Python console and an XML-RPC server on every interface, the module
opens none.  The host never imports yade.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

from . import yade_scripts
from .errors import EngineError
from .yade_scripts import contract

LAUNCHERS = {"double": "yade", "longdouble": "yade-longdouble", "float128": "yade-float128", "mpfr150": "yade-mpfr150"}
#: Debian's ``yade`` package ships every precision build (there are no separate packages).
PACKAGES = {"double": "yade", "longdouble": "yade", "float128": "yade", "mpfr150": "yade"}
#: The scripts run inside YADE: the tree's top-level ``yade_scripts/``, installed as the package
#: ``granscalp.yade_scripts`` (pyproject's package-dir), so found through that package wherever it is.
SCRIPT_DIR = Path(os.environ.get("GRANSCALP_SCRIPTS", Path(yade_scripts.__file__).resolve().parent))
SCRIPT_NAME = "biaxial.py"
#: Every file the engine runs (copied into each run folder and hashed): the script and the parts it imports.
SCRIPT_FILES = (
    SCRIPT_NAME,
    "sequence.py",
    "controller.py",
    "boundary.py",
    "cell.py",
    "drive.py",
    "absorber.py",
    "growth.py",
    "recorder.py",
    "guards.py",
    "stop_rule.py",
    "checkpointer.py",
    "schedule.py",
    "run_state.py",
    "compaction.py",
    "packing.py",
    "assembly.py",
    "placement.py",
    "report.py",
    "files.py",
    "steady.py",
    "contract.py",
    "checkpoint.py",
    "kinematics.py",
)
#: Scripts run inside YADE that are no run's (shipped, neither copied into run folders nor hashed, so that a change
#: to them leaves every packing's key as it was): the machine probe of ``estimate.probe``.
TOOL_FILES = ("probe.py",)


def script_path() -> Path:
    """The engine script; an EngineError naming the path if the installation lacks it."""
    path = SCRIPT_DIR / SCRIPT_NAME
    if not path.is_file():
        raise EngineError(f"engine script: expected {path} (package data of granscalp), got no such file")
    return path


@functools.cache
def script_hash() -> str:
    """SHA-256 (hex) of the engine's files: part of a packing's key and of each run's provenance."""
    digest = hashlib.sha256(script_path().read_bytes())
    for name in SCRIPT_FILES[1:]:
        digest.update((SCRIPT_DIR / name).read_bytes())
    return digest.hexdigest()


@dataclass(frozen=True)
class Build:
    """A YADE precision build: its interpreter and module folder."""

    name: str
    interpreter: str
    module_path: str
    version: str


@functools.cache
def find_build(name: str = "double") -> Build:
    """Locate the YADE build ``name`` from its Debian launcher script.

    Raises
    ------
    EngineError
        If the launcher or its module folder is missing, with the package to install.
    """
    launcher = shutil.which(LAUNCHERS[name])
    if launcher is None:
        raise EngineError(
            f"engine.build: expected YADE's '{LAUNCHERS[name]}' on PATH, got none; "
            f"install it with: apt-get install -y {PACKAGES[name]}"
        )
    text = Path(launcher).read_text(errors="replace")
    shebang = text.splitlines()[0]
    interpreter = shebang[2:].strip().split()[0] if shebang.startswith("#!") else "/usr/bin/python3"
    match = re.search(r"sys\.path\.insert\(1,\s*'([^']+)'\)", text)
    version = re.search(r"features,version,debugbuild=.*?,'([^']*)'", text)
    if match is None or not Path(match.group(1), "yade", "__init__.py").is_file():
        raise EngineError(f"engine.build: expected YADE modules named in {launcher}, got none found")
    return Build(name, interpreter, match.group(1), version.group(1) if version else "unknown")


def prepare(run_dir: Path, engine_input: dict, build: Build) -> list[str]:
    """Write the script, its data and a ``run.sh`` into ``run_dir``; return the command that runs it.

    ``engine_input`` is everything the engine reads (parameters, diameters,
    scene description, packing); the module path of ``build`` is added.
    """
    run_dir.mkdir(parents=True, exist_ok=True)
    data = json.loads(json.dumps(engine_input))
    data["engine"]["module_path"] = build.module_path
    shutil.copyfile(script_path(), run_dir / SCRIPT_NAME)
    for name in SCRIPT_FILES[1:]:
        shutil.copyfile(SCRIPT_DIR / name, run_dir / name)
    tmp = run_dir / "params.json.tmp"
    tmp.write_text(json.dumps(data, indent=1))
    tmp.replace(run_dir / contract.PARAMS_FILE)
    command = [build.interpreter, SCRIPT_NAME, contract.PARAMS_FILE]
    (run_dir / "run.sh").write_text(
        "#!/bin/sh\n# Reproduces this run by hand (YADE as a module: no console, no server).\n"
        f'cd "$(dirname "$0")" && OMP_NUM_THREADS={int(data["engine"]["threads"])} exec {shlex.join(command)}\n'
    )
    (run_dir / "run.sh").chmod(0o755)
    return command


def engine_env(threads: int) -> dict:
    """The environment of a process run by YADE's interpreter: this one's without the host's Python paths (YADE's
    Python is the system's, not this virtual environment's), with ``threads`` OpenMP threads and no bytecode
    written beside the scripts."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    return env | {"OMP_NUM_THREADS": str(threads), "PYTHONDONTWRITEBYTECODE": "1"}


def run_json(script: Path, args: list[str], threads: int = 1) -> dict:
    """Run ``script`` by YADE's interpreter (double build) with the module path first among its ``args`` and
    ``threads`` OpenMP threads; the JSON it prints last.  An EngineError with its stderr's tail if it fails."""
    build = find_build("double")
    command = [build.interpreter, str(script), build.module_path, *args]
    done = subprocess.run(command, capture_output=True, text=True, env=engine_env(threads))
    if done.returncode != 0:
        raise EngineError(f"{script.name}: expected its JSON, got exit code {done.returncode}: {done.stderr[-300:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def start(run_dir: Path, command: list[str], threads: int) -> subprocess.Popen:
    """Start the engine process in ``run_dir`` with ``threads`` OpenMP threads (``engine.threads``), output to
    ``engine.log``."""
    env = engine_env(threads) | {"GRANSCALP_PARENT_PID": str(os.getpid())}
    log = open(run_dir / contract.LOG_FILE, "wb")
    try:
        return subprocess.Popen(
            command,
            cwd=run_dir,
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
        )
    finally:
        log.close()


def stop(process: subprocess.Popen, grace_s: float = 30.0) -> None:
    """Terminate an engine process group (the engine checkpoints a compaction or shear on SIGTERM), then kill it
    if it lingers."""
    if process.poll() is not None:
        return
    try:
        os.killpg(process.pid, signal.SIGTERM)
        deadline = time.time() + grace_s
        while process.poll() is None and time.time() < deadline:
            time.sleep(0.1)
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    except ProcessLookupError:
        pass


def signal_group(process: subprocess.Popen, signum: int) -> None:
    """Send ``signum`` to an engine's process group (it runs in a session of its own), if it still runs."""
    try:
        os.killpg(process.pid, signum)
    except ProcessLookupError:
        pass


def log_tail(run_dir: Path, lines: int = 8) -> str:
    """The last lines of a run's engine log (empty if none)."""
    path = run_dir / contract.LOG_FILE
    if not path.is_file():
        return ""
    text = path.read_text(errors="replace").splitlines()
    return "\n".join(text[-lines:])


def read_progress(run_dir: Path) -> dict:
    """The engine's latest progress record (stage, step, strain), or {}."""
    try:
        return json.loads((run_dir / contract.PROGRESS_FILE).read_text())
    except (OSError, ValueError):
        return {}
