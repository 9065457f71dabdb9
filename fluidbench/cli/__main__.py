"""`python -m fluidbench.cli`: the `fluidbench` command."""

import sys

from fluidbench.cli import main

sys.exit(main())
