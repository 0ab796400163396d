"""``python -m steerable.cli``: the same as the ``steerable`` command."""

import sys

from steerable.cli import main

sys.exit(main())
