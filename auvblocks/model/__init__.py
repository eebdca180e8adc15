"""The model layer: Fossen's kinematics, the compiled kernels of every equation, the
parameter sets and the signal vocabulary. Nothing here imports python-control."""
