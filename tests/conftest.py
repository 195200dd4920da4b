import os
import sys

# tests/reference.py is an independent oracle shared by several test files
sys.path.insert(0, os.path.dirname(__file__))
os.environ.setdefault("MPLBACKEND", "Agg")
