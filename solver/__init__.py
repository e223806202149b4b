"""sph-slosh: delta-LES-SPH solver for 3-D resonant viscous sloshing in box tanks."""
__version__ = "0.3.0"
