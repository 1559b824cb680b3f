"""The ``hybrid`` command line: one module per subcommand, each exposing
``add_parser(subparsers)`` that registers its parser and sets ``func``.

Importing this package sets ``OMP_WAIT_POLICY=PASSIVE`` unless the environment already
says otherwise. torch's OpenMP workers otherwise spin for a while after every parallel
op and take the core from the fused ball-MLP kernel's threads: a CPU training step is
about 25 % faster and inference about 10 % (benchmarks/bench_model.py, 2 cores). OpenMP
reads it when torch loads, so it is set here, before any subcommand imports torch;
Python API users who want the same export it before starting Python.
"""

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
