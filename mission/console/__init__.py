"""The operator console (textual): the fleet and the hunt live, commanded from a command line.

``uav-hunt console SCENARIO`` runs :func:`mission.console.app.run_console`. The console is
one more user of the backend contract (:mod:`mission.backends.contract`) and of
:class:`mission.hunt.HuntMission`; no algorithm lives in it.
"""
