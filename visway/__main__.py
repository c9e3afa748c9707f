"""``python -m visway``: the ``visway`` command line (:func:`visway.cli.main.main`)."""

import sys

from visway.cli import main

if __name__ == "__main__":
    sys.exit(main())
