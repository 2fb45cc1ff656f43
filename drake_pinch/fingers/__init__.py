"""The fingers: their kinematics in Python (``kinematics``: FingerModel, the paper's fingers
from a scenario) and the compiled kernels of the same chain (``chain``: tip kinematics and the
finger dynamics, compiled by drake_pinch.jit), which the controller, the rolling model and the
Lyapunov monitor call."""
