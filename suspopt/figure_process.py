"""``suspopt.figure_process.FigureProcess``, the path the README documents; the helper lives in
:mod:`suspopt.figures.process`."""

from suspopt.figures.process import FigureProcess

__all__ = ["FigureProcess"]
