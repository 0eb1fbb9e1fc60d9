"""Recorded measurements in CSV files: columns named by quantity and unit.

A column header is ``<name>_<unit>``: lengths take ``m``, ``cm`` or ``mm`` (converted to
metres), pixels take ``px``; a ``point`` column (text) names each row. Example, pairs for
``handsfree calibrate robot``::

    point,w_x_mm,w_y_mm,r_x_m,r_y_m,r_z_m
    P0,0,0,0.612,-0.301,0.102
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from app.errors import InvalidInputError

LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}


class Records:
    """The rows of one CSV file; :meth:`lengths` and :meth:`pixels` pull columns in SI."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            with self.path.open(newline="", encoding="utf-8") as f:
                reader = csv.DictReader(line for line in f if not line.lstrip().startswith("#"))
                self.rows = list(reader)
                self.columns = [c.strip() for c in (reader.fieldnames or [])]
        except FileNotFoundError:
            raise InvalidInputError(f"{self.path} does not exist") from None
        self.rows = [{k.strip(): (v or "").strip() for k, v in row.items() if k}
                     for row in self.rows]
        if not self.rows:
            raise InvalidInputError(f"{self.path} has no data rows")

    def has(self, name: str) -> bool:
        """Whether a column ``name`` exists in any unit."""
        return self._find_column(name, tuple(LENGTH_UNITS) + ("px",)) is not None

    def names(self) -> list[str]:
        """(N,) the ``point`` column, or "P0", "P1", … when there is none."""
        if "point" in self.columns:
            return [row["point"] for row in self.rows]
        return [f"P{i}" for i in range(len(self.rows))]

    def lengths(self, *names: str) -> np.ndarray:
        """(N, len(names)) in [m] from columns ``<name>_m|_cm|_mm``."""
        out = []
        for name in names:
            column = self._column(name, tuple(LENGTH_UNITS))
            factor = LENGTH_UNITS[column.rsplit("_", 1)[1]]
            out.append([self._number(row, column) * factor for row in self.rows])
        return np.array(out, dtype=np.float64).T

    def pixels(self, *names: str) -> np.ndarray:
        """(N, len(names)) in [px] from columns ``<name>_px``."""
        out = []
        for name in names:
            column = self._column(name, ("px",))
            out.append([self._number(row, column) for row in self.rows])
        return np.array(out, dtype=np.float64).T

    def _find_column(self, name: str, units: tuple[str, ...]) -> str | None:
        for unit in units:
            if f"{name}_{unit}" in self.columns:
                return f"{name}_{unit}"
        return None

    def _column(self, name: str, units: tuple[str, ...]) -> str:
        column = self._find_column(name, units)
        if column is not None:
            return column
        raise InvalidInputError(
            f"{self.path}: column {name!r} is missing (expected "
            + " or ".join(f"{name}_{u}" for u in units) + "); columns are "
            + ", ".join(self.columns))

    def _number(self, row: dict[str, str], column: str) -> float:
        text = row.get(column, "")
        try:
            value = float(text)
        except ValueError:
            number = self.rows.index(row) + 1
            raise InvalidInputError(f"{self.path}, data row {number}: column {column!r} must be a "
                                    f"number, got {text!r}") from None
        if not np.isfinite(value):
            raise InvalidInputError(f"{self.path}: column {column!r} holds {text!r}")
        return value
