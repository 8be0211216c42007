"""Inverse kinematics in a child process, so that a long solve never holds the caller's GIL (no ROS).

The simulator's step loop and the IK service share one Python process: a pure-Python solve in a
service thread takes the GIL from the loop every few milliseconds and slows the simulation. An
:class:`IKProcess` runs :meth:`Kinematics.ik` in a child Python (``python -m eyeinhand.sim.ik_process``)
instead; the calling thread waits on a socket, without the GIL. One solve at a time; calls from several
threads queue per pose.

    solver = IKProcess(kinematics)
    result = solver.ik(position, quaternion, current=q, budget_s=0.2)   # an IKResult
    solver.close()

The child exits when its socket closes (the parent closed it or died) and ignores SIGINT (a Ctrl-C in
the terminal reaches the whole process group; the parent decides).
"""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
from multiprocessing.connection import Connection

from eyeinhand.errors import InputError
from eyeinhand.sim.kinematics import IKResult, Kinematics


class IKProcess:
    """:meth:`Kinematics.ik` of ``kinematics`` answered by a child process."""

    def __init__(self, kinematics: Kinematics):
        mine, theirs = socket.socketpair()
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
        self.process = subprocess.Popen([sys.executable, "-m", "eyeinhand.sim.ik_process", str(theirs.fileno())],
                                        pass_fds=[theirs.fileno()], env=env)
        theirs.close()
        self._conn = Connection(mine.detach())
        self._lock = threading.Lock()
        self._conn.send(kinematics)

    def ik(self, *args, **kwargs) -> IKResult:
        """:meth:`Kinematics.ik` with these arguments; InputError when the child is gone."""
        with self._lock:
            try:
                self._conn.send((args, kwargs))
                return self._conn.recv()
            except (EOFError, OSError) as err:
                raise InputError(f"the IK process is gone ({type(err).__name__}, exit code "
                                 f"{self.process.poll()})") from None

    def close(self) -> None:
        """Stop the child (it exits when its socket closes)."""
        self._conn.close()
        try:
            self.process.wait(2.0)
        except subprocess.TimeoutExpired:
            self.process.terminate()
            self.process.wait(2.0)


def serve(fd: int) -> None:
    """The child: the first message is the Kinematics, then one (args, kwargs) -> IKResult per message."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    conn = Connection(fd)
    try:
        kinematics = conn.recv()
        while True:
            args, kwargs = conn.recv()
            conn.send(kinematics.ik(*args, **kwargs))
    except (EOFError, OSError):
        return


if __name__ == "__main__":
    serve(int(sys.argv[1]))
