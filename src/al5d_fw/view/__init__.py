"""The view page: the arm, its outputs, packets and tasks in a browser (docs/viewing.md).

- :mod:`al5d_fw.view.model`: trace events -> :class:`~al5d_fw.view.model.ViewState`, the arm's
  geometry and the page's JSON (no third-party imports).
- :mod:`al5d_fw.view.live`: ``serve --view``, the board thread's side (snapshots, debugger
  reads of the kernel and the firmware).
- :mod:`al5d_fw.view.hub`: the hand-over of snapshots from the board thread to the web thread.
- :mod:`al5d_fw.view.frames`: ``al5d-fw view TRACE``, a trace's frames by time window;
  :mod:`al5d_fw.view.command` the command's body.
- :mod:`al5d_fw.view.server`: the ASGI app (Starlette) and its server thread (uvicorn); the
  page and its assets are in ``static/``. Starlette and uvicorn are the ``view`` extra,
  imported only when a view server is made (:func:`require_packages`).
"""

from __future__ import annotations

from al5d_fw.errors import Al5dError


class ViewUnavailableError(Al5dError, RuntimeError):
    """Starlette or uvicorn is not installed."""


def require_packages() -> None:
    """ViewUnavailableError unless Starlette and uvicorn can be imported."""
    try:
        import starlette  # noqa: F401
        import uvicorn  # noqa: F401
    except ImportError as error:
        raise ViewUnavailableError(
            f"the view page needs Starlette and uvicorn ({error.name} is not installed): "
            "install al5d-fw[view]"
        ) from None
