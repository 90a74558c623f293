"""The arm as mathematics: the frozen kinematic and inertial model (:mod:`.model`), its
kinematics and rigid-body dynamics in ``casadi.SX`` (:mod:`.kinematics`, :mod:`.dynamics`),
the small factorisations they use (:mod:`.linalg`) and rotations in numpy
(:mod:`.geometry`). SI units; frames are named in each docstring.
"""
