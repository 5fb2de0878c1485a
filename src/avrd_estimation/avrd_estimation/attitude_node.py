"""``python -m avrd_estimation.attitude_node SCENARIO.json DOMAIN``: the attitude filter node in its own process."""
from avrd_ros.node_base import run_standalone

from .node import AttitudeFilterNode


def main(argv: list[str] | None = None) -> int:
    return run_standalone(AttitudeFilterNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
