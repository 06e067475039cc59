"""The stages every command composes, one module per job: :mod:`.mesh` (the mesh), :mod:`.membrane`
(the FEM sweep and its cache), :mod:`.valve` (the valve map), :mod:`.response` (transients and
response times), :mod:`.closing` (the valve closing of a design with a liquid side), :mod:`.band`
(the material band), :mod:`.versions` (provenance) and :mod:`.figures` (figures drawn now or by a
worker). Each stage is a function of a :class:`coupling.design.Design` that writes its own files as
soon as it finishes (docs/commands.md)."""


class StageFailed(RuntimeError):
    """A stage failed; the files of the stages before it are on disk (see run.json)."""
