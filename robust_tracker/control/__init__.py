"""Tracking controllers: the common interface (:mod:`.interface`), the discrete controller file
(:mod:`.controller_file`), the H-infinity tracker (:mod:`.hinf`) and the baselines
(:mod:`.kanayama`, :mod:`.pure_pursuit`, their shared :mod:`.baselines`). Imports ``config``,
``reference`` and ``sim.robot`` (limits); never the evaluator or anything above it."""
