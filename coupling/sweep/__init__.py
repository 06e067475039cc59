"""Design sweeps (``pneumact sweep``): the study file (:mod:`~coupling.sweep.spec`), the
evaluation of one point (:mod:`~coupling.sweep.points`) and the Dask run with its records and
``sweep.csv`` (:mod:`~coupling.sweep.run`)."""
