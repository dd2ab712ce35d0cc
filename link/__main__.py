"""``python -m link`` is the ``twr`` command."""

import sys

from .cli import main

sys.exit(main())
