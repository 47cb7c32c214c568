"""Whether the process a lock or lease names (host, pid) still runs.

Compile locks, build folders and the database lease record their holder as the host
name and pid. On the same host a holder that no longer runs is known dead at once
(``os.kill(pid, 0)``; a zombie counts as dead); on another host nothing can be known,
so callers fall back to their age rules. The pid may have been reused by a later
process: that only delays a takeover until the age rule applies, it never takes a
live holder's place.
"""

from __future__ import annotations

import os
import socket


def this_host() -> str:
    """The host name locks and leases record."""
    return socket.gethostname()


def pid_running(pid: int) -> bool:
    """Whether ``pid`` names a running (not zombie) process of this host."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # it runs, under another user
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True  # no /proc (not Linux): kill(0) is all there is


def holder_gone(host: str | None, pid: int | None) -> bool:
    """True when (host, pid) is a process of this host that no longer runs."""
    return host == this_host() and pid is not None and not pid_running(int(pid))


def owner_line() -> str:
    """``<pid> <host>``: what a lock or build folder records about its holder."""
    return f"{os.getpid()} {this_host()}\n"


def owner_gone(text: str) -> bool:
    """Whether an ``owner_line`` names a process of this host that no longer runs."""
    pid_text, _, host = text.strip().partition(" ")
    try:
        return holder_gone(host, int(pid_text))
    except ValueError:
        return False
