"""Thesis 5.8.3: with and without the velocity cap (fig. 5.17).

    python -m scenarios.velocity_cap                 # 10 packings, ball engine, all local cores
    python -m scenarios.velocity_cap --smoke         # a few hundred cycles: the code paths (CI)
    python -m scenarios.velocity_cap --engine pymunk --seeds 20 --out runs/velocity_cap
    python -m scenarios.velocity_cap --scheduler local          # on a Dask LocalCluster
    python -m scenarios.velocity_cap --scheduler tcp://host:8786   # on a Dask cluster

The study itself (branches, measures, the study table's rules) is crushbed/studies/velocity_cap.py;
this script is its command line, as is `crushbed study velocity_cap`.
"""

import sys

from crushbed.cli.study import main

if __name__ == "__main__":
    sys.exit(main(["velocity_cap", *sys.argv[1:]]))
