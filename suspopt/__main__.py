"""``python -m suspopt`` is the ``suspopt`` command."""

from suspopt.cli import main_exit

main_exit()
