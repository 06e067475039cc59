"""Design sweeps (``pneumact sweep``): the study file (:mod:`~coupling.commands.sweep.spec`), its design
points (:mod:`~coupling.commands.sweep.sampling`), the evaluation of one point
(:mod:`~coupling.commands.sweep.points`), the Dask run with its records and ``sweep.csv``
(:mod:`~coupling.commands.sweep.run`) and the click command (:mod:`~coupling.commands.sweep.command`)."""
