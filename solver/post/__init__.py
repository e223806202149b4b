"""The post-processing layer: signals and statistics of a run's series, the campaign's matrix,
summaries, pooled realizations and tables, the transient's stages and the force orbits, the
free-decay sweep, the speed-accuracy study, the fidelity reports, figures, animations and the
CSV export. It reads runs; it never steps one."""
