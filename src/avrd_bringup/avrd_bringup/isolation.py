"""Each run gets its own ROS domain and loopback-only DDS, so parallel runs never cross-talk and nothing leaves
the machine.

Domains are handed out through lock files (``flock``), so two runs started at the same moment on one
machine — from two shells, a campaign's workers, or pytest-xdist — never share one. IDs 1–101 stay clear
of the ephemeral port range (docs/ros-from-pypi.md: 233+ kills the process).

* **A lease lives as long as any process of its run.** :func:`domain_lease` yields a :class:`DomainLease` (an
  ``int``, the domain ID) whose ``fd`` is the locked file; the runner passes that descriptor to its node
  processes (``pass_fds``), so the lock — which belongs to the open file, not to a process — is held until the
  last of them exits. A runner killed with SIGKILL therefore cannot free a domain whose nodes still publish
  (a later run would record them: two thruster commands per cycle).
* **The lock directory is private.** ``/tmp/avrd-domains-<uid>`` (or ``$AVRD_DOMAIN_LOCK_DIR``), created with
  mode 0700, must be a real directory owned by the user (a symlink or someone else's directory is refused;
  a too-open mode is tightened); the lock files are opened relative to it with ``O_NOFOLLOW`` and must be
  regular files. A predictable ``/tmp`` path followed through a planted symlink could otherwise truncate or
  create a file anywhere the user can write. Not under ``$TMPDIR``: every run on the machine must see the
  same locks, whatever its temporary directory.
* **A domain someone else uses is skipped**, lock or no lock: :func:`domain_in_use` tries to bind the discovery
  ports of the domain's first participants (RTPS: 7400 + 250·domain + 10 + 2·participant); a live participant
  holds them. That catches what the lock files cannot: a run of an older checkout (another lock directory),
  another user's run, a ``ros2`` tool on that domain. (Seen in a soak: a run recorded another checkout's
  nominal run on its domain and "docked" after 242 s instead of 95.)
* **DDS over loopback only**: :func:`ros_env` adds the Fast DDS profile of :mod:`avrd_ros.dds`.
* **Joining a run from outside** (``./avrd run --external NODE``): :func:`join_env` is the part of that environment
  a process the user starts needs — the domain and the profile, nothing of the runner's own (no lease, no parent
  pid) — and :func:`join_line` the ``join: VAR=value ...`` line the runner prints. Its discovery range is
  ``SYSTEM_DEFAULT``, not ``LOCALHOST``: with the profile in charge, discovery is already unicast on 127.0.0.1,
  and ``LOCALHOST`` would make rmw_fastrtps add an any-address locator (sockets on every interface).
"""
from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import pathlib
import shlex
import socket
import stat
from collections.abc import Iterator

LOCK_DIR = pathlib.Path(os.environ.get("AVRD_DOMAIN_LOCK_DIR") or f"/tmp/avrd-domains-{os.getuid()}")
DOMAINS = range(1, 102)
PROBED_PARTICIPANTS = 10
"""Participants whose discovery port :func:`domain_in_use` probes (a run has six)."""


class DomainLockError(RuntimeError):
    """The lock directory or a lock file is not safe to use (symlink, foreign owner, not a regular file)."""


class DomainLease(int):
    """A leased domain ID (use it as an int); ``fd`` is the locked file, to pass to the run's child processes."""

    fd: int

    def __new__(cls, domain: int, fd: int) -> DomainLease:
        obj = super().__new__(cls, domain)
        obj.fd = fd
        return obj


def ros_env(domain: int) -> dict[str, str]:
    """Environment for a node process of this run (and for the runner's own context)."""
    from avrd_ros.dds import REMOVED_VARS, dds_env

    env = {k: v for k, v in os.environ.items() if k not in REMOVED_VARS}  # they would override the profile
    env.update(dds_env())
    env.update(ROS_DOMAIN_ID=str(int(domain)), PYTHONUNBUFFERED="1")
    return env


def join_env(domain: int) -> dict[str, str]:
    """The variables a process started by the user needs to join run ``domain`` (its domain, loopback-only DDS).

    The variables of ``avrd_ros.dds.REMOVED_VARS`` (``ROS_LOCALHOST_ONLY``, static peers, discovery server) must be
    unset in that process: they would override the profile (docs/node-contract.md says so)."""
    from avrd_ros.dds import dds_env

    dds = dds_env()
    first = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION")  # the usual ROS variables first, then the files
    return {"ROS_DOMAIN_ID": str(int(domain)), **{k: dds[k] for k in first if k in dds},
            **{k: v for k, v in dds.items() if k not in first}}


