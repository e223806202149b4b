# Software of every job that runs code (snakemake --use-conda, or --sdm conda): the third-party
# dependencies with the pins of pyproject.toml's [project] dependencies.
#
# The sph-slosh package itself is not installed into this environment: every rule takes it from
# this repository's own source tree (the shell rules put the repository root on PYTHONPATH, the
# scripts on sys.path, see workflow/rules/common.smk), so the jobs always run the solver code of
# the checkout that holds the Snakefile. (A `pip: ["-e ../.."]` entry would not do: Snakemake
# copies this file to <conda-prefix>/<hash>.yaml before `conda env create`, and pip resolves the
# relative path from there, not from workflow/envs/.) On a cluster the repository must be on a
# file system the compute nodes share, as the results folder must be anyway.
channels:
  - conda-forge
  - bioconda
  - nodefaults
dependencies:
  - python >=3.10
  - numpy >=1.24,<2.6
  - numba >=0.59
  - h5py >=3.8
  - pyyaml >=6
  - pandas >=2
  - matplotlib-base >=3.7
  # script: jobs unpickle their `snakemake` object, which needs the snakemake package
  - snakemake-minimal >=8
