"""Dual-policy control (Sec. 5, Alg. 1): a kinematic policy (core.kinematic) forecasts the
next 2 s from the simulated past, an RFC control policy tracks the forecast in MuJoCo."""
