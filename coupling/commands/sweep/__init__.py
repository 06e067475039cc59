"""Design sweeps (``pneumact sweep``): the study file (:mod:`~coupling.commands.sweep.spec`), the
evaluation of one point (:mod:`~coupling.commands.sweep.points`) and the Dask run with its records and
``sweep.csv`` (:mod:`~coupling.commands.sweep.run`)."""
