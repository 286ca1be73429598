import os

# As the CLI does: one BLAS thread (on 2 cores OpenBLAS's pool makes small eigensolves erratic),
# and EGL for the rendering tests. Both must be set before numpy / mujoco are imported.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
