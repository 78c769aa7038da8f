"""The package's root exception.

Every error al5d_fw raises on purpose derives from :class:`Al5dError`, so that one
``except Al5dError`` catches them all. Each class keeps the builtin base it had before the
root came (``ValueError`` for bad input, ``OSError`` for a port, ...), so an
``except ValueError`` written against it still works. The root comes first among the bases:
the command line maps an error through its MRO, and the package's meaning wins over the
builtin's (e.g. a port error's own message rather than an ``OSError``'s file and reason).
``al5d_fw.board.SystemResetRequestError`` stays outside: it is no error but the unwinding of
a task on NVIC_SystemReset, which an ``except Al5dError`` must not swallow.
"""

from __future__ import annotations


class Al5dError(Exception):
    """Root of al5d_fw's exceptions: an error the package raised and described itself."""
