"""Local planners behind one interface: scan + pose + route in, velocity command out."""
