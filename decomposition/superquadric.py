"""Superquadrics: the inside-outside function, volume, sampling, meshing and fitting.

A superquadric (superellipsoid) in its own frame has the inside-outside function
(DESIGN.md, the standard form of Barr / Solina & Bajcsy)::

    F(x, y, z) = ((|x|/a1)^(2/e2) + (|y|/a2)^(2/e2))^(e2/e1) + (|z|/a3)^(2/e1)

F < 1 inside, F = 1 on the surface, F > 1 outside. The core paper's Eq. 18 prints the
y term without its exponent 2/e2 and without the absolute values; that is a typo, the
standard form above is used everywhere here.

Fitting (core Eq. 19, Solina & Bajcsy's error-of-fit) minimises over the 11 parameters
Λ = (a1, a2, a3, e1, e2, px, py, pz, φ, θ, ψ)::

    sum_i ( sqrt(a1 a2 a3) (F(x_i; Λ)^e1 - 1) )^2

with :func:`scipy.optimize.least_squares` (trust-region reflective, bounds on the scales
and exponents) and an analytic Jacobian. Exponent bounds follow the core paper (convex
e < 2: [0.1, 1.9]; concave up to 4.0 on request) or a shape prior (priors paper Eq. 4).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kb import constants as C

from .primitives import classify_primitive
from .segmentation import check_points

__all__ = [
    "PRIORS",
    "Superquadric",
    "fit_superquadric",
    "inside_outside",
    "superquadric_volume",
]

logger = logging.getLogger(__name__)

PRIORS: tuple[str, ...] = tuple(C.SQ_PRIOR_EPS)
_LOSSES = ("linear", "soft_l1", "huber", "cauchy")


# --------------------------------------------------------------------------- rotations

def _rot_zyx(phi: float, theta: float, psi: float) -> tuple[NDArray, NDArray, NDArray,
                                                             NDArray]:
    """R = Rz(φ) Ry(θ) Rx(ψ) (intrinsic Z-Y-X) and its three partial derivatives."""
    cz, sz = np.cos(phi), np.sin(phi)
    cy, sy = np.cos(theta), np.sin(theta)
    cx, sx = np.cos(psi), np.sin(psi)
    rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    drz = np.array([[-sz, -cz, 0.0], [cz, -sz, 0.0], [0.0, 0.0, 0.0]])
    dry = np.array([[-sy, 0.0, cy], [0.0, 0.0, 0.0], [-cy, 0.0, -sy]])
    drx = np.array([[0.0, 0.0, 0.0], [0.0, -sx, -cx], [0.0, cx, -sx]])
    ryx = ry @ rx
    return rz @ ryx, drz @ ryx, rz @ dry @ rx, rz @ ry @ drx


def _euler_zyx(rotation: NDArray) -> NDArray[np.float64]:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(rotation).as_euler("ZYX")


# --------------------------------------------------------------------------- functions

def _log_terms(local: NDArray, scale: NDArray, e1: float, e2: float) -> tuple[NDArray, ...]:
    """Log-space pieces of F for local points (m, 3): ln X, lnA, lnB, lnS, lnG, lnC, lnF.

    Working with logarithms keeps F finite for far points and sharp exponents (a point
    10 scales away with e = 0.1 has (|x|/a)^(2/e) = 1e20); |x|/a is floored to avoid
    0 ** negative.
    """
    lx = np.log(np.maximum(np.abs(local) / scale, C.SQ_COORD_FLOOR))
    ln_a = (2.0 / e2) * lx[:, 0]
    ln_b = (2.0 / e2) * lx[:, 1]
    ln_s = np.logaddexp(ln_a, ln_b)
    ln_g = (e2 / e1) * ln_s
    ln_c = (2.0 / e1) * lx[:, 2]
    ln_f = np.logaddexp(ln_g, ln_c)
    return lx, ln_a, ln_b, ln_s, ln_g, ln_c, ln_f


def inside_outside(local_points: ArrayLike, scale: ArrayLike, eps: ArrayLike) -> NDArray:
    """F of DESIGN.md for points in the superquadric's own frame.

    Parameters
    ----------
    local_points : array_like, shape (n, 3)
        Points in the superquadric frame (m).
    scale : array_like, shape (3,)
        a1, a2, a3 (m).
    eps : array_like, shape (2,)
        e1, e2.

    Returns
    -------
    ndarray, shape (n,)
        F (< 1 inside, 1 on the surface, > 1 outside).
    """
    e1, e2 = (float(v) for v in eps)
    ln_f = _log_terms(np.atleast_2d(np.asarray(local_points, dtype=np.float64)),
                      np.asarray(scale, dtype=np.float64), e1, e2)[-1]
    return np.exp(ln_f)


def superquadric_volume(scale: ArrayLike, eps: ArrayLike) -> float:
    """Volume 2 a1 a2 a3 e1 e2 B(e1/2 + 1, e1) B(e2/2, e2/2) (DESIGN.md; B = Beta).

    A sphere (e1 = e2 = 1) gives 4/3 π a³; e → 0 tends to the box 8 a1 a2 a3.
    """
    from scipy.special import beta

    a1, a2, a3 = (float(v) for v in scale)
    e1, e2 = (float(v) for v in eps)
    return float(2.0 * a1 * a2 * a3 * e1 * e2 * beta(e1 / 2.0 + 1.0, e1)
                 * beta(e2 / 2.0, e2 / 2.0))


def _unit_sphere(n_lat: int, n_lon: int) -> tuple[NDArray, NDArray]:
    """A closed UV sphere: unit vertices (2 + (n_lat-1) n_lon, 3) and outward faces."""
    lat = np.linspace(0.0, np.pi, n_lat + 1)[1:-1]
    lon = np.linspace(0.0, 2.0 * np.pi, n_lon, endpoint=False)
    st, ct = np.sin(lat)[:, None], np.cos(lat)[:, None]
    ring = np.stack([st * np.cos(lon), st * np.sin(lon),
                     np.broadcast_to(ct, (len(lat), n_lon))], axis=-1).reshape(-1, 3)
    verts = np.vstack([[0.0, 0.0, 1.0], ring, [0.0, 0.0, -1.0]])
    south = len(verts) - 1

    def vid(i: NDArray | int, j: NDArray | int) -> NDArray:
        return 1 + np.asarray(i) * n_lon + np.asarray(j) % n_lon

    j = np.arange(n_lon)
    faces = [np.stack([np.zeros(n_lon, int), vid(0, j), vid(0, j + 1)], axis=1)]
    i, jj = np.meshgrid(np.arange(n_lat - 2), j, indexing="ij")
    i, jj = i.ravel(), jj.ravel()
    a, b, c, d = vid(i, jj), vid(i + 1, jj), vid(i + 1, jj + 1), vid(i, jj + 1)
    faces += [np.stack([a, b, c], axis=1), np.stack([a, c, d], axis=1)]
    last = n_lat - 2
    faces.append(np.stack([np.full(n_lon, south), vid(last, j + 1), vid(last, j)], axis=1))
    return verts, np.vstack(faces).astype(np.int64)


# --------------------------------------------------------------------------- the shape

def _readonly(a: ArrayLike, shape: tuple[int, ...], name: str) -> NDArray[np.float64]:
    arr = np.array(a, dtype=np.float64)
    if arr.shape != shape or not np.isfinite(arr).all():
        raise ValueError(f"{name} must be a finite array of shape {shape}, got {arr.shape}")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class Superquadric:
    """A superellipsoid with a pose: world = R · local + t.

    Attributes
    ----------
    scale : ndarray, shape (3,)
        a1, a2, a3 (m), half-sizes along the local x, y, z.
    eps : tuple of float
        (e1, e2): e1 shapes the local z profile, e2 the x-y cross-section.
    translation : ndarray, shape (3,)
        Centre t (m).
    rotation : ndarray, shape (3, 3)
        R, columns = the local axes in the outer frame.
    diagnostics : dict
        Fit diagnostics: ``cost`` (Eq. 19 at the optimum), ``iterations`` (function
        evaluations), ``rms`` (RMS radial distance to the surface, m), ``time`` (s),
        ``n_points``, ``restarts``, ``status``.
    """

    scale: NDArray[np.float64]
    eps: tuple[float, float]
    translation: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    rotation: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))
    diagnostics: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        scale = _readonly(self.scale, (3,), "scale")
        if np.any(scale <= 0):
            raise ValueError(f"scale must be positive, got {scale.tolist()}")
        e = tuple(float(v) for v in np.asarray(self.eps, dtype=np.float64).ravel())
        if len(e) != 2 or not all(np.isfinite(e)) or min(e) <= 0:
            raise ValueError(f"eps must be two positive numbers (e1, e2), got {self.eps!r}")
        rot = _readonly(self.rotation, (3, 3), "rotation")
        if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
            raise ValueError("rotation must be a proper rotation matrix (orthonormal, det +1)")
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "eps", e)
        object.__setattr__(self, "translation",
                           _readonly(self.translation, (3,), "translation"))
        object.__setattr__(self, "rotation", rot)

    @classmethod
    def from_params(cls, params: ArrayLike, diagnostics: dict | None = None) -> Superquadric:
        """Build from Λ = (a1, a2, a3, e1, e2, px, py, pz, φ, θ, ψ), Euler intrinsic ZYX."""
        p = np.asarray(params, dtype=np.float64)
        if p.shape != (11,):
            raise ValueError(f"params must have shape (11,), got {p.shape}")
        return cls(p[:3], (p[3], p[4]), p[5:8], _rot_zyx(*p[8:11])[0], diagnostics or {})

    # -- derived quantities -------------------------------------------------------------
    @property
    def euler(self) -> NDArray[np.float64]:
        """(φ, θ, ψ) = (yaw, pitch, roll), intrinsic Z-Y-X, radians."""
        return _euler_zyx(self.rotation)

    @property
    def centroid(self) -> NDArray[np.float64]:
        """Centroid of the solid (m): its centre, by the central symmetry of F."""
        return self.translation

    @cached_property
    def volume(self) -> float:
        """Volume (m³), DESIGN.md formula."""
        return superquadric_volume(self.scale, self.eps)

    @cached_property
    def _classified(self) -> tuple[str, float]:
        return classify_primitive(self.scale, self.eps)

    @property
    def primitive(self) -> str:
        """Primitive id (one of the 13; see :func:`decomposition.classify_primitive`)."""
        return self._classified[0]

    @property
    def primitive_margin(self) -> float:
        """Exponent-plane distance to the runner-up prototype minus that to the winner."""
        return self._classified[1]

    @property
    def params(self) -> NDArray[np.float64]:
        """Λ, the 11 parameters (a1, a2, a3, e1, e2, px, py, pz, φ, θ, ψ)."""
        return np.concatenate([self.scale, self.eps, self.translation, self.euler])

    def as_vector(self) -> NDArray[np.float64]:
        """The 15 numbers of the core paper: Λ, centroid (cx, cy, cz), volume v."""
        return np.concatenate([self.params, self.centroid, [self.volume]])

    @property
    def world_T_local(self) -> NDArray[np.float64]:
        """(4, 4) pose of the superquadric frame in the outer frame."""
        out = np.eye(4)
        out[:3, :3] = self.rotation
        out[:3, 3] = self.translation
        return out

    def to_local(self, points: ArrayLike) -> NDArray[np.float64]:
        """Outer-frame points (n, 3) → superquadric frame: Rᵀ (p − t)."""
        return (check_points(points) - self.translation) @ self.rotation

    def inside_outside(self, points: ArrayLike) -> NDArray[np.float64]:
        """F at outer-frame points (n, 3) → (n,): < 1 inside, 1 on, > 1 outside."""
        return inside_outside(self.to_local(points), self.scale, self.eps)

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Boolean mask of points with F <= 1."""
        return self.inside_outside(points) <= 1.0

    def radial_distance(self, points: ArrayLike) -> NDArray[np.float64]:
        """|p_local| · |1 − F^(−e1/2)|: distance to the surface along the ray from the
        centre (m), the usual approximation of the Euclidean distance."""
        local = self.to_local(points)
        ln_f = _log_terms(local, self.scale, *self.eps)[-1]
        return np.linalg.norm(local, axis=1) * np.abs(1.0 - np.exp(-0.5 * self.eps[0] * ln_f))

    def _project_local(self, unit: NDArray) -> NDArray:
        """Scale local directions onto the surface: u / F(u)^(e1/2) (F homogeneous)."""
        ln_f = _log_terms(unit, self.scale, *self.eps)[-1]
        return unit * np.exp(-0.5 * self.eps[0] * ln_f)[:, None]

    def _local_mesh(self, resolution: int) -> tuple[NDArray, NDArray]:
        if resolution < 4:
            raise ValueError(f"resolution must be at least 4, got {resolution}")
        verts, faces = _unit_sphere(resolution, 2 * resolution)
        return self._project_local(verts * self.scale), faces

    def sample_surface(self, n: int, seed: int | None = 0,
                       resolution: int = 48) -> NDArray[np.float64]:
        """n points approximately uniform in area on the surface (outer frame, m).

        A closed mesh is built by projecting a UV sphere radially onto the surface;
        triangles are drawn with probability proportional to their area, a uniform
        barycentric point is drawn in each and projected radially back onto the exact
        surface (F = 1). The density is uniform up to the mesh's approximation of the
        surface, which the fine default grid keeps small even for sharp boxes.
        """
        if int(n) < 1:
            raise ValueError(f"n must be a positive number of points, got {n}")
        rng = np.random.default_rng(seed)
        verts, faces = self._local_mesh(resolution)
        tri = verts[faces]
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]),
                                    axis=1)
        pick = rng.choice(len(faces), size=int(n), p=area / area.sum())
        u, v = rng.random((2, int(n)))
        flip = u + v > 1.0
        u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
        t = tri[pick]
        local = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
        local = self._project_local(local)
        return local @ self.rotation.T + self.translation

    def to_mesh(self, resolution: int = 32) -> Any:
        """A closed ``trimesh.Trimesh`` of the surface in the outer frame."""
        import trimesh

        verts, faces = self._local_mesh(resolution)
        return trimesh.Trimesh(verts @ self.rotation.T + self.translation, faces,
                               process=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the 15 numbers by name, rotation, primitive and margin."""
        names = ("a1", "a2", "a3", "e1", "e2", "px", "py", "pz", "phi", "theta", "psi",
                 "cx", "cy", "cz", "volume")
        out: dict[str, Any] = {k: float(v) for k, v in zip(names, self.as_vector(), strict=True)}
        out["rotation"] = self.rotation.tolist()
        out["primitive"] = self.primitive
        out["margin"] = self.primitive_margin
        out["diagnostics"] = {k: (float(v) if isinstance(v, (float, np.floating)) else v)
                              for k, v in self.diagnostics.items()}
        return out

    def __repr__(self) -> str:
        a = ", ".join(f"{v:.4f}" for v in self.scale)
        return (f"Superquadric(scale=({a}), eps=({self.eps[0]:.3f}, {self.eps[1]:.3f}), "
                f"primitive={self.primitive!r})")


# --------------------------------------------------------------------------- fitting

class _Problem:
    """Residuals and analytic Jacobian of Eq. 19 for fixed points.

    Internal parameters x = (a1, a2, a3, e1, e2, tx, ty, tz, φ, θ, ψ) where the pose is
    relative to a reference rotation R0 (the start's principal axes): local =
    Rδ(φ, θ, ψ)ᵀ (R0ᵀ p − t). Starting from δ = 0 keeps the Euler angles away from their
    gimbal lock at θ = ±π/2. Residuals are divided by a constant s0 (the start's
    sqrt(a1 a2 a3)) so that robust-loss scales are in units of F^e1 − 1; this does not
    move the minimum.
    """

    def __init__(self, points: NDArray, r0: NDArray, s0: float) -> None:
        self.q = points @ r0  # rows R0ᵀ p
        self.inv_s0 = 1.0 / s0
        self._x: NDArray | None = None
        self._cache: tuple[NDArray, NDArray] | None = None

    def _eval(self, x: NDArray) -> tuple[NDArray, NDArray]:
        if self._x is not None and np.array_equal(x, self._x):
            assert self._cache is not None
            return self._cache
        a = x[:3]
        e1, e2 = x[3], x[4]
        rd, d_phi, d_theta, d_psi = _rot_zyx(x[8], x[9], x[10])
        d = self.q - x[5:8]
        local = d @ rd
        lx, ln_a, ln_b, ln_s, ln_g, ln_c, ln_f = _log_terms(local, a, e1, e2)
        h = np.exp(e1 * ln_f)  # F^e1
        s = np.sqrt(a[0] * a[1] * a[2]) * self.inv_s0
        r = s * (h - 1.0)

        g_f = np.exp(ln_g - ln_f)  # G/F
        c_f = np.exp(ln_c - ln_f)  # C/F
        a_s = np.exp(ln_a - ln_s)  # A/S
        b_s = 1.0 - a_s            # B/S
        hg = h * g_f
        # dH/d(local): 2 H (G/F)(A/S)/x, 2 H (G/F)(B/S)/y, 2 H (C/F)/z, with |x| floored.
        floor = C.SQ_COORD_FLOOR * a
        safe = np.where(local >= 0, 1.0, -1.0) * np.maximum(np.abs(local), floor)
        grad = np.empty_like(local)
        grad[:, 0] = 2.0 * hg * a_s / safe[:, 0]
        grad[:, 1] = 2.0 * hg * b_s / safe[:, 1]
        grad[:, 2] = 2.0 * h * c_f / safe[:, 2]
        # Points on a floored coordinate do not move F with it.
        grad[np.abs(local) < floor] = 0.0

        jac = np.empty((len(local), 11))
        # Scales: dH/da_k = -grad_k * local_k / a_k (F depends on local_k / a_k only),
        # plus the sqrt(a1 a2 a3) factor of Eq. 19.
        jac[:, 0:3] = s * (-grad * local / a + (h - 1.0)[:, None] / (2.0 * a))
        ln_x, ln_y, ln_z = lx[:, 0], lx[:, 1], lx[:, 2]
        # dH/de1 = H [ln F - (e2 G ln S + 2 C ln Z) / (e1 F)]
        jac[:, 3] = s * h * (ln_f - (e2 * g_f * ln_s + 2.0 * c_f * ln_z) / e1)
        # dH/de2 = H (G/F) [ln S - 2 (A ln X + B ln Y) / (e2 S)]
        jac[:, 4] = s * hg * (ln_s - 2.0 * (a_s * ln_x + b_s * ln_y) / e2)
        # Translation: local = (q - t) Rδ -> dH/dt = -Rδ grad.
        jac[:, 5:8] = -s * (grad @ rd.T)
        # Angles: d local / dφ = d (dRδ/dφ), etc.
        jac[:, 8] = s * np.einsum("ij,ij->i", grad, d @ d_phi)
        jac[:, 9] = s * np.einsum("ij,ij->i", grad, d @ d_theta)
        jac[:, 10] = s * np.einsum("ij,ij->i", grad, d @ d_psi)
        self._x = x.copy()
        self._cache = (r, jac)
        return r, jac

    def residuals(self, x: NDArray) -> NDArray:
        return self._eval(x)[0]

    def jacobian(self, x: NDArray) -> NDArray:
        return self._eval(x)[1]


def _eps_bounds(prior: str | None, concave: bool) -> tuple[NDArray, NDArray]:
    lo_all, hi_all = C.EPS_CONCAVE_BOUNDS if concave else C.EPS_CONVEX_BOUNDS
    if prior is None:
        return np.array([lo_all, lo_all]), np.array([hi_all, hi_all])
    # Priors paper Eq. 4: (λ4, λ5)_shape -/+ (Δ_l, Δ_u), kept inside the global range.
    centre = np.array(C.SQ_PRIOR_EPS[prior])
    lo = np.maximum(centre - np.array(C.SQ_PRIOR_DELTA_LOWER[prior]), lo_all)
    hi = np.minimum(centre + np.array(C.SQ_PRIOR_DELTA_UPPER[prior]), hi_all)
    # A fixed exponent (Δ_l = Δ_u = 0) still needs an open interval for the solver.
    hi = np.maximum(hi, lo + 1e-6)
    return lo, hi


def _right_handed(r: NDArray) -> NDArray:
    if np.linalg.det(r) < 0:
        r = r.copy()
        r[:, 0] = -r[:, 0]
    return r


def _starts(points: NDArray, prior: str | None, lo_e: NDArray, hi_e: NDArray
            ) -> list[tuple[NDArray, NDArray, NDArray]]:
    """Initial (R0, scale, eps) per start: core §3.2 (ellipsoid, centroid, inertia axes)
    with each principal axis in turn as the superquadric z, in two exponent regimes."""
    centroid = points.mean(axis=0)
    cov = np.cov((points - centroid).T)
    _, vecs = np.linalg.eigh(cov)
    starts = []
    proj = (points - centroid) @ vecs
    # Scales from the spread along the inertia axes: sqrt(3 var) is exact for the surface
    # of an ellipsoid (var = a^2/3 for points spread over the surface).
    spread = np.sqrt(3.0 * np.maximum(proj.var(axis=0), 1e-12))
    if prior is not None:
        regimes = [np.array(C.SQ_PRIOR_EPS[prior], dtype=float)]
    else:
        regimes = [np.array([1.0, 1.0]), np.array([0.3, 0.3])]  # ellipsoid; boxy
    for z_axis in (2, 1, 0):
        perm = [k for k in range(3) if k != z_axis] + [z_axis]
        r0 = _right_handed(vecs[:, perm])
        for eps in regimes:
            starts.append((r0, spread[perm], np.clip(eps, lo_e, hi_e)))
    return starts


def fit_superquadric(
    points: ArrayLike,
    prior: str | None = None,
    concave: bool = False,
    max_points: int | None = None,
    loss: str = "linear",
    random_state: int | None = 0,
    *,
    f_scale: float = 0.1,
    max_nfev: int = 200,
) -> Superquadric:
    """Fit a superquadric to points by core Eq. 19.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Points of one part (m), n ≥ 11 (``kb.constants.SQ_MIN_POINTS`` is what
        :func:`decompose` asks for).
    prior : {None, "cylinder", "box", "sphere"}
        Shape prior of the priors paper Eq. 4: the exponents are bounded to the class
        prototype ((0.1, 1.0), (0.1, 0.1), (1.0, 1.0)) minus/plus the deltas of
        ``kb.constants.SQ_PRIOR_DELTA_LOWER/UPPER``.
    concave : bool
        Allow exponents up to 4.0 (the concave classes); default [0.1, 1.9].
    max_points : int or None
        Fit on a seeded subsample of at most this many points; ``None`` = 300, or 50
        with a prior (priors paper Section VI: 50 suffice with a prior).
    loss : {"linear", "soft_l1", "huber", "cauchy"}
        ``least_squares`` loss; the robust ones down-weight outliers, with ``f_scale``
        in units of F^e1 − 1 (0.1 ≈ a point 5 % of the size off the surface).
    random_state : int or None
        Seed of the subsample.
    max_nfev : int
        Function evaluations per start.

    Returns
    -------
    Superquadric
        With ``diagnostics`` (cost of Eq. 19, iterations, RMS radial distance, …).

    Notes
    -----
    Starts (core §3.2): e1 = e2 = 1, the centroid, scales and axes from the inertia
    (covariance) matrix. Because the superquadric's z axis is special (e1 acts along it),
    each of the three principal axes is tried as z, and without a prior a second, boxy
    start (e = 0.3) avoids the ellipsoid local minimum of box-like parts. Every start is
    run briefly, the best two are refined, and the lowest Eq. 19 cost wins.
    """
    from scipy.optimize import least_squares

    t_start = time.perf_counter()
    if prior is not None and prior not in C.SQ_PRIOR_EPS:
        raise ValueError(f"unknown prior {prior!r}; valid priors: none, {', '.join(PRIORS)}")
    if loss not in _LOSSES:
        raise ValueError(f"unknown loss {loss!r}; valid losses: {', '.join(_LOSSES)}")
    pts = check_points(points, "points", min_points=11)
    if max_points is None:
        max_points = C.SQ_MAX_POINTS_PRIOR if prior is not None else C.SQ_MAX_POINTS
    if max_points < 11:
        raise ValueError(f"max_points must be at least 11 (11 parameters), got {max_points}")
    check_degenerate(pts)
    if len(pts) > max_points:
        rng = np.random.default_rng(random_state)
        pts = pts[rng.choice(len(pts), size=max_points, replace=False)]

    lo_e, hi_e = _eps_bounds(prior, concave)
    centroid = pts.mean(axis=0)
    extent = float(np.ptp(pts, axis=0).max())
    starts = _starts(pts, prior, lo_e, hi_e)
    a_lo, a_hi = max(1e-6, 1e-3 * extent), 2.0 * extent

    runs = []
    for r0, scale0, eps0 in starts:
        s0 = float(np.sqrt(np.prod(np.clip(scale0, a_lo, a_hi))))
        prob = _Problem(pts, r0, s0)
        t0 = centroid @ r0
        x0 = np.concatenate([np.clip(scale0, a_lo * 1.001, a_hi * 0.999), eps0, t0,
                             np.zeros(3)])
        lb = np.concatenate([[a_lo] * 3, lo_e, t0 - extent, [-np.inf] * 3])
        ub = np.concatenate([[a_hi] * 3, hi_e, t0 + extent, [np.inf] * 3])
        x0 = np.clip(x0, lb, ub)
        runs.append((prob, r0, s0, x0, lb, ub))

    def solve(run: tuple, x0: NDArray, nfev: int) -> Any:
        prob, _, _, _, lb, ub = run
        return least_squares(prob.residuals, x0, jac=prob.jacobian, bounds=(lb, ub),
                             method="trf", loss=loss, f_scale=f_scale, max_nfev=nfev,
                             x_scale="jac", xtol=1e-10, ftol=1e-10, gtol=1e-10)

    # Short runs from every start, then refine the two most promising.
    n_probe = min(12, max_nfev)
    probes = [solve(run, run[3], n_probe) for run in runs]
    order = np.argsort([p.cost for p in probes])
    total_nfev = sum(p.nfev for p in probes)
    best = None
    for k in order[:2]:
        res = solve(runs[k], probes[k].x, max_nfev)
        total_nfev += res.nfev
        # Compare starts on the objective minimised (robust or not), rescaled by s0^2.
        objective = 2.0 * float(res.cost) * runs[k][2] ** 2
        if best is None or objective < best[0]:
            best = (objective, k, res)
    assert best is not None
    _, k, res = best
    cost = float(np.sum(res.fun**2)) * runs[k][2] ** 2  # Eq. 19 at the optimum (m^3)
    r0 = runs[k][1]
    x = res.x
    rotation = r0 @ _rot_zyx(x[8], x[9], x[10])[0]
    sq = Superquadric(x[:3], (x[3], x[4]), r0 @ x[5:8], rotation)
    rms = float(np.sqrt(np.mean(sq.radial_distance(pts) ** 2)))
    diagnostics = {
        "cost": cost,
        "iterations": int(total_nfev),
        "rms": rms,
        "time": time.perf_counter() - t_start,
        "n_points": len(pts),
        "restarts": len(runs),
        "status": int(res.status),
        "points_centroid": centroid.tolist(),
    }
    return Superquadric(sq.scale, sq.eps, sq.translation, sq.rotation, diagnostics)


def check_degenerate(points: NDArray, rtol: float = 1e-6) -> None:
    """Raise ``ValueError`` for clouds with no volume: identical, collinear or planar.

    Judged from the singular values of the centred cloud relative to the largest.
    """
    centred = points - points.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    if sv[0] <= 1e-12:
        raise ValueError("all points are identical; a superquadric needs a 3-D spread of "
                         "points")
    if sv[1] <= rtol * sv[0]:
        raise ValueError("the points are collinear; a superquadric needs a 3-D spread of "
                         "points")
    if sv[2] <= rtol * sv[0]:
        raise ValueError("the points are planar; a superquadric needs a 3-D spread of points "
                         "(check the cloud is not a single face or a table plane)")
