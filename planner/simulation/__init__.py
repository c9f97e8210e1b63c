"""Plans executed in a physics simulator (MuJoCo, or PyBullet) under random disturbances.

- :mod:`.mjcf`: the scenario as a MuJoCo model (table, friction patches, obstacles, the object with
  its mass and inertia, the pushers and fingers as kinematic or force-controlled bodies).
- :mod:`.bullet`: the same scene in PyBullet (rigid contacts, the object on compliant feet), where
  a pushed box slides quasi-statically.
- :mod:`.script`: a plan as a timed script: the planned object pose and every actor's target at
  each simulation step, at a quasi-static speed.
- :mod:`.trial`: one execution with its disturbances, judged at every written pose.
- :mod:`.experiment`: many trials (in processes or on Dask), the success rate with its 95 %
  interval, the failures by kind and the tracking error along the path.

MuJoCo and PyBullet (pip ``mujoco``, ``pybullet``: the ``sim`` extra) are imported only here.
"""
