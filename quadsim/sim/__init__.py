"""The simulation: the MuJoCo world, the three plants, references, assembling a flight, the closed loop and its
result."""
