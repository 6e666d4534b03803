"""Test-wide settings: no network beyond a local Meshcat, a headless matplotlib."""

import os

os.environ.setdefault("DRAKE_ALLOW_NETWORK", "meshcat")
os.environ.setdefault("MPLBACKEND", "Agg")
