"""Minimum-time path planning between two waypoints in constant wind.

- :mod:`sttlog.planning.fast`: the paper's fast algorithm (eight candidates, virtual target).
- :mod:`sttlog.planning.plan`: the Plan result objects shared by every planner.
- :mod:`sttlog.planning.kinematics`: closed-form integration of the model (eqs. 17, 24-25).
"""
