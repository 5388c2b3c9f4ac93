"""Hunting algorithms of the ground station, as pure functions.

Arrays in, arrays out: no I/O, no clocks, randomness only from a passed
``numpy.random.Generator``. World frame ENU (x east, y north, z up), SI units,
radians. Nothing here converts positions or velocities to a vehicle's NED:
the MAVLink boundary (:mod:`gcs.fleet.frames`) does that. The one NED output
is the attitude set-point of :func:`gcs.hunt.cascade_pi.enu_accel_to_attitude_ned`
(SET_ATTITUDE_TARGET's quaternion is NED by definition), built with the
formulas of :mod:`protocol.frames`, the one module every package uses.

Modules (one job each):

- :mod:`formation`: vertices of the encircling formation around a target.
- :mod:`allocation`: Hungarian vertex assignment, online re-assignment with hysteresis.
- :mod:`obstacles`: obstacle values (cylinder, sphere, box), inflation, penetration.
- :mod:`pso`: PSO path planner (spline through waypoints, batched over hunters).
- :mod:`trajectory`: time parameterisation under v_max / a_max.
- :mod:`avoidance`: Olfati-Saber style inter-agent repulsion (xy / z / downwash).
- :mod:`cascade_pi`: the paper's cascade PI position controller and attitude mapping.
- :mod:`strategy`: value types and the ``Strategy`` protocol.
- :mod:`pso_strategy`: the paper's method as a ``Strategy``.
- :mod:`obstacle_guard`: last-line obstacle repulsion on the commanded setpoints.
- :mod:`flocking`: the flocking-navigated baseline (a reconstruction), a ``Strategy``.
- :mod:`sliding_mode`: the distributed sliding-mode baseline (a reconstruction).
"""
