"""fxc: a COLLADA FX effects compiler."""

__version__ = "0.1.0"
