"""The project's topics in the root namespace ('/rgf/pressure', ...): the names the nodes use
there and the names a bag recorded there holds (the constants in nodes/common.py are relative)."""

from residual_estimator_ros.nodes import common
from residual_estimator_ros.nodes.common import qualify

PRESSURE = qualify(common.PRESSURE)
AVERAGES = qualify(common.AVERAGES)
WINDOW = qualify(common.WINDOW)
ESTIMATE = qualify(common.ESTIMATE)
REALTIME = qualify(common.REALTIME)
DIAGNOSTICS = qualify(common.DIAGNOSTICS)
