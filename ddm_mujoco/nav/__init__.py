"""From a scan to a command: the global route (prior map or mapping), Grid & Goal, tracking and
prediction of moving obstacles, unicycle kinematics, and the planners."""
