"""The teaching signal of the button task: a head movement and a pointing gesture."""

from __future__ import annotations

from dataclasses import dataclass

from envs._checks import check_int

NOD = "nod"
SHAKE = "shake"
HEADS: tuple[str, str] = (NOD, SHAKE)
#: The second head code of each meaning, given by a teacher with synonyms (``envs.noise``:
#: two different signals with one meaning, Grizou et al. 2013): a thumb up means a nod, a
#: thumb down a shake. Only a layout with synonyms has bits for them (``SignalEncoder(heads=)``).
THUMB_UP = "thumb_up"
THUMB_DOWN = "thumb_down"
SYNONYMS: dict[str, str] = {NOD: THUMB_UP, SHAKE: THUMB_DOWN}
#: Every head code a signal may carry, the paper's two first.
ALL_HEADS: tuple[str, ...] = (*HEADS, THUMB_UP, THUMB_DOWN)
#: What each head code means: nod or shake.
MEANING: dict[str, str] = {NOD: NOD, SHAKE: SHAKE, THUMB_UP: NOD, THUMB_DOWN: SHAKE}
_OPPOSITE: dict[str, str] = {NOD: SHAKE, SHAKE: NOD, THUMB_UP: THUMB_DOWN, THUMB_DOWN: THUMB_UP}


@dataclass(frozen=True)
class Signal:
    """A teacher's signal (H, P): ``head`` in {"nod", "shake"} (or a synonym of one, see
    :data:`SYNONYMS`), ``pointing`` a 0-based button.

    The paper's social state: a nod says the robot gazes at the right button, a shake that it
    does not; the pointing designates the button to press.
    """

    head: str
    pointing: int

    def __post_init__(self) -> None:
        if self.head not in ALL_HEADS:
            raise ValueError(f"head={self.head!r} is not valid; expected one of {HEADS} "
                             f"(or a synonym: {tuple(SYNONYMS.values())})")  # fmt: skip
        pointing = check_int("pointing", self.pointing, 0)
        object.__setattr__(self, "pointing", int(pointing))

    def flipped(self) -> Signal:
        """The same pointing with the other head movement (a synonym's opposite synonym)."""
        return Signal(_OPPOSITE[self.head], self.pointing)
