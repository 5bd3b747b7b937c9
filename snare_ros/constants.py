"""Numbers that the dataset, the models, the simulator and the nodes share.

This module imports nothing of the project, so any package can import it without making a cycle.
"""

NUM_VIEWS = 8  # SNARE's horizontal views of an object, 45 degrees apart (view i at azimuth i * 45)
PHYSICS_HZ = 240  # pybullet steps per simulated second
