"""position_filter_node: the position filter (INCORP, PROPES) as a thin node."""
from __future__ import annotations

from avrd_common import msg_convert as mc
from avrd_common import topics as tp
from avrd_common.ros_node import run_standalone
from avrd_msgs.msg import PositionEstimate

from .filter_node import FilterNode
from .stages import make_position_filter


class PositionFilterNode(FilterNode):
    def __init__(self, scenario, context=None) -> None:
        super().__init__(tp.POSITION, scenario, make_position_filter, PositionEstimate, tp.POSITION_ESTIMATE,
                         mc.position_to_msg, context=context)


def main(argv: list[str] | None = None) -> int:
    return run_standalone(PositionFilterNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
