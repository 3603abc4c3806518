"""Put the checkout ahead of bench/ on sys.path: bench/planning.py and bench/mission.py would
otherwise shadow the packages of the same name when a bench runs as a script."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
