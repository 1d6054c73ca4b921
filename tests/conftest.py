import sys
from pathlib import Path

# Make tests/strategies.py importable without turning tests/ into a package.
sys.path.insert(0, str(Path(__file__).parent))
