"""STAGESDOC"""


class StageFailed(RuntimeError):
    """A stage of the pipeline failed; earlier stages' files are on disk (see run.json)."""
