"""Command line: ``python -m arpa urdf`` (regenerate urdf/), ``python -m arpa demo`` (the main job)."""

import sys

from arpa.cli import main

sys.exit(main())
