"""Where the vehicles are: the backend contract and its implementations.

- :mod:`contract`: the ``Backend`` protocol every face (hunt script, scripting API,
  console) flies through.
- :mod:`mavlink`: vehicles over MAVLink (emulator processes, PX4 SITL, hardware) and the
  picture over zenoh.
- :mod:`launcher`: starts and stops the router, world and vehicle processes of a run.
- :mod:`inprocess`: the same vehicle and world models stepped in lockstep in this process.
"""
