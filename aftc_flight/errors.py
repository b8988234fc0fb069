"""Errors that reach the user's edge, shared by the library and the CLI (which never imports back).

``BadInput``: a problem with the command line, a scenario or an option, reported as one or more
``file:LINE:COL: key: message`` (or ``aftc-flight: option: message``) lines; the CLI exits 2.
"""

from __future__ import annotations

__all__ = ["BadInput"]


class BadInput(Exception):
    """A problem with the command line or the scenario, reported as one or more lines, exit 2."""
