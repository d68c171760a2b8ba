"""The paper's Tables I-IV on the synthetic suite, from runs it starts or finds.

    python scripts/make_tables.py                       # run missing configurations, print
    python scripts/make_tables.py run=none format=latex # only read finished runs
    python scripts/make_tables.py sequences=[80,81,82] runs_dir=outputs/demo/tables

See :mod:`dlc.eval.paper_tables` and ``configs/make_tables.yaml``.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

from dlc.cli import script_main
from dlc.eval.paper_tables import make_tables

if __name__ == "__main__":
    script_main("make_tables", partial(make_tables, scripts=Path(__file__).resolve().parent))
