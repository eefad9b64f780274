"""Superquadrics: the shape, and fitting it to points (core Eqs. 18–19, priors paper Eq. 4).

One concept per module, imports pointing down the list:

- :mod:`.shape` — :class:`Superquadric` (pose, inside-outside function, volume, support
  function, sampling, meshing);
- :mod:`.residuals` — Eq. 19 and radial residuals of a batch of candidates, with the
  extent and support-plane penalty rows, and their analytic Jacobian;
- :mod:`.solver` — the batched Levenberg–Marquardt solver;
- :mod:`.initial` — exponent bounds (shape priors), the starts, the degenerate-cloud check;
- :mod:`.options` — :class:`FitOptions`, the fit's settings checked once;
- :mod:`.stages` — the fit's stages (multi-start search, leader, trimming, radial
  refinement);
- :mod:`.fitting` — :func:`fit_superquadric` and :func:`fit_superquadrics`.
"""

from .fitting import fit_point_sets, fit_superquadric, fit_superquadrics
from .initial import PRIORS, check_degenerate
from .options import FitOptions
from .shape import Superquadric, inside_outside, rotation_zyx, superquadric_volume

__all__ = [
    "PRIORS",
    "FitOptions",
    "Superquadric",
    "check_degenerate",
    "fit_point_sets",
    "fit_superquadric",
    "fit_superquadrics",
    "inside_outside",
    "rotation_zyx",
    "superquadric_volume",
]
