"""``python -m beliefgames.cli``: the ``beliefgames`` command."""

import sys

from . import main

sys.exit(main())
