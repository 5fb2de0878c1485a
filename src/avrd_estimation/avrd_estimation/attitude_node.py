"""attitude_filter_node: the target-attitude filter (INCRPA, PRPESA) as a thin node (profile phase3 only)."""
from __future__ import annotations

from avrd_common import msg_convert as mc
from avrd_common import topics as tp
from avrd_common.ros_node import run_standalone
from avrd_msgs.msg import AttitudeEstimate

from .filter_node import FilterNode
from .stages import make_attitude_filter


class AttitudeFilterNode(FilterNode):
    def __init__(self, scenario, context=None) -> None:
        super().__init__(tp.ATTITUDE, scenario, make_attitude_filter, AttitudeEstimate, tp.ATTITUDE_ESTIMATE,
                         mc.attitude_to_msg, context=context)


def main(argv: list[str] | None = None) -> int:
    return run_standalone(AttitudeFilterNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
