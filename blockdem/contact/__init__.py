"""Contact detection: broad phase (candidate pairs), narrow phase (contact geometry) and
contact persistence.  Kernels only: NumPy arrays in and out."""
