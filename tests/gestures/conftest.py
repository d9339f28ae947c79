import sys
from pathlib import Path

# synth.py (hand-like drawings for the stage tests) sits beside the tests.
sys.path.insert(0, str(Path(__file__).parent))
