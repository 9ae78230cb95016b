"""Thesis 6.2.2: do the force humps repeat when only the packing changes?.

    python -m scenarios.repeatability   # 10 packings, ball, all cores
    python -m scenarios.repeatability --smoke   # a few hundred cycles (CI)
    python -m scenarios.repeatability --engine pymunk --seeds 20
    python -m scenarios.repeatability --scheduler local   # on a Dask LocalCluster
    python -m scenarios.repeatability --scheduler tcp://host:8786   # on a Dask cluster

The study itself (branches, measures, the study table's rules) is
crushbed/studies/repeatability.py; this script is its command line, as is
`crushbed study repeatability`.
"""

import sys

from crushbed.cli.study import main

if __name__ == "__main__":
    sys.exit(main(["repeatability", *sys.argv[1:]]))
