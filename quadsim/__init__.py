"""quadsim: linear quadrotor controllers designed on the textbook hover model, flown on rigid-body physics."""

__version__ = "0.1.0"
