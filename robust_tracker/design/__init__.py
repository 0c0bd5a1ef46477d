"""Offline design (paper §2-5): the linearised unicycle and its uncertainty family
(:mod:`.model`), the mixed-sensitivity H-infinity synthesis, balanced reduction and
discretisation (:mod:`.synthesis`), the controller parameter file and figures (:mod:`.output`),
the ``design_controller`` command line (:mod:`.cli`). Imports nothing above ``config``."""
