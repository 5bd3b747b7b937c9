"""The simulated robot: a pybullet Franka Panda on a table with a wrist-mounted RGB-D camera.

Plain Python and numpy, no ROS: the nodes in snare_ros wrap it. World frame: x away from the robot,
z up, the table top at z = 0, the Panda's base at the origin, the workspace centred at x = 0.5.
"""
