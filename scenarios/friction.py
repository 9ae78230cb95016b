"""Thesis 5.3: friction 0.05 against 1.0 from one consolidated bed.

    python -m scenarios.friction                 # 10 packings, ball engine, all local cores
    python -m scenarios.friction --smoke         # a few hundred cycles: the code paths (CI)
    python -m scenarios.friction --engine pymunk --seeds 20 --out runs/friction
    python -m scenarios.friction --scheduler local          # on a Dask LocalCluster
    python -m scenarios.friction --scheduler tcp://host:8786   # on a Dask cluster

The study itself (branches, measures, the study table's rules) is crushbed/studies/friction.py;
this script is its command line, as is `crushbed study friction`.
"""

import sys

from crushbed.cli.study import main

if __name__ == "__main__":
    sys.exit(main(["friction", *sys.argv[1:]]))
