"""Navigating the unknown: the shared occupancy map and routes over it.

* :mod:`swarmshape.nav.occupancy` — the log-odds grid and its ray updates (pure functions);
* :mod:`swarmshape.nav.route` — clearance, the fast-marching navigation function and its descent;
* :class:`Route` — the stateful object a strategy owns (one per mission) and its planners share.
"""

from .navigator import Route, make_route, route_problems

__all__ = ["Route", "make_route", "route_problems"]
