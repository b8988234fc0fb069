"""Scenario errors that point at a file, a line and a key."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ScenarioIssue", "ScenarioError"]


@dataclass(frozen=True)
class ScenarioIssue:
    """One problem in a scenario file.

    Attributes
    ----------
    file : str
        The file as the user named it (or relative to it, for an ``extends`` base).
    line, col : int
        1-based position of the offending key (or value).
    key : str
        Dotted path of the key (``faults[0].shape.amplitude_deg``); ``""`` for a whole-file problem.
    message : str
        What is wrong.
    severity : {"error", "warning"}
        ``"warning"``: the scenario runs, but leaves what the plant data are valid for
        (:func:`aftc_flight.scenario.scenario_warnings`); ``str()`` then reads
        ``file:LINE:COL: key: warning: message``.
    """

    file: str
    line: int
    col: int
    key: str
    message: str
    severity: str = "error"

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}:{self.col}"
        msg = f"warning: {self.message}" if self.severity == "warning" else self.message
        return f"{where}: {self.key}: {msg}" if self.key else f"{where}: {msg}"


class ScenarioError(ValueError):
    """A scenario could not be loaded; ``issues`` holds each problem, ``str()`` one line per problem."""

    def __init__(self, issues: list[ScenarioIssue]) -> None:
        self.issues = list(issues)
        super().__init__("\n".join(str(i) for i in self.issues))
