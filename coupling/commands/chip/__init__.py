"""Whole ParchMint chips (the `pneumact chip` command): the chip configuration (:mod:`.config`),
the control network of a chip (:mod:`.network_of`), the job that builds, solves and times it
(:mod:`.job`), its files (:mod:`.outputs`) and the click command (:mod:`.command`)."""
