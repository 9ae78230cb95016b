"""The thesis's Chapter 5 studies (Drlik 1987), each runnable over many packings.

Each study module has TITLE, `task((seed, engine, plan))` (one packing: consolidate once, run
every branch), `findings` (the study table, docs/studies.md: thesis finding, crushbed's mean
and spread over seeds, reproduced or not), `per_seed` and `figures`; `common.run_and_write`
runs one and writes its table, CSV and figures. `crushbed study NAME` and
`python -m scenarios.NAME` run them (their command line is crushbed/cli/study.py);
`crushbed figures` draws their figures.
"""

from __future__ import annotations

import importlib

STUDIES = {
    "friction": "thesis 5.3: friction 0.05 against 1.0 from one consolidated bed",
    "criteria": "thesis 5.4: max normal against max shear stress, low and high friction",
    "contact_configuration": "thesis 5.5: which disc breaks next and why (Table 5.1, Fig. 5.14)",
    "columns": "thesis 5.6: load-bearing columns, the force network 500 cycles apart",
    "velocity_cap": "thesis 5.8.3: with and without the velocity cap (Fig. 5.17)",
    "loading": "thesis 5.8.1-5.8.2: speed of loading and breakage interval",
    "all_criteria": "beyond the thesis: every failure criterion of 4.2 and its fragment sizes",
    "repeatability": "thesis 6.2.2: do the force humps repeat when only the packing changes?",
}


def load(name: str):
    if name not in STUDIES:
        raise ValueError(f"unknown study {name!r}; studies are {', '.join(STUDIES)}")
    return importlib.import_module(f"crushbed.studies.{name}")
