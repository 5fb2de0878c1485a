"""Domain leases (issue 12 §2, §4): a lease lasts while any process holding its descriptor lives, and the lock
directory and files are opened safely (private directory, no symlink followed)."""
from __future__ import annotations

import os
import stat
import subprocess
import sys
import time

import pytest

from avrd_bringup import isolation


def test_a_lease_outlives_its_runner_while_a_child_holds_its_descriptor(tmp_path):
    """The runner passes the lease's fd to its node processes: a runner that is gone (here: left the ``with``)
    must not free the domain while a node still runs, and the domain is free once the last one has exited."""
    locks = tmp_path / "locks"
    with isolation.domain_lease(lock_dir=locks) as domain:
        d = int(domain)
        assert isinstance(domain, int) and domain.fd >= 0
        child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"], pass_fds=(domain.fd,))
    try:
        assert d in isolation.held_domains(locks), "the child still holds the lease"
        with isolation.domain_lease(preferred=d, lock_dir=locks) as other:
            assert other != d, "a second run must not get a domain whose nodes still live"
    finally:
        child.kill()
        child.wait()
    deadline = time.monotonic() + 5
    while d in isolation.held_domains(locks) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert d not in isolation.held_domains(locks)
    if not isolation.domain_in_use(d):  # (another process on this machine may have started using it meanwhile)
        with isolation.domain_lease(preferred=d, lock_dir=locks) as again:
            assert again == d


def test_the_lock_directory_is_private_and_per_user():
    assert str(os.getuid()) in isolation.LOCK_DIR.name or "AVRD_DOMAIN_LOCK_DIR" in os.environ
    with isolation.domain_lease():
        st = os.lstat(isolation.LOCK_DIR)
    assert stat.S_ISDIR(st.st_mode) and stat.S_IMODE(st.st_mode) == 0o700 and st.st_uid == os.getuid()


def test_a_too_open_lock_directory_is_made_private(tmp_path):
    locks = tmp_path / "locks"
    locks.mkdir(mode=0o777)
    os.chmod(locks, 0o777)
    with isolation.domain_lease(lock_dir=locks) as domain:
        assert stat.S_IMODE(os.stat(locks).st_mode) == 0o700
        assert stat.S_IMODE(os.stat(locks / f"{domain}.lock").st_mode) == 0o600


def test_a_symlinked_lock_directory_is_refused(tmp_path):
    real = tmp_path / "elsewhere"
    real.mkdir(mode=0o700)
    link = tmp_path / "locks"
    link.symlink_to(real)
    with pytest.raises(isolation.DomainLockError, match="symlink"), isolation.domain_lease(lock_dir=link):
        pass
    assert list(real.iterdir()) == [], "nothing created through the symlink"


@pytest.mark.skipif(os.getuid() != 0, reason="needs root to give the directory to another user")
def test_a_lock_directory_of_another_user_is_refused(tmp_path):
    locks = tmp_path / "locks"
    locks.mkdir(mode=0o700)
    os.chown(locks, 4242, 4242)
    with pytest.raises(isolation.DomainLockError, match="belongs to uid 4242"), isolation.domain_lease(lock_dir=locks):
        pass


def test_a_planted_symlink_lock_file_is_not_followed(tmp_path):
    """``N.lock -> victim``: opening it would create or truncate the victim; it is skipped instead."""
    locks = tmp_path / "locks"
    locks.mkdir(mode=0o700)
    victim = tmp_path / "victim"
    victim.write_text("precious")
    (locks / "5.lock").symlink_to(victim)
    with isolation.domain_lease(preferred=5, lock_dir=locks) as domain:
        assert domain != 5  # skipped, not followed
    assert victim.read_text() == "precious"
    assert (locks / "5.lock").is_symlink()


@pytest.mark.ros  # the profile's path comes from the built workspace (AMENT_PREFIX_PATH)
def test_ros_env_selects_the_loopback_profile():
    env = isolation.ros_env(9)
    profile = env["FASTRTPS_DEFAULT_PROFILES_FILE"]
    assert os.path.isfile(profile) and env["FASTDDS_DEFAULT_PROFILES_FILE"] == profile
    text = open(profile).read()
    assert "<address>127.0.0.1</address>" in text and "<useBuiltinTransports>false</useBuiltinTransports>" in text
    assert env["ROS_DOMAIN_ID"] == "9" and env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert "ROS_LOCALHOST_ONLY" not in env and "ROS_STATIC_PEERS" not in env


def test_a_domain_in_use_without_a_lease_is_skipped(tmp_path):
    """A participant that does not take our locks (an older checkout, another user, a ros2 tool) holds the
    domain's discovery ports; the lease moves on instead of sharing its traffic (a soak run once recorded another
    checkout's nominal run that way)."""
    import socket

    locks = tmp_path / "locks"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as squatter:
        squatter.bind(("0.0.0.0", 7400 + 250 * 97 + 10 + 2 * 3))  # participant 3 of domain 97, every interface
        assert isolation.domain_in_use(97)
        with isolation.domain_lease(preferred=97, lock_dir=locks) as domain:
            assert domain != 97 and not isolation.domain_in_use(domain)
