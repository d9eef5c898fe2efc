"""Flown legs and their re-planning: :mod:`~sttlog.analysis.pipeline` (the whole job),
:mod:`~sttlog.analysis.legs` (cutting at waypoints), :mod:`~sttlog.analysis.replan`,
:mod:`~sttlog.analysis.waypoints` (waypoints files).

Only constants live here, so that the command line can show defaults without loading the
numerical stack.
"""

#: m: a waypoint counts as passed at the closest approach within this distance.
DEFAULT_ACCEPTANCE_RADIUS = 25.0
