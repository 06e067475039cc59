"""File formats of pneumact, one module per file kind with its reader and writer (SI inside,
display units in the files): :mod:`~coupling.files.tables` (unit-headed CSV, the unit table),
:mod:`~coupling.files.membrane`, :mod:`~coupling.files.valve`, :mod:`~coupling.files.response`,
the FEM cache (:mod:`~coupling.files.cache`), the GCI store (:mod:`~coupling.files.gci`) and
the reader of ParchMint chips (:mod:`~coupling.files.parchmint`).
Every write is atomic (:mod:`~pneumact_common.atomic`). Imports only :mod:`fem` result types,
:mod:`cfd_surrogate`, numpy/scipy, jsonschema and :mod:`coupling.system`."""
