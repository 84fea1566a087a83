import os
import sys
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")

# The shared test helpers (_arms.py, _lockstep.py) are plain modules next to the tests. pytest's
# default import mode puts this folder on sys.path; --import-mode=importlib does not, so put it
# there here (conftest.py is imported before the test modules) and the helpers import either way.
_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)
