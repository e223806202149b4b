"""The runtime layer: the time loop of one case and what watches it (samples, snapshots,
checkpoints and resume, progress, stop requests, instability checks), the settling phase and its
cache, the output file, the lock, disk-space checks, threads, and the cost model behind
``sph-slosh info``."""
