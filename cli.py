"""Run suspopt from a checkout: ``python cli.py COMMAND ...`` is the ``suspopt`` command."""

import sys

from suspopt.cli import main

if __name__ == "__main__":
    sys.exit(main())
