"""The small grid of the distributed-sweep tests (24 points)."""

from residual_estimator_ros.rtmodel.grid import MapGrid

GRID = MapGrid(rpm=[1000, 2000], intake_phase_deg=[0, 20, 40], exhaust_phase_deg=[0, 20],
               p_int_pa=[4e4, 8e4], p_exh_pa=[1e5])
