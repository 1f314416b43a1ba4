"""The model tests' shared factory (``pipeline_factory``) is imported by the tests in the
sub-folders (network/, training/, inference/); put this folder on the path for them."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
