"""What a run leaves: metrics.json, the trajectory CSV and plot, the mp4 with overlays, the
report."""
