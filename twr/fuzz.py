"""``python -m twr.fuzz``: the fuzz command, :mod:`twr.cli.fuzz`."""

import sys

from twr.cli.fuzz import main

if __name__ == "__main__":
    sys.exit(main())
