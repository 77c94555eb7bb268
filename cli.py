"""Run suspopt from a checkout: ``python cli.py COMMAND ...`` is the ``suspopt`` command."""

from suspopt.cli import main_exit

if __name__ == "__main__":
    main_exit()
