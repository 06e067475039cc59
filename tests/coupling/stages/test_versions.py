"""The versions of the provenance: looked up once per process, a copy for each caller."""


def test_versions_are_looked_up_once_and_each_caller_gets_its_own_copy():
    from importlib import metadata

    from coupling.stages import versions

    versions._versions.cache_clear()
    calls = []
    real = metadata.version

    def counting(dist):
        calls.append(dist)
        return real(dist)

    metadata.version, saved = counting, metadata.version
    try:
        first = versions.versions()
        first["scipy"] = "edited by a caller"
        second = versions.versions()
    finally:
        metadata.version = saved
    assert second["scipy"] == real("scipy") and second["numpy"] == real("numpy")
    assert sorted(calls) == sorted(set(calls)) and "pneumact" in calls  # each distribution once
