"""Everything MuJoCo: the robot and map built with MjSpec, obstacles and their scripts, the lidar,
sensor faults, the contact monitor, one physics step, and every MJCF name."""
