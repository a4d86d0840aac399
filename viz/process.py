"""What the viewers' server processes share: they die with the process that started them.

A server is started in its own session (Ctrl-C in the terminal goes to the command, which stops
it cleanly); a ``kill -9`` of the command would leave it serving. On Linux the child asks the
kernel for SIGTERM when its parent dies (``prctl(PR_SET_PDEATHSIG)``), set between fork and exec,
so it holds for native servers (Rerun's) too; elsewhere nothing is set.
"""

from __future__ import annotations

import os
import signal
import sys

PR_SET_PDEATHSIG = 1


def die_with_parent():
    """A ``preexec_fn`` for ``subprocess.Popen``: the child gets SIGTERM when its parent dies."""
    if not sys.platform.startswith("linux"):
        return None
    parent = os.getpid()

    def preexec():
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != parent:          # the parent died before the request took hold
            os.kill(os.getpid(), signal.SIGTERM)

    return preexec
