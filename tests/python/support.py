"""Paths and the demo problem shared by the tests."""

from pathlib import Path

SOURCE_DIR = Path(__file__).resolve().parents[2]
DEMO = SOURCE_DIR / "models" / "demo_arm"
# models/demo_arm/request.yaml: collision-free at both ends; the straight
# line sweeps the tool through the middle shelf board.
DEMO_START = [-0.8083, 0.7844, -0.4791, 1.0562, 0.3386, 1.3722, 1.9115]
DEMO_GOAL = [-0.317, 0.4644, 0.5007, 1.3422, 0.5654, -0.2535, 0.8013]
