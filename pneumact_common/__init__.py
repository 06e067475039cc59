"""The leaf below every layer: what ``fem``, ``cfd_surrogate`` and ``coupling`` all need and none
of them owns.

- :mod:`pneumact_common.checks`: argument checks with one wording (the message names the
  argument, the value and the allowed range);
- :mod:`pneumact_common.atomic`: atomic file writes and the one cleaner of their temporaries;
- :mod:`pneumact_common.bounded`: the one reader of user text files (size cap, UTF-8, errors that
  name the file);
- :mod:`pneumact_common.owner`: whether the process that owns a temporary is still running.

It imports nothing of pneumact (``tests/test_layering.py``).
"""
