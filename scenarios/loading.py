"""Thesis 5.8.1-5.8.2: speed of loading and breakage interval.

    python -m scenarios.loading                 # 10 packings, ball engine, all local cores
    python -m scenarios.loading --smoke         # a few hundred cycles: the code paths (CI)
    python -m scenarios.loading --engine pymunk --seeds 20 --out runs/loading
    python -m scenarios.loading --scheduler local          # on a Dask LocalCluster
    python -m scenarios.loading --scheduler tcp://host:8786   # on a Dask cluster

The study itself (branches, measures, the study table's rules) is crushbed/studies/loading.py;
this script is its command line, as is `crushbed study loading`.
"""

import sys

from crushbed.cli.study import main

if __name__ == "__main__":
    sys.exit(main(["loading", *sys.argv[1:]]))
