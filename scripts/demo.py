"""``make demo``: the main job on the embedded synthetic default, end to end (generate the demo
suite, Tables I-IV, the denoising evaluation); see :mod:`dlc.eval.demo`."""

from __future__ import annotations

from functools import partial
from pathlib import Path

from dlc.cli import script_main
from dlc.eval.demo import run

if __name__ == "__main__":
    script_main("demo", partial(run, scripts=Path(__file__).resolve().parent))
