"""Makes the example's modules importable from its tests, and names the repository's root."""

import pathlib
import sys

EXAMPLE = pathlib.Path(__file__).resolve().parent.parent
REPOSITORY = EXAMPLE.parent.parent
sys.path.insert(0, str(EXAMPLE))
