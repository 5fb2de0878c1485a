"""Rewrite the build-machine paths that the ROS 2 wheels leak into their CMake export files.

The ``ros-jazzy-*`` wheels were built under ``/opt/python/cp311-cp311``; about twenty ``*.cmake`` files
under ``$VIRTUAL_ENV/share`` still name that interpreter's include directory and site-packages, so a
colcon build of an interface package fails to find Python.h and numpy. We point them at this venv.
Idempotent: a second run finds nothing to rewrite. (shared/notes/ros-from-pypi.md, "Quirks".)
"""
from __future__ import annotations

import pathlib
import sys
import sysconfig


def main() -> int:
    venv = pathlib.Path(sys.prefix)
    include = sysconfig.get_paths()["include"]
    site = sysconfig.get_paths()["purelib"]
    tag = f"cp{sys.version_info.major}{sys.version_info.minor}"
    ver = f"python{sys.version_info.major}.{sys.version_info.minor}"
    old_include = f"/opt/python/{tag}-{tag}/include/{ver}"
    old_site = f"/opt/python/{tag}-{tag}/lib/{ver}/site-packages"
    changed = 0
    for path in (venv / "share").rglob("*.cmake"):
        text = path.read_text(errors="surrogateescape")
        new = text.replace(old_include, include).replace(old_site, site)
        if new != text:
            path.write_text(new, errors="surrogateescape")
            changed += 1
    print(f"fixup_ros_wheels: rewrote {changed} cmake file(s) under {venv / 'share'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
