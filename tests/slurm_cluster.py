"""A real single-node Slurm cluster on this machine's loopback, for the tests.

munged, slurmctld and slurmd are started in a private folder (their config,
key, sockets, state and logs all live there) and stopped by PID, jobs first.
Nothing under /etc is changed; clients find the cluster through SLURM_CONF.
"""

from __future__ import annotations

import os
import pwd
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

CONF = """\
ClusterName=granscalp-test
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket={munge_socket},cred_expire=10
CredType=cred/munge
CommunicationParameters=NoInAddrAny
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
StateSaveLocation={root}/state
SlurmdSpoolDir={root}/spool
SlurmctldPidFile={root}/slurmctld.pid
SlurmdPidFile={root}/slurmd.pid
SlurmctldLogFile={root}/slurmctld.log
SlurmdLogFile={root}/slurmd.log
SlurmctldPort={ctld_port}
SlurmdPort={d_port}
JobCompType=jobcomp/filetxt
JobCompLoc={root}/jobcomp.txt
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
MinJobAge=3600
NodeName=localhost NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={memory_mb} State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
"""

NEEDED = ("munged", "slurmctld", "slurmd", "sbatch", "squeue", "sinfo", "scancel")


def available() -> str | None:
    """None if every Slurm and munge program is installed, else the first one missing."""
    for name in NEEDED:
        if shutil.which(name) is None and not Path("/usr/sbin", name).exists():
            return name
    return None


def free_ports(count: int) -> list[int]:
    """``count`` TCP ports free on the loopback now (the kernel's choice): two clusters on one machine (two
    test sessions, or two pytest-xdist workers) never share a port."""
    sockets = []
    try:
        for _ in range(count):
            s = socket.socket()
            s.bind(("127.0.0.1", 0))
            sockets.append(s)
        return [s.getsockname()[1] for s in sockets]
    finally:
        for s in sockets:
            s.close()


def _sbin(name: str) -> str:
    return shutil.which(name) or f"/usr/sbin/{name}"


class LocalSlurm:
    """Start with :meth:`start`, stop with :meth:`stop`; ``env`` holds SLURM_CONF for clients."""

    def __init__(self, root: Path, ctld_port: int | None = None, d_port: int | None = None) -> None:
        self.root = Path(root)
        free = free_ports(2)
        self.ports = (ctld_port or free[0], d_port or free[1])
        self.processes: list[subprocess.Popen] = []
        self.munged_pid: int | None = None
        self.conf = self.root / "slurm.conf"
        self.env = dict(os.environ, SLURM_CONF=str(self.conf))

    def _munge(self) -> Path:
        munge = pwd.getpwnam("munge")
        public, private = self.root / "munge", self.root / "munge" / "priv"
        private.mkdir(parents=True)
        for folder, mode in ((public, 0o755), (private, 0o700)):
            os.chown(folder, munge.pw_uid, munge.pw_gid)
            folder.chmod(mode)
        key = private / "munge.key"
        key.write_bytes(os.urandom(1024))
        os.chown(key, munge.pw_uid, munge.pw_gid)
        key.chmod(0o400)
        socket = public / "munge.socket"
        subprocess.run(
            [
                "setpriv",
                f"--reuid={munge.pw_uid}",
                f"--regid={munge.pw_gid}",
                "--clear-groups",
                _sbin("munged"),
                f"--key-file={key}",
                f"--socket={socket}",
                f"--pid-file={private / 'munged.pid'}",
                f"--log-file={private / 'munged.log'}",
                f"--seed-file={private / 'munged.seed'}",
            ],
            check=True,
        )
        self.munged_pid = int((private / "munged.pid").read_text())
        return socket

    def start(self, timeout_s: float = 120.0) -> LocalSlurm:
        self.root.mkdir(parents=True, exist_ok=True)
        (self.root / "state").mkdir()
        (self.root / "spool").mkdir()
        socket = self._munge()
        meminfo = Path("/proc/meminfo").read_text().splitlines()
        memory_kb = int(next(line.split()[1] for line in meminfo if line.startswith("MemTotal")))
        self.conf.write_text(
            CONF.format(
                root=self.root,
                munge_socket=socket,
                ctld_port=self.ports[0],
                d_port=self.ports[1],
                cpus=os.cpu_count(),
                memory_mb=int(memory_kb / 1024 * 0.9),
            )
        )
        for command in (
            [_sbin("slurmctld"), "-D", "-i", "-f", str(self.conf)],
            [_sbin("slurmd"), "-D", "-N", "localhost", "-f", str(self.conf)],
        ):
            log = open(self.root / (Path(command[0]).name + ".out"), "wb")
            self.processes.append(subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=self.env))
            log.close()
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            out = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True, env=self.env)
            if out.stdout.strip() == "idle":
                return self
            time.sleep(0.5)
        self.stop()
        raise RuntimeError(f"local Slurm did not come up in {timeout_s} s; logs in {self.root}")

    def idle(self) -> bool:
        """No job of this cluster is pending or running."""
        out = subprocess.run(["squeue", "-h", "-o", "%i"], capture_output=True, text=True, env=self.env)
        return out.returncode == 0 and not out.stdout.strip()

    def wait_idle(self, timeout_s: float) -> bool:
        """Wait until no job of this cluster is pending or running."""
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            if self.idle():
                return True
            time.sleep(1.0)
        return False

    def stop(self) -> None:
        subprocess.run(["scancel", "--full", "-u", "root"], capture_output=True, env=self.env, check=False)
        time.sleep(0.5)
        for process in reversed(self.processes):
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
                try:
                    process.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()
        self.processes.clear()
        if self.munged_pid:
            try:
                os.kill(self.munged_pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            self.munged_pid = None
