"""Beyond the thesis: every criterion of spec 6 and its fragment sizes.

    python -m scenarios.all_criteria                 # 10 packings, ball engine, all local cores
    python -m scenarios.all_criteria --smoke         # a few hundred cycles: the code paths (CI)
    python -m scenarios.all_criteria --engine pymunk --seeds 20 --out runs/all_criteria
    python -m scenarios.all_criteria --scheduler local          # on a Dask LocalCluster
    python -m scenarios.all_criteria --scheduler tcp://host:8786   # on a Dask cluster

The study itself (branches, measures, the study table's rules) is crushbed/studies/all_criteria.py;
this script is its command line, as is `crushbed study all_criteria`.
"""

import sys

from crushbed.cli.study import main

if __name__ == "__main__":
    sys.exit(main(["all_criteria", *sys.argv[1:]]))
