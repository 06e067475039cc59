"""The paper against the physics: model variants (:mod:`~coupling.paper.scenarios`), the
findings of physics.md §5 (:mod:`~coupling.paper.findings`) and ``summary.md``
(:mod:`~coupling.paper.summary`). Uses :mod:`coupling.build` and :mod:`coupling.system`."""
