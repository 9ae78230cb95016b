"""Thesis 5.5: which disc breaks next and why (table 5.1, fig. 5.14).

    python -m scenarios.contact_configuration   # 10 packings, ball, all cores
    python -m scenarios.contact_configuration --smoke   # a few hundred cycles (CI)
    python -m scenarios.contact_configuration --engine pymunk --seeds 20
    python -m scenarios.contact_configuration --scheduler local   # on a Dask LocalCluster
    python -m scenarios.contact_configuration --scheduler tcp://host:8786   # on a Dask cluster

The study itself (branches, measures, the study table's rules) is
crushbed/studies/contact_configuration.py; this script is its command line, as is
`crushbed study contact_configuration`.
"""

import sys

from crushbed.cli.study import main

if __name__ == "__main__":
    sys.exit(main(["contact_configuration", *sys.argv[1:]]))
