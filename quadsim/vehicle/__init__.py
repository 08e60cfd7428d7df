"""The vehicle and the models derived from it: state coordinates, parameters read from the MJCF, the mixer,
the nonlinear ODE and the hover linearization (analytic and from MuJoCo)."""
