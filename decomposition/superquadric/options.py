"""The settings of a superquadric fit, checked once: :class:`FitOptions`."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C

from .initial import PRIORS, eps_bounds
from .solver import LOSSES

__all__ = ["FitOptions", "check_support"]


def check_support(support: Any) -> NDArray | None:
    """A support plane ``(normal, offset)`` as 4 numbers, or None.

    Parameters
    ----------
    support : (array_like (3,), float) or None
        The half-space normal · p >= offset (normal any length, offset in m).

    Returns
    -------
    ndarray, shape (4,), or None
        The unit normal n and the offset c (m) of n · p >= c.

    Raises
    ------
    ValueError
        Not a pair of a 3-vector and a number, or a zero or non-finite normal.
    """
    if support is None:
        return None
    try:
        normal, offset = support
        normal = np.asarray(normal, dtype=np.float64).reshape(3)
        offset = float(offset)
    except (TypeError, ValueError):
        raise ValueError("support must be (normal, offset): a 3-vector and a number, the "
                         "half-space normal · p >= offset the solid stays in (the table "
                         f"top under an object: ((0, 0, 1), 0.0)), got {support!r}") from None
    length = float(np.linalg.norm(normal))
    if not (np.isfinite(length) and np.isfinite(offset)) or length == 0.0:
        raise ValueError(f"support's normal must be a finite non-zero 3-vector and its offset "
                         f"finite, got {normal.tolist()} and {offset}")
    return np.append(normal / length, offset / length)


@dataclass(frozen=True, eq=False)
class FitOptions:
    """The keywords of :func:`~.fitting.fit_superquadric`, validated and resolved.

    The fields are those keywords (see there for what each does); a ``None`` that stands
    for a default is replaced by it at construction, so that the stages read the values
    they use: ``max_points`` (300, or 50 with a prior), ``outlier_filter`` (on for robust
    losses), ``extent_margin`` (``SQ_EXTENT_MARGIN``).

    Attributes
    ----------
    plane : ndarray, shape (4,), or None
        ``support`` as a unit normal and offset (m), :func:`check_support`.
    eps_lower, eps_upper : ndarray, shape (2,)
        The exponent bounds of ``prior`` and ``concave`` (:func:`.initial.eps_bounds`).
    """

    prior: str | None = None
    concave: bool = False
    max_points: int | None = None
    loss: str = "linear"
    random_state: int | None = 0
    f_scale: float = 0.1                     # robust-loss scale, units of F^e1 − 1
    max_nfev: int = C.SQ_MAX_NFEV            # iteration cap of the multi-start search
    n_probe: int = C.SQ_PROBE_NFEV           # iterations before the starts are cut ...
    n_refine: int = C.SQ_REFINE_STARTS       # ... to this many
    trim_rounds: int = C.SQ_TRIM_ROUNDS      # outlier-trimming refits (robust losses)
    extent_penalty: bool = True
    outlier_filter: bool | None = None
    extent_margin: float | None = None
    refine: str | None = "radial"
    refine_points: int = C.SQ_REFINE_POINTS
    support: tuple[ArrayLike, float] | None = None
    plane: NDArray | None = field(init=False, repr=False)
    eps_lower: NDArray = field(init=False, repr=False)
    eps_upper: NDArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__  # frozen: the resolved defaults are set once, here
        set_(self, "plane", check_support(self.support))
        if self.prior is not None and self.prior not in C.SQ_PRIOR_EPS:
            raise ValueError(f"unknown prior {self.prior!r}; valid priors: none, "
                             f"{', '.join(PRIORS)}")
        if self.refine not in (None, "radial"):
            raise ValueError(f"refine must be None or 'radial', got {self.refine!r}")
        if self.loss not in LOSSES:
            raise ValueError(f"unknown loss {self.loss!r}; valid losses: {', '.join(LOSSES)}")
        if self.max_points is None:
            set_(self, "max_points", C.SQ_MAX_POINTS_PRIOR if self.prior is not None
                 else C.SQ_MAX_POINTS)
        if self.max_points < 11:
            raise ValueError(f"max_points must be at least 11 (11 parameters), got "
                             f"{self.max_points}")
        if self.outlier_filter is None:
            set_(self, "outlier_filter", self.loss != "linear")
        if self.extent_margin is None:
            set_(self, "extent_margin", C.SQ_EXTENT_MARGIN)
        lower, upper = eps_bounds(self.prior, self.concave)
        set_(self, "eps_lower", lower)
        set_(self, "eps_upper", upper)

    def with_support(self, support: tuple[ArrayLike, float] | None) -> FitOptions:
        """The same options with another support plane.

        Parameters
        ----------
        support : (array_like (3,), float) or None
            As the ``support`` field.

        Returns
        -------
        FitOptions
        """
        return replace(self, support=support)

    @property
    def schedule(self) -> tuple[tuple[int, int], ...]:
        """The multi-start search's start dropping, ``(iteration, keep)`` pairs: the
        ``n_refine`` best after ``n_probe`` iterations, the best one
        ``SQ_CHALLENGER_NFEV`` later."""
        return ((self.n_probe, self.n_refine), (self.n_probe + C.SQ_CHALLENGER_NFEV, 1))

    @property
    def robust(self) -> dict[str, Any]:
        """The solver's loss keywords for the Eq. 19 stages (the radial stage halves
        ``f_scale``: F^e1 − 1 is about twice the relative radial distance)."""
        return {"loss": self.loss, "f_scale": self.f_scale}
