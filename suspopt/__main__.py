"""``python -m suspopt`` is the ``suspopt`` command."""

from .cli import main_exit

main_exit()
