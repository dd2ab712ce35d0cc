"""``python -m twr`` is the ``twr`` command."""

import sys

from .cli import main

sys.exit(main())
