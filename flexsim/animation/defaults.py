"""Default Kelvinlet parameters, importable without numpy (the command line's help texts)."""

#: Default kernel parameters: Poisson ratio of metals, and the radius as a
#: multiple of the node reach (see :func:`flexsim.animation.kelvinlet.kelvinlet_interpolator`).
#: Wider radii are more accurate on smooth modes but less local on rough data; 3 halves the
#: error on the FE mode shapes of a fembs bar against 1.5 while a single moved
#: node still affects points three node spacings away by only 14 % (measured
#: tables in docs/animation.md, "Choosing the radius").
DEFAULT_POISSON = 0.3
DEFAULT_EPSILON_FACTOR = 3.0
