"""The physics layer: constants, the liquids, the linear theory of sloshing in a box tank and
the laws of a prescribed tank motion. It imports nothing else from the package except
:mod:`solver.util`."""
