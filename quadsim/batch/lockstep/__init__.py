"""Flights flown in lockstep: many flights of one kind stepped together, the physics on MuJoCo's own threads.

``plants`` holds the batched plants (MuJoCo's ``mujoco.batch.Batch``, the linear model as stacked matrices),
``loop`` the batched closed loop and which flights it can fly (``batchable``), ``groups`` how a list of flights is
cut into batches.
"""
