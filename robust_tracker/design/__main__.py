"""``python -m robust_tracker.design``: the ``design_controller`` executable."""
import sys

from .cli import main

sys.exit(main())
