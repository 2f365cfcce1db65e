"""Transcription schemes, one module each over `base.Transcription`."""

from __future__ import annotations

from ..errors import ProblemError
from .base import Transcription
from .hermite_simpson import HermiteSimpson
from .legendre import Legendre
from .radau import Radau
from .trapezoidal import Trapezoidal

SCHEMES = {
    "trapezoidal": Trapezoidal,
    "hermite_simpson": HermiteSimpson,
    "legendre": Legendre,
    "radau": Radau,
}


def make_transcription(scheme: str | Transcription = "radau", degree: int = 3) -> Transcription:
    """A transcription object from its name (degree only for legendre and radau)."""
    if isinstance(scheme, Transcription):
        return scheme
    cls = SCHEMES.get(scheme)
    if cls is None:
        raise ProblemError(
            f"unknown transcription scheme {scheme!r}; choose one of " + ", ".join(SCHEMES)
        )
    return cls(degree) if cls in (Legendre, Radau) else cls()


__all__ = [
    "SCHEMES",
    "HermiteSimpson",
    "Legendre",
    "Radau",
    "Transcription",
    "Trapezoidal",
    "make_transcription",
]
