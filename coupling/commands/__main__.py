"""``python -m coupling.commands``: the ``pneumact`` command line."""

import sys

from coupling.commands import main

sys.exit(main())
