"""``python -m pytest_mass.ports``: the bathymetry pipeline CLI."""

import sys

from .cli import main

sys.exit(main())
