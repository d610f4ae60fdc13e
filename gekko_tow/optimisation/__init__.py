"""The GEKKO back-end: the problem and its tuning, the initial guess, the model builders, the solver
runner with its run-folder guard, and trajectory generation (paper Section IV).
"""
