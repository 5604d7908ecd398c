"""Shared test set-up: makes the test-only oracles in ``tests/oracles`` importable."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
