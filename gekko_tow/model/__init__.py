"""The physics, written once: the towed system's description, forces, cable, mothership, desired paths,
the state types and the trajectory-table schema.  Nothing here knows about solvers or files of results.
"""
