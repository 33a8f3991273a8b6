"""MuJoCo as a third backend of the plant (``simulation.simulator: mujoco``): the project's biped as a
planar MJCF (``mjcf``), MuJoCo's soft contacts for the stance foot, the foot impact and the
push-off (``settings``), and the controller a robot would run, compiled (``controller``), behind
the ``Plant`` protocol (``plant``). Needs the optional ``mujoco`` package."""
