"""Benchmarks: one episode as one row (cases), sweeps that survive (sweep), scenario families,
BARN."""
