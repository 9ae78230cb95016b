"""Thesis 5.6: load-bearing columns, the force network 500 cycles apart.

    python -m scenarios.columns                 # 10 packings, ball engine, all local cores
    python -m scenarios.columns --smoke         # a few hundred cycles: the code paths (CI)
    python -m scenarios.columns --engine pymunk --seeds 20 --out runs/columns
    python -m scenarios.columns --scheduler local          # on a Dask LocalCluster
    python -m scenarios.columns --scheduler tcp://host:8786   # on a Dask cluster

The study itself (branches, measures, the study table's rules) is crushbed/studies/columns.py;
this script is its command line, as is `crushbed study columns`.
"""

import sys

from crushbed.cli.study import main

if __name__ == "__main__":
    sys.exit(main(["columns", *sys.argv[1:]]))
