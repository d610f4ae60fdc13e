"""Forward in time with numpy and scipy: the stiff integrator, equilibria (quasi-static, turning,
steady tow), periodic loiters, and the replay that checks every optimised trajectory.
"""
