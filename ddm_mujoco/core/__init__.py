"""The paper's mathematics (numpy/scipy only, no MuJoCo): the kernel, the diffusion maps and
the Path Finder."""
