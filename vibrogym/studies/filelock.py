"""One writer per sweep CSV: the lock file ``<csv>.lock`` (:class:`SweepFileLock`).

The lock file holds the owner's pid, host and start time (JSON) and is held with
``flock`` while the owner runs; the owner removes it on exit.  A lock left behind by
a killed process is stale and taken over: its ``flock`` died with the process, and
where ``flock`` is unavailable the lock is stale when its pid is not running on this
host.  Used by :func:`vibrogym.studies.sweep.run_sweep`.
"""
from __future__ import annotations

import json
import os
import socket
import time
import warnings
from pathlib import Path

try:                                   # POSIX advisory locks; elsewhere the pid check alone
    import fcntl
except ImportError:                    # pragma: no cover
    fcntl = None

__all__ = ["SweepFileLock", "SweepFileLocked"]


class SweepFileLocked(ValueError):
    """Another live sweep holds the lock of this CSV (a ``ValueError``: the CLI reports it
    with exit code 2, before anything runs)."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class SweepFileLock:
    """One writer per sweep CSV: the lock file ``<csv>.lock`` holding the owner's pid,
    host and start time, held with ``flock`` while the sweep runs and removed on exit.

    A lock left behind by a crashed or killed sweep is stale and taken over (with a
    warning): its ``flock`` died with the process, and where ``flock`` is unavailable
    the lock counts as stale when its pid is not running on this host.  A live owner
    raises :class:`SweepFileLocked` naming it.
    """

    def __init__(self, csv_path):
        self.csv_path = Path(csv_path)
        self.path = Path(str(csv_path) + ".lock")
        self._fd: int | None = None

    @staticmethod
    def _owner(fd: int) -> dict:
        os.lseek(fd, 0, os.SEEK_SET)
        raw = os.read(fd, 4096)
        try:
            owner = json.loads(raw.decode())
            return owner if isinstance(owner, dict) else {"raw": raw[:80]}
        except (ValueError, UnicodeDecodeError):
            return {"raw": raw[:80]} if raw else {}

    def _busy(self, owner: dict) -> SweepFileLocked:
        who = (f"pid {owner.get('pid')} on {owner.get('host')}, since {owner.get('started')}"
               if "pid" in owner else "an unknown process")
        return SweepFileLocked(
            f"{self.csv_path} is being written by another sweep ({who}; lock file "
            f"{self.path}): wait for it to finish or use another --out. If that process is "
            "gone, delete the lock file.")

    def acquire(self) -> "SweepFileLock":
        host = socket.gethostname()
        for _attempt in range(20):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                flocked = False
                if fcntl is not None:
                    try:
                        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                        flocked = True
                    except BlockingIOError:
                        raise self._busy(self._owner(fd)) from None
                    except OSError:          # no flock on this file system: pid check only
                        pass
                st = os.fstat(fd)
                try:
                    now = os.stat(self.path)
                except FileNotFoundError:
                    now = None
                if now is None or (now.st_dev, now.st_ino) != (st.st_dev, st.st_ino):
                    os.close(fd)             # the owner removed it meanwhile: start again
                    continue
                owner = self._owner(fd)
                if owner:
                    same_host = owner.get("host") == host and isinstance(owner.get("pid"), int)
                    if not flocked and not (same_host and not _pid_alive(owner["pid"])):
                        raise self._busy(owner)
                    warnings.warn(f"taking over the stale lock {self.path} (pid "
                                  f"{owner.get('pid', '?')} on {owner.get('host', '?')} is "
                                  "not running any more)", stacklevel=3)
                me = json.dumps({"pid": os.getpid(), "host": host,
                                 "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")})
                os.ftruncate(fd, 0)
                os.lseek(fd, 0, os.SEEK_SET)
                os.write(fd, me.encode())
                os.fsync(fd)
            except BaseException:
                os.close(fd)
                raise
            self._fd = fd
            return self
        raise SweepFileLocked(f"could not take the lock {self.path}: it keeps changing")

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            st, now = os.fstat(self._fd), os.stat(self.path)
            if (now.st_dev, now.st_ino) == (st.st_dev, st.st_ino):
                os.unlink(self.path)         # before the flock goes, so no one inherits it
        except FileNotFoundError:
            pass
        finally:
            os.close(self._fd)
            self._fd = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()
