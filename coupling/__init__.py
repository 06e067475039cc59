"""The system model (throttle-blind capacitor) and the application that couples the stages.

Layers, lowest first (tests/test_layering.py): ``units``/``reference`` (leaves) → ``system``
(the physics) → ``design``/``options`` → ``files`` → ``plots`` → ``build`` (Design → stage
objects) → ``band`` (the material band) → ``paper`` → ``pipeline`` → ``mesh_convergence`` →
``sweep`` → ``network`` → ``cli``.
"""
