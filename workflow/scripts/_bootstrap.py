"""The first import of every script in workflow/scripts: ``from _bootstrap import sm``.

Snakemake runs a `script:` job as a copy of the script with the job's ``snakemake`` object defined
in ``__main__`` and this folder on sys.path. Importing this module sends the script's stdout and
stderr into the job's log (before the script's other imports, so that a failing import is logged
too) and puts this repository's root first on sys.path (the jobs use this checkout's solver).
``sm`` is the job's snakemake object.
"""
import sys
from pathlib import Path

import __main__

sm = __main__.snakemake
sys.stdout = sys.stderr = open(sm.log[0], "w", encoding="utf-8", buffering=1)  # into the job's log
sys.path.insert(0, str(Path(sm.scriptdir).resolve().parents[1]))  # this repository's solver
