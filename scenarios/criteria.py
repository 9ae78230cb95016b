"""Thesis 5.4: max normal against max shear stress, low and high friction.

    python -m scenarios.criteria                 # 10 packings, ball engine, all local cores
    python -m scenarios.criteria --smoke         # a few hundred cycles: the code paths (CI)
    python -m scenarios.criteria --engine pymunk --seeds 20 --out runs/criteria
    python -m scenarios.criteria --scheduler local          # on a Dask LocalCluster
    python -m scenarios.criteria --scheduler tcp://host:8786   # on a Dask cluster

The study itself (branches, measures, the study table's rules) is crushbed/studies/criteria.py;
this script is its command line, as is `crushbed study criteria`.
"""

import sys

from crushbed.cli.study import main

if __name__ == "__main__":
    sys.exit(main(["criteria", *sys.argv[1:]]))
