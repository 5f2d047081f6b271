"""A plug-in module that calls sys.exit when imported."""

import sys

sys.exit(4)
