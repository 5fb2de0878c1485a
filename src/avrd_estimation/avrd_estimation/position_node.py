"""``python -m avrd_estimation.position_node SCENARIO.json DOMAIN``: the position filter node in its own process."""
from avrd_ros.node_base import run_standalone

from .node import PositionFilterNode


def main(argv: list[str] | None = None) -> int:
    return run_standalone(PositionFilterNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
