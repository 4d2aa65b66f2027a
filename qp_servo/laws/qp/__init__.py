"""The QP law, laid out as mink and qpsolvers lay theirs out.

- :mod:`.law`: :class:`QPLaw`, assembling and solving the QP each step;
- :mod:`.settings`: :class:`QPSettings`;
- :mod:`.tasks`: the feature, smoothness and constant-residual (damping) tasks;
- :mod:`.limits`: the configuration, acceleration, visibility, held-dof and
  constant (velocity) limits;
- :mod:`.estimators`: the target-motion filters (image space, world frame);
- :mod:`.backends`: the QP solvers behind one interface.
"""