def join_line(domain: int) -> str:
    """``join: ROS_DOMAIN_ID=<id> ...``: :func:`join_env` as shell assignments (``env <the rest> CMD`` runs CMD
    in it)."""
    return "join: " + " ".join(f"{k}={shlex.quote(v)}" for k, v in join_env(domain).items())


def private_lock_dir(path: pathlib.Path | None = None) -> int:
    """Open (creating it 0700 if needed) the lock directory and return its descriptor, after the checks above."""
    path = pathlib.Path(path or LOCK_DIR)
    with contextlib.suppress(FileExistsError):
        os.mkdir(path, 0o700)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC)
    except OSError as exc:
        if exc.errno in (errno.ELOOP, errno.ENOTDIR):
            raise DomainLockError(f"domain lock directory {path} is a symlink or not a directory: refusing to "
                                  "use it (remove it, or set AVRD_DOMAIN_LOCK_DIR)") from None
        raise DomainLockError(f"cannot open the domain lock directory {path}: {exc.strerror}") from None
    st = os.fstat(fd)
    if st.st_uid != os.getuid():
        os.close(fd)
        raise DomainLockError(f"domain lock directory {path} belongs to uid {st.st_uid}, not to you "
                              f"(uid {os.getuid()}): refusing to use it (set AVRD_DOMAIN_LOCK_DIR)")
    if stat.S_IMODE(st.st_mode) != 0o700:
        os.fchmod(fd, 0o700)
    return fd


def domain_in_use(domain: int) -> bool:
    """True if a DDS participant (anyone's) holds one of the domain's first discovery ports on this machine."""
    base = 7400 + 250 * int(domain) + 10
    for participant in range(PROBED_PARTICIPANTS):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                probe.bind(("127.0.0.1", base + 2 * participant))
            except OSError as exc:
                if exc.errno == errno.EADDRINUSE:
                    return True
                raise
    return False


def _open_lock(dir_fd: int, domain: int) -> int:
    fd = os.open(f"{domain}.lock", os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600, dir_fd=dir_fd)
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise DomainLockError(f"{LOCK_DIR}/{domain}.lock is not a regular file")
    return fd


@contextlib.contextmanager
def domain_lease(preferred: int | None = None, lock_dir: pathlib.Path | None = None) -> Iterator[DomainLease]:
    """Hold a domain ID for the duration of a run (and of any process given the lease's ``fd``)."""
    dir_fd = private_lock_dir(lock_dir)
    try:
        order = list(DOMAINS)
        if preferred is not None:
            order = [preferred] + [d for d in order if d != preferred]
        else:  # spread concurrent runs: start from a pid-dependent offset
            k = os.getpid() % len(order)
            order = order[k:] + order[:k]
        for domain in order:
            try:
                fd = _open_lock(dir_fd, domain)
            except OSError as exc:  # O_NOFOLLOW on a planted symlink: ELOOP; skip that domain, say nothing
                if exc.errno == errno.ELOOP:
                    continue
                raise
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                continue
            if domain_in_use(domain):  # not leased, yet in use: by a process that does not take our locks
                os.close(fd)
                continue
            try:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())  # who holds it, for a human (the lock is the flock)
                yield DomainLease(domain, fd)
            finally:
                # no LOCK_UN: that would free the domain for every holder of the open file, child processes
                # included; closing our descriptor frees it only once the last holder is gone
                os.close(fd)
            return
        raise RuntimeError(f"no free ROS domain in {DOMAINS.start}-{DOMAINS.stop - 1} (too many runs at once?)")
    finally:
        os.close(dir_fd)


def held_domains(lock_dir: pathlib.Path | None = None) -> dict[int, str]:
    """Domains whose lock is held right now (by any process), with the pid written in the file: for checks."""
    dir_fd = private_lock_dir(lock_dir)
    held: dict[int, str] = {}
    try:
        for domain in DOMAINS:
            try:
                fd = os.open(f"{domain}.lock", os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC, dir_fd=dir_fd)
            except OSError:  # no such file, or a planted symlink (never followed, never a lease)
                continue
            try:
                fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
                fcntl.flock(fd, fcntl.LOCK_UN)
            except BlockingIOError:
                held[domain] = os.pread(fd, 32, 0).decode(errors="replace").strip()
            finally:
                os.close(fd)
    finally:
        os.close(dir_fd)
    return held
