"""The teaching signal of the button task: a head movement and a pointing gesture."""

from __future__ import annotations

from dataclasses import dataclass

from envs._checks import check_int

NOD = "nod"
SHAKE = "shake"
HEADS: tuple[str, str] = (NOD, SHAKE)


@dataclass(frozen=True)
class Signal:
    """A teacher's signal (H, P): ``head`` in {"nod", "shake"}, ``pointing`` a 0-based button.

    The paper's social state: a nod says the robot gazes at the right button, a shake that it
    does not; the pointing designates the button to press.
    """

    head: str
    pointing: int

    def __post_init__(self) -> None:
        if self.head not in HEADS:
            raise ValueError(f"head={self.head!r} is not valid; expected one of {HEADS}")
        pointing = check_int("pointing", self.pointing, 0)
        object.__setattr__(self, "pointing", int(pointing))

    def flipped(self) -> Signal:
        """The same pointing with the other head movement."""
        return Signal(SHAKE if self.head == NOD else NOD, self.pointing)
