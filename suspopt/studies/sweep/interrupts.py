"""SIGINT and SIGTERM during a sweep: noted while a chunk computes, acted on between chunks.

A signal must not land inside a CasADi call (it turns into a SWIG error there, or is lost), so
while a sweep runs the handlers only take note; the sweep calls :meth:`DeferredInterrupts.check`
between chunks, which raises :class:`~suspopt.errors.SweepInterrupted`. The context lives in
:mod:`suspopt.errors`, so that the model's solves below the studies can use it too.
"""

from __future__ import annotations

from suspopt.errors import INTERRUPTING, DeferredInterrupts, SweepInterrupted

__all__ = ["INTERRUPTING", "DeferredInterrupts", "SweepInterrupted"]
