"""Whole ParchMint chips (the `pneumact chip` command): the chip configuration
(:mod:`.config`) and the control network of a chip (:mod:`.network_of`)."""
