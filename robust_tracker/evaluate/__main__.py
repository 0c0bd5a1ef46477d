"""``python -m robust_tracker.evaluate``: one controller on one trajectory in closed loop."""
import sys

from .closed_loop import main

sys.exit(main())
