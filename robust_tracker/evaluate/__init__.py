"""Evaluation: metrics (:mod:`.metrics`), the closed-loop evaluator (:mod:`.closed_loop`,
``python -m robust_tracker.evaluate``), tuning searches (:mod:`.tuning`), the physical limit (:mod:`.limit`),
multi-robot metrics (:mod:`.convoy`, :mod:`.formation`) and the paper's figure layout (:mod:`.plotting`). Imports every stage below it, nothing of ROS."""
