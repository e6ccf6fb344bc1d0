"""sims: engines and loading protocols that generate forcenet trajectories.

``sims.dem`` is the periodic elastic-frictional DEM engine (numba kernels),
``sims.pymunk_engine`` the rigid-disc engine with pressure-controlled walls,
``sims.protocols`` drives any engine along a stress path, ``sims.presets`` holds
the paper's set-ups.
"""
