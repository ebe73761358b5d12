"""ippal: informative path planning for active learning in UAV-based semantic mapping.

The package is organised in rooms that only import the rooms below them:

``core`` (errors, atomic files, seeds, image sets) < ``config`` < ``world`` < ``uav`` <
``learning`` / ``acquisition`` / ``mapping`` < ``planning`` < ``labelling`` < ``tracking`` / ``report`` <
``pipeline`` (the steps that the DVC stages and the sweep runner call).
"""

__version__ = "0.1.0"
