"""A grid world of symbols: parsing, 8-neighbourhoods, and shortest paths to food.

Pure data and functions, no Gymnasium: :mod:`envs.mazes` builds the environment on top.
Cells are ``(row, col)`` tuples, row 0 at the top.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np

Cell = tuple[int, int]

#: The 8 moves / sensors, starting North and going clockwise, as (d_row, d_col).
DIRECTIONS: tuple[Cell, ...] = (
    (-1, 0),  # N
    (-1, 1),  # NE
    (0, 1),  # E
    (1, 1),  # SE
    (1, 0),  # S
    (1, -1),  # SW
    (0, -1),  # W
    (-1, -1),  # NW
)
DIRECTION_NAMES: tuple[str, ...] = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")

EMPTY = "."
OBSTACLES = frozenset("OQ")
FOODS = frozenset("FG")
SYMBOLS = frozenset(EMPTY) | OBSTACLES | FOODS
#: What lies beyond the edge of a non-toroidal grid.
OUTSIDE = "O"


class Grid:
    """A rectangular grid of symbols: ``.`` empty, ``O``/``Q`` obstacle, ``F``/``G`` food.

    Moves go to any of the 8 neighbours (diagonals included, with no corner rule, as in the
    Woods/Maze literature). An obstacle, or the edge of a non-toroidal grid, blocks a move.
    """

    def __init__(self, rows: Sequence[str], toroidal: bool) -> None:
        rows = tuple(rows)
        if not rows or not rows[0]:
            raise ValueError(f"layout={rows!r} is empty; expected a non-empty list of rows")
        width = len(rows[0])
        for i, row in enumerate(rows):
            if len(row) != width:
                raise ValueError(
                    f"layout row {i} {row!r} has length {len(row)}; expected {width} "
                    "(all rows the same length)"
                )
            bad = set(row) - SYMBOLS
            if bad:
                raise ValueError(
                    f"layout row {i} {row!r} has unknown symbols {sorted(bad)}; expected "
                    f"only {sorted(SYMBOLS)}"
                )
        self.rows: tuple[str, ...] = rows
        self.toroidal = bool(toroidal)
        self.shape: tuple[int, int] = (len(rows), width)
        cells = [(r, c) for r in range(self.shape[0]) for c in range(width)]
        self.empty_cells: tuple[Cell, ...] = tuple(x for x in cells if self[x] == EMPTY)
        self.food_cells: tuple[Cell, ...] = tuple(x for x in cells if self[x] in FOODS)
        if not self.food_cells:
            raise ValueError("layout has no food cell ('F' or 'G'); expected at least one")
        if not self.empty_cells:
            raise ValueError("layout has no empty cell ('.'); expected at least one")
        self.distances = self._distances_to_food()
        unreachable = [x for x in self.empty_cells if self.distances[x] < 0]
        if unreachable:
            raise ValueError(
                f"empty cells {unreachable} cannot reach food; expected every empty cell "
                "to have a path to food"
            )

    def __getitem__(self, cell: Cell) -> str:
        return self.rows[cell[0]][cell[1]]

    def contains(self, cell: Cell) -> bool:
        """Whether ``cell`` lies on the grid."""
        return 0 <= cell[0] < self.shape[0] and 0 <= cell[1] < self.shape[1]

    def neighbour(self, cell: Cell, direction: int) -> Cell | None:
        """The cell one step from ``cell`` in ``direction`` (0=N ... 7=NW); None if off-grid."""
        dr, dc = DIRECTIONS[direction]
        r, c = cell[0] + dr, cell[1] + dc
        if self.toroidal:
            return r % self.shape[0], c % self.shape[1]
        return (r, c) if self.contains((r, c)) else None

    def sense(self, cell: Cell) -> str:
        """The 8 neighbouring symbols, N first and clockwise (off-grid reads as obstacle)."""
        out = []
        for d in range(8):
            n = self.neighbour(cell, d)
            out.append(OUTSIDE if n is None else self[n])
        return "".join(out)

    def move(self, cell: Cell, direction: int) -> Cell:
        """Where a move from ``cell`` in ``direction`` lands; blocked moves stay in place."""
        n = self.neighbour(cell, direction)
        if n is None or self[n] in OBSTACLES:
            return cell
        return n

    def _distances_to_food(self) -> np.ndarray:
        """Fewest moves from each cell to the nearest food (0 on food, -1 where none / blocked).

        Multi-source BFS from every food cell, stepping only into empty cells: a path ends as
        soon as it reaches food, and moves are symmetric (the 8 directions come in opposite
        pairs), so the distance from food to a cell equals the distance from that cell to food.
        """
        dist = np.full(self.shape, -1, dtype=np.int64)
        queue: deque[Cell] = deque()
        for f in self.food_cells:
            dist[f] = 0
            queue.append(f)
        while queue:
            cell = queue.popleft()
            for d in range(8):
                n = self.neighbour(cell, d)
                if n is not None and self[n] == EMPTY and dist[n] < 0:
                    dist[n] = dist[cell] + 1
                    queue.append(n)
        return dist

    def render(self, animat: Cell | None = None, mark: str = "*") -> str:
        """The grid as text, with ``mark`` at ``animat``."""
        lines = []
        for r, row in enumerate(self.rows):
            if animat is not None and animat[0] == r:
                row = row[: animat[1]] + mark + row[animat[1] + 1 :]
            lines.append(row)
        return "\n".join(lines)
