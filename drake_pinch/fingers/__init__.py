"""The fingers: their kinematics in Python (``kinematics``: FingerModel, the paper's fingers
from a scenario) and the compiled kernels of the same chain (``chain``: tip kinematics, the
finger dynamics, numba's ``njit`` with its on-disk cache), which the controller, the rolling
model and the Lyapunov monitor call."""
