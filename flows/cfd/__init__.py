"""Two-dimensional wakes from lattice-Boltzmann simulations with ``pylbm`` (an optional extra:
``pip install 'trailtrack[cfd]'``), or with XLB, the second solver (``pip install
'trailtrack[xlb]'``); nothing here imports either before a simulation runs.

- :mod:`~trailtrack.flows.cfd.options`: :class:`WakeOptions`, what every simulation shares;
- :mod:`~trailtrack.flows.cfd.layout`: what the run reads of a lattice, whichever solver;
- :mod:`~trailtrack.flows.cfd.lattice`: the D2Q9 MRT flow, the D2Q5 odor, their equilibria;
- :mod:`~trailtrack.flows.cfd.xlb_lattice`: XLB's D2Q9 KBC flow on the same cells;
- :mod:`~trailtrack.flows.cfd.boundaries`: the box's boundaries and the sponge layers;
- :mod:`~trailtrack.flows.cfd.cylinder`: :func:`simulate_cylinder`, the fixed cylinder;
- :mod:`~trailtrack.flows.cfd.foil`: :class:`FoilMotion` and :func:`simulate_foil`;
- :mod:`~trailtrack.flows.cfd.sampling`: the transient, the period, the frames' sampling and
  periodicity;
- :mod:`~trailtrack.flows.cfd.frames`: :class:`WakeFrames`, the street's wavelength and
  :func:`far_field_noise`.

Measured costs (build and run times): docs/notes/cfd.md.
"""
