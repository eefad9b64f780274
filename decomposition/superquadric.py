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

with a batched numpy Levenberg–Marquardt (all starts in one array, bounds on the scales,
exponents and centre by projection) and an analytic Jacobian; optionally a support plane
(the table under an object) bounds the solid from below through its closed-form support
function. Exponent bounds follow the
core paper (convex e < 2: [0.1, 1.9]; concave up to 4.0 on request) or a shape prior
(priors paper Eq. 4).
"""

from __future__ import annotations

import functools
import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C

from .primitives import classify_primitive
from .segmentation import check_points

__all__ = [
    "PRIORS",
    "Superquadric",
    "fit_superquadric",
    "fit_superquadrics",
    "inside_outside",
    "superquadric_volume",
]

logger = logging.getLogger(__name__)

PRIORS: tuple[str, ...] = tuple(C.SQ_PRIOR_EPS)
_LOSSES = ("linear", "soft_l1", "huber", "cauchy")
# Exponent starts without a prior: the paper's ellipsoid, a boxy one and a pointy-profile,
# square-section one (each a basin the others miss on some shapes).
_REGIMES: tuple[tuple[float, float], ...] = ((1.0, 1.0), (0.3, 0.3), (1.5, 0.3))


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


def _support(scale: NDArray, eps: NDArray, d: NDArray, grad: bool = False) -> Any:
    """Support function h(d) = max d · l over the solid F(l) <= 1 (local frame), for
    candidates: scales (s, 3), exponents (s, 2), directions (s, 3).

    F <= 1 is the unit ball of the nested norm ((|x/a1|^p2 + |y/a2|^p2)^(p1/p2) +
    |z/a3|^p1)^(1/p1), p = 2/e; its support function is the dual norm of a ∘ d, nested
    alike with the dual exponents q = p / (p − 1) = 2 / (2 − e)::

        h = ((|a1 d1|^q2 + |a2 d2|^q2)^(q1/q2) + |a3 d3|^q1)^(1/q1)

    (an ellipsoid's sqrt(Σ (a_k d_k)²) at e = 1, a box's Σ |a_k d_k| as e → 0). Exponents
    above ``SQ_SUPPORT_EPS_MAX`` are taken at it: a concave shape (e > 2) reaches as far
    as its convex hull, whose support is that of e = 2 (q = ∞, max_k |a_k d_k|), which
    q = 2 / (2 − 1.9) = 20 overestimates by at most 3^(1/20) − 1 = 6 %.

    Returns h (s,), or with ``grad`` also dh/da (s, 3), dh/de (s, 2) and dh/dd (s, 3).
    Computed on β = |b| / max|b|, floored at 1e-12 (h is homogeneous of degree 1 in
    b = a ∘ d, its gradient of degree 0), so that no power underflows.
    """
    e_cap = C.SQ_SUPPORT_EPS_MAX
    q = 2.0 / (2.0 - np.minimum(eps, e_cap))
    q1, q2 = q[:, 0], q[:, 1]
    b = scale * d
    m = np.abs(b).max(axis=1)
    beta = np.abs(b)
    beta /= m[:, None]
    np.maximum(beta, 1e-12, out=beta)                         # β^20 >= 1e-240
    pw = np.power(beta, q[:, [1, 1, 0]])                      # β1^q2, β2^q2, β3^q1
    u = pw[:, 0] + pw[:, 1]
    h2 = np.power(u, 1.0 / q2)                                # (β1^q2 + β2^q2)^(1/q2)
    t1 = np.power(h2, q1)
    v = t1 + pw[:, 2]
    hn = np.power(v, 1.0 / q1)
    if not grad:
        return m * hn
    h = m * hn
    # dh/db_k = h'^(1−q1) H2^(q1−q2) β_k^(q2−1) (k = 1, 2), h'^(1−q1) β3^(q1−1) (k = 3):
    # β_k^(q−1) = β_k^q / β_k.
    outer = hn / v                                            # h'^(1−q1) = h' / v
    dh_db = pw / beta
    dh_db[:, :2] *= (outer * t1 / u)[:, None]                 # H2^(q1−q2) = t1 / u
    dh_db[:, 2] *= outer
    dh_db *= np.sign(b)
    # d ln h / d q1 and / d q2 (through H2), then dq/de = q² / 2.
    ln_beta = np.log(beta)
    ln_u, ln_v, ln_h2 = np.log(u), np.log(v), np.log(h2)
    dln_q1 = -ln_v / q1**2 + (t1 * ln_h2 + pw[:, 2] * ln_beta[:, 2]) / (q1 * v)
    dln_h2_q2 = -ln_u / q2**2 + np.einsum("sk,sk->s", pw[:, :2], ln_beta[:, :2]) / (q2 * u)
    dh_de = np.stack([dln_q1, (t1 / v) * dln_h2_q2], axis=1) * h[:, None] * 0.5 * q**2
    dh_de *= eps < e_cap
    return h, dh_db * d, dh_de, dh_db * scale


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

    def support(self, direction: ArrayLike) -> float:
        """max over the solid of direction · p (m, outer frame): how far the solid reaches
        along a unit direction; −support(−u) is its lowest point along u (the closed form of
        ``_support``)."""
        u = np.asarray(direction, dtype=np.float64).reshape(3)
        norm = float(np.linalg.norm(u))
        if not np.isfinite(norm) or norm == 0.0:
            raise ValueError(f"direction must be a finite non-zero 3-vector, got {u.tolist()}")
        u = u / norm
        h = _support(self.scale[None], np.array([self.eps]), (u @ self.rotation)[None])
        return float(h[0] + u @ self.translation)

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

def _rodrigues(omega: NDArray) -> NDArray:
    """exp([ω]×) for a batch of rotation vectors (s, 3) → (s, 3, 3):
    I + sin θ K + (1 − cos θ) K², K = [ω/θ]×, written as c I + s K + (1 − c) k kᵀ."""
    angle = np.sqrt(np.einsum("ij,ij->i", omega, omega))
    axis = omega / np.maximum(angle, 1e-300)[:, None]
    sin, cos = np.sin(angle)[:, None], np.cos(angle)
    out = ((1.0 - cos)[:, None, None] * axis[:, :, None]) * axis[:, None, :]
    out[:, _DIAG, _DIAG] += cos[:, None]
    # The skew part s K, (s, 9) raveled: +s k at (2,1), (0,2), (1,0), −s k at (1,2), (2,0),
    # (0,1) for k = (kx, ky, kz).
    sk = sin * axis
    flat = out.reshape(-1, 9)
    flat[:, _SKEW_PLUS] += sk
    flat[:, _SKEW_MINUS] -= sk
    return out


_DIAG = np.arange(3)
_SKEW_PLUS = np.array([7, 2, 3])    # raveled (2, 1), (0, 2), (1, 0)
_SKEW_MINUS = np.array([5, 6, 1])   # raveled (1, 2), (2, 0), (0, 1)
_DIAG11 = np.arange(11)
# The extent rows' local axis k = m mod 3 per row m, and the Levi-Civita symbols
# ε[j, k_m, i] of the cross products (e_k × l)_j = ε_jki l_i.
_K6 = np.array([0, 1, 2, 0, 1, 2])
_M6 = np.arange(6)
_LEVI_CIVITA = np.zeros((3, 3, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _LEVI_CIVITA[_i, _j, _k], _LEVI_CIVITA[_i, _k, _j] = 1.0, -1.0
_EPS6 = _LEVI_CIVITA[:, _K6, :].transpose(1, 0, 2)  # (6, 3, 3): [m, j, i] = ε[j, k_m, i]
# Row m's cross product (e_k × l)_j has one term, sign _CROSS_S[m, j] times l_i,
# i = _CROSS_I[m, j] (0 and any i where j = k).
_CROSS_I = np.abs(_EPS6).argmax(axis=2)
_CROSS_S = _EPS6.sum(axis=2)
_DA6 = np.repeat([1.0, -C.SQ_EXTENT_ONE_SIDED], 3)  # d over_m / d a_{k_m}


@dataclass
class _Batch:
    """Residuals and analytic Jacobian of Eq. 19 (or the radial distance) for a batch of
    candidate superquadrics fitted to the same points.

    Each candidate s has x_s = (a1, a2, a3, e1, e2, tx, ty, tz) and a rotation R_s
    (world = R local + t). The Jacobian's last three columns are a rotation increment ω
    on the right, R ← R exp([ω]×): local → local + local × ω, so dr/dω = ∇_l r × l.
    Working on the rotation itself (not Euler angles) has no gimbal lock; the Euler
    angles of Λ are read off the final R.

    Residuals (point rows), divided by a constant s0 per candidate (the start's
    sqrt(a1 a2 a3), or its mean scale for the radial stage), which does not move the
    minimum and keeps robust-loss scales in units of F^e1 − 1:

    * Eq. 19: ``sqrt(a1 a2 a3) (F^e1 − 1)``;
    * radial: ``|l| (1 − F^(−e1/2))``, the distance to the surface along the ray from
      the centre — linear in a point's distance from the surface, so that noise does
      not bias the scales as the F^e1 − 1 of Eq. 19 does.

    With ``extent_weight > 0`` six rows follow. Three are ``w · max(0, a_k − (1 + μ_k)
    m_k)`` with m_k = max_i |l_ik| the data's reach along local axis k: they bound each
    scale by the extent of the points (the dimension bounds "from the volume occupancy"
    of priors paper Section IV-A, in the moving superquadric frame), so that a fit of an
    open slice — the middle of a cylinder, a single view — cannot grow along the open
    direction. A true superquadric never violates them (every axis has an extreme point
    on the visible side of a convex shape). Three more are ``w · max(0, −o_k − δ a_k)``
    with o_k = max_i (−σ_k l_ik) the reach on the other side of the centre (σ_k the sign
    of the extreme point): they keep the centre within δ a_k of the points, which a view
    of a symmetric shape always satisfies (its silhouette crosses every central plane)
    and an end slice fitted as part of a longer shape does not.

    With a ``support`` plane (n, c), one more row ``w_s · max(0, c − (n · t − h(Rᵀ n)))``
    keeps the solid in the half-space n · p >= c: its lowest point along n, through the
    support function h of ``_support``. A view of an object on a table sees its top and
    one side, never its bottom, and the extent rows measure the reach from the fitted
    centre, which can sink below the table with the solid around it.
    """

    points_t: NDArray          # (3, n) shared points, or (s, 3, n) one set per candidate
    s0: NDArray                # (s,) residual unit per candidate
    extent_weight: float | NDArray = 0.0  # w, or one per candidate (s, 1)
    extent_margin: float | NDArray = 0.0  # μ, one per local axis (3,) or (s, 3)
    radial: bool = False
    mask: NDArray | None = None  # (s, n) 1 for a point row, 0 for padding; None = all 1
    # Precision of the per-point work (float32: about twice as fast for exp / log); the
    # residuals and the Jacobian are returned in float64 either way.
    dtype: type = np.float64
    support: NDArray | None = None  # (4,): unit normal n and offset c, or None
    support_weight: float | NDArray = 0.0  # w_s, or one per candidate (s, 1)

    def __post_init__(self) -> None:
        self.points_t = np.asarray(self.points_t, dtype=self.dtype)
        if self.points_t.ndim == 2:
            self.points_t = self.points_t[None]
        # Per-batch constants: 1/s0 times the row mask (padded rows have residual and
        # Jacobian 0), whether the six extent rows are on, their weight and growth.
        s = len(self.s0)
        inv_s0 = (1.0 / np.asarray(self.s0, dtype=np.float64))[:, None]
        if self.mask is not None:
            inv_s0 = inv_s0 * self.mask
        self._inv_s0 = inv_s0.astype(self.dtype)
        self._extra = 6 if np.any(np.asarray(self.extent_weight) > 0) else 0
        self._weight = np.array(np.broadcast_to(self.extent_weight, (s, 1)), dtype=np.float64)
        self._grow = 1.0 + np.array(np.broadcast_to(self.extent_margin, (s, 3)),
                                    dtype=np.float64)
        self._sup = self.support is not None and bool(np.any(
            np.asarray(self.support_weight) > 0))
        self._sup_weight = np.array(np.broadcast_to(self.support_weight, (s, 1)),
                                    dtype=np.float64)[:, 0]

    def take(self, sel: NDArray) -> _Batch:
        """The batch of the candidates ``sel`` (indices)."""
        def per(a: Any) -> Any:
            return a[sel] if isinstance(a, np.ndarray) and a.ndim == 2 else a

        pts = self.points_t if len(self.points_t) == 1 else self.points_t[sel]
        return _Batch(pts, self.s0[sel], per(self.extent_weight), per(self.extent_margin),
                      self.radial, None if self.mask is None else self.mask[sel], self.dtype,
                      self.support, per(self.support_weight))

    def evaluate(self, x: NDArray, rot: NDArray, jac: bool | str = True,
                 sel: NDArray | None = None) -> tuple[NDArray, Any, NDArray]:
        """Residuals (s, n + m), Jacobian transposed (s, 11, n + m) and F^e1 (s, n); m
        = 6 extent rows (if on) + 1 support row (if on).

        ``x`` (s, ≥ 8) and ``rot`` (s, 3, 3) are the candidates' states; with ``sel``
        (indices) they are those of the batch's candidates ``sel`` only (the others are
        not evaluated). ``jac=False`` skips the Jacobian (None); ``jac="lazy"`` returns a
        function that computes it from this evaluation's intermediates (for a step that
        is accepted), of every evaluated candidate or of the positions ``sub`` among them.
        """
        pts = self.points_t if sel is None or len(self.points_t) == 1 else self.points_t[sel]
        inv_s0 = self._inv_s0 if sel is None else self._inv_s0[sel]
        k = len(x)
        xf = x[:, :8].astype(self.dtype)
        a = xf[:, :3, None]
        e1, e2 = xf[:, 3, None], xf[:, 4, None]
        rot_f = rot.astype(self.dtype, copy=False)
        local = np.matmul(rot_f.transpose(0, 2, 1), pts - xf[:, 5:8, None])  # Rᵀ (p − t)
        abs_l = np.abs(local)
        lx = np.divide(abs_l, a)
        np.maximum(lx, C.SQ_COORD_FLOOR, out=lx)
        np.log(lx, out=lx)
        # A = (|x|/a1)^(2/e2), B, G = S^(e2/e1) and C may overflow (|x|/a up to 1e4,
        # exponents up to 20): S and F are summed in log space, ln(u + v) = max +
        # ln(1 + q), q = exp(−|ln u − ln v|) <= 1; A/S = 1/(1 + q) if A >= B, else
        # q/(1 + q) = 1 − 1/(1 + q): 1/2 ± (1/(1 + q) − 1/2), the sign that of ln A − ln B.
        two_e2 = 2.0 / e2
        ln_a = two_e2 * lx[:, 0]
        ln_b = two_e2 * lx[:, 1]
        ln_s, one_q, diff_ab = _log_add(ln_a, ln_b)
        a_s = np.divide(1.0, one_q, out=ln_a)                # A/S; B/S = 1 − A/S
        a_s -= 0.5
        np.copysign(a_s, diff_ab, out=a_s)
        a_s += 0.5
        ln_g = (e2 / e1) * ln_s
        ln_c = (2.0 / e1) * lx[:, 2]
        ln_f, one_qf, diff = _log_add(ln_g, ln_c)
        h = e1 * ln_f
        np.exp(h, out=h)                                     # F^e1
        n = local.shape[2]
        extra = self._extra
        r = np.empty((k, n + extra + self._sup))
        norm = inv_sqrt = w_dist = s = None
        if self.radial:
            norm = np.sqrt(np.einsum("sjn,sjn->sn", local, local))
            inv_sqrt = np.maximum(h, 1e-8)
            np.sqrt(inv_sqrt, out=inv_sqrt)
            np.divide(1.0, inv_sqrt, out=inv_sqrt)
            w_dist = 1.0 - inv_sqrt
            np.multiply(norm * w_dist, inv_s0, out=r[:, :n])
        else:
            s = np.sqrt(xf[:, 0] * xf[:, 1] * xf[:, 2])[:, None] * inv_s0
            np.multiply(s, h - 1.0, out=r[:, :n])           # Eq. 19
        ext = None
        if extra:
            grow = self._grow if sel is None else self._grow[sel]
            weight = self._weight if sel is None else self._weight[sel]
            # The reach along each local axis and the reach on the other side of the
            # centre, max_i (−σ_k l_ik) with σ_k the sign of the extreme point: below
            # −δ a_k the points lie all on one side of the centre (a slice fitted as
            # part of a longer shape); never for a view of a symmetric shape, whose
            # silhouette crosses every central plane.
            l_hi, neg_lo = local.max(axis=2), -local.min(axis=2)          # (s, 3)
            over = np.empty((k, 6))
            over[:, :3] = x[:, :3] - grow * np.maximum(l_hi, neg_lo)
            over[:, 3:] = -np.minimum(l_hi, neg_lo) - C.SQ_EXTENT_ONE_SIDED * x[:, :3]
            np.multiply(weight, np.maximum(over, 0.0), out=r[:, n:n + 6])
            ext = (l_hi >= neg_lo, over, grow, weight)
        sup = None
        if self._sup:
            sup_w = self._sup_weight if sel is None else self._sup_weight[sel]
            d_n, depth = self._support_depth(x, rot)
            np.multiply(sup_w, np.maximum(depth, 0.0), out=r[:, -1])
            sup = (x, d_n, depth, sup_w)
        if not jac:
            return r, None, h

        parts = (xf, rot_f, inv_s0, local, abs_l, lx, a_s, ln_s, diff, one_qf, ln_f, h,
                 norm, inv_sqrt, w_dist, s)

        def jacobian(sub: NDArray | None = None) -> NDArray:
            if sup is not None:  # the support row's, for the candidates asked for only
                sup_sub = sup if sub is None else [v[sub] for v in sup]
                sup_jac = self._support_jacobian(*sup_sub)
            else:
                sup_jac = None
            if sub is None:
                return self._jacobian(*parts, ext, sup_jac)
            return self._jacobian(*[None if v is None else v[sub] for v in parts],
                                  None if ext is None else [v[sub] for v in ext], sup_jac)

        return r, (jacobian if jac == "lazy" else jacobian()), h

    def _support_depth(self, x: NDArray, rot: NDArray) -> tuple[NDArray, NDArray]:
        """Rᵀ n (s, 3) and the solid's depth below the plane, c − n · t + h(Rᵀ n) (s,)."""
        normal, offset = self.support[:3], self.support[3]
        d = np.matmul(normal, rot)                                  # Rᵀ n
        return d, offset - x[:, 5:8] @ normal + _support(x[:, :3], x[:, 3:5], d)

    def _support_jacobian(self, x: NDArray, d: NDArray, depth: NDArray,
                          weight: NDArray) -> NDArray | None:
        """The support row's Jacobian (s, 11), None where no candidate is below."""
        below = np.flatnonzero(depth > 0)
        if not len(below):
            return None
        d = d[below]
        _, dh_da, dh_de, dh_dd = _support(x[below, :3], x[below, 3:5], d, grad=True)
        sub = np.empty((len(below), 11))
        sub[:, :3], sub[:, 3:5], sub[:, 5:8] = dh_da, dh_de, -self.support[:3]
        # d' = d + d × ω under R <- R exp([ω]×): dh/dω = ∇_d h × d.
        g, dx, dy, dz = dh_dd, d[:, 0], d[:, 1], d[:, 2]
        sub[:, 8] = g[:, 1] * dz - g[:, 2] * dy
        sub[:, 9] = g[:, 2] * dx - g[:, 0] * dz
        sub[:, 10] = g[:, 0] * dy - g[:, 1] * dx
        row = np.zeros((len(x), 11))
        row[below] = sub * weight[below, None]
        return row

    def _jacobian(self, x: NDArray, rot: NDArray, inv_s0: NDArray, local: NDArray,
                  abs_l: NDArray, lx: NDArray, a_s: NDArray, ln_s: NDArray,
                  diff: NDArray, one_qf: NDArray, ln_f: NDArray, h: NDArray,
                  norm: NDArray | None, inv_sqrt: NDArray | None, w_dist: NDArray | None,
                  s: NDArray | None, ext: Any, sup: NDArray | None = None) -> NDArray:
        a = x[:, :3, None]
        e1, e2 = x[:, 3, None], x[:, 4, None]
        k, n = len(x), local.shape[2]
        extra = (6 if ext is not None else 0) + self._sup
        # G/F = 1/(1 + q) if G >= C else q/(1 + q); C/F = 1 − G/F (as A/S above).
        g_f = np.divide(1.0, one_qf)
        g_f -= 0.5
        np.copysign(g_f, diff, out=g_f)
        g_f += 0.5
        h2 = 2.0 * h
        hg2 = h2 * g_f
        # dH/d ln|l_k| = −dH/d ln a_k per axis: 2 H (G/F)(A/S), 2 H (G/F)(B/S), 2 H (C/F).
        w = np.empty_like(local)
        np.multiply(hg2, a_s, out=w[:, 0])
        np.subtract(hg2, w[:, 0], out=w[:, 1])
        np.subtract(h2, hg2, out=w[:, 2])
        grad = np.maximum(abs_l, C.SQ_COORD_FLOOR * a)
        np.copysign(grad, local, out=grad)
        np.divide(w, grad, out=grad)                         # dH/d local
        # dH/de1 = H [ln F − (e2 (G/F) ln S + 2 (C/F) ln Z) / e1]
        dh_e1 = h * (ln_f - (e2 * g_f * ln_s + 2.0 * (1.0 - g_f) * lx[:, 2]) / e1)
        # dH/de2 = H (G/F) [ln S − 2 ((A/S) ln X + (B/S) ln Y) / e2]
        dh_e2 = 0.5 * hg2 * (ln_s - 2.0 * (lx[:, 1] + a_s * (lx[:, 0] - lx[:, 1])) / e2)
        jt = np.empty((k, 11, n + extra))
        if self.radial:
            # d = |l| (1 − H^(−1/2)): dd = (1 − H^(−1/2)) d|l| + |l| H^(−3/2) / 2 dH,
            # and dH/da_k = −w_k / a_k.
            u = 0.5 * norm * inv_sqrt * inv_sqrt * inv_sqrt * inv_s0
            np.multiply(w, -u[:, None] / a, out=jt[:, 0:3, :n])
            np.multiply(u, dh_e1, out=jt[:, 3, :n])
            np.multiply(u, dh_e2, out=jt[:, 4, :n])
            g_pose = grad
            g_pose *= u[:, None]
            g_pose += (w_dist * inv_s0 / np.maximum(norm, 1e-12))[:, None] * local
        else:
            # plus the derivative of the sqrt(a1 a2 a3) factor of Eq. 19:
            # s (dH/da_k + (H − 1) / (2 a_k)) = s / a_k ((H − 1) / 2 − w_k).
            w -= (0.5 * (h - 1.0))[:, None]
            np.multiply(w, -s[:, None] / a, out=jt[:, 0:3, :n])
            np.multiply(s, dh_e1, out=jt[:, 3, :n])
            np.multiply(s, dh_e2, out=jt[:, 4, :n])
            g_pose = grad
            g_pose *= s[:, None]
        np.negative(np.matmul(rot, g_pose), out=jt[:, 5:8, :n])  # local = Rᵀ (p − t)
        # ∇ · (l × ω) = ω · (∇ × l)
        gx, gy, gz = g_pose[:, 0], g_pose[:, 1], g_pose[:, 2]
        lxx, lyy, lzz = local[:, 0], local[:, 1], local[:, 2]
        np.multiply(gy, lzz, out=jt[:, 8, :n])
        jt[:, 8, :n] -= gz * lyy
        np.multiply(gz, lxx, out=jt[:, 9, :n])
        jt[:, 9, :n] -= gx * lzz
        np.multiply(gx, lyy, out=jt[:, 10, :n])
        jt[:, 10, :n] -= gy * lxx
        if self._sup:
            jt[:, :, -1] = 0.0 if sup is None else sup
        if ext is None:
            return jt
        pos, over, grow, weight = ext
        violated = over > 0
        if not violated.any():  # about half the calls: six zero rows
            jt[:, :, n:n + 6] = 0.0
            return jt
        # The six extent rows at once: row m bounds local axis k = m mod 3 through
        # the extreme point along it (m < 3) or the farthest on the other side.
        i_hi, i_lo = local.argmax(axis=2), local.argmin(axis=2)
        idx = np.concatenate([np.where(pos, i_hi, i_lo), np.where(pos, i_lo, i_hi)],
                             axis=1)                                  # (s, 6)
        sign = np.where(pos, 1.0, -1.0)
        sgn = np.concatenate([sign, -sign], axis=1)
        wt = weight * np.concatenate([grow, np.ones((k, 3))], axis=1)
        ext_t = np.zeros((k, 11, 6))
        # over_m = da_m a_k − g_m reach_m (+ const), da = 1 or −δ.
        ext_t[:, _K6, _M6] = weight * _DA6
        # reach_m = sgn_m l_k: −d reach/dt = sgn_m R[:, k]; d reach/dω = sgn_m e_k × l.
        wsgn = wt * sgn
        ext_t[:, 5:8, :] = wsgn[:, None, :] * rot[:, :, _K6]
        # (e_k × l)_j = ε_jki l_i: one component of l per j, gathered with its sign.
        l_ext = local[np.arange(k)[:, None, None], _CROSS_I, idx[:, :, None]]  # (s, 6, 3)
        ext_t[:, 8:11, :] = (l_ext * (_CROSS_S * -wsgn[:, :, None])).transpose(0, 2, 1)
        ext_t *= violated[:, None, :]
        jt[:, :, n:n + 6] = ext_t
        return jt


def _log_add(ln_u: NDArray, ln_v: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """ln(u + v) = max + ln(1 + q), q = exp(−|ln u − ln v|) <= 1, from ln u and ln v;
    also ``1 + q`` and ``ln u − ln v`` (new arrays, the inputs untouched)."""
    diff = ln_u - ln_v
    one_q = np.abs(diff)
    np.negative(one_q, out=one_q)
    np.exp(one_q, out=one_q)
    one_q += 1.0
    total = np.maximum(ln_u, ln_v)
    total += np.log(one_q)
    return total, one_q, diff


def _robust(loss: str, r2: NDArray) -> tuple[NDArray, NDArray]:
    """ρ(z) and ρ'(z) of scipy's losses, z = (r / f_scale)²."""
    if loss == "soft_l1":
        t = np.sqrt(1.0 + r2)
        return 2.0 * (t - 1.0), 1.0 / t
    if loss == "huber":
        t = np.sqrt(np.maximum(r2, 1.0))
        return np.where(r2 <= 1.0, r2, 2.0 * t - 1.0), 1.0 / t
    if loss == "cauchy":
        return np.log1p(r2), 1.0 / (1.0 + r2)
    return r2, np.ones_like(r2)


@dataclass
class _LMResult:
    x: NDArray            # (s, 8) a, e, t
    rot: NDArray          # (s, 3, 3)
    cost: NDArray         # (s,) ½ Σ loss, in residual units
    evaluations: NDArray  # (g,) candidate-evaluations per group (one per candidate a call)
    status: NDArray       # (s,) 0 budget, 1 cost change, 2 step size, 3 exact, −1 dropped


def _levenberg_marquardt(
    batch: _Batch, x: NDArray, rot: NDArray, lb: NDArray, ub: NDArray,
    max_iter: int | ArrayLike, *, loss: str = "linear", f_scale: float = 1.0,
    schedule: tuple[tuple[int, int], ...] = (), exact_rms: float = 0.0,
    groups: NDArray | None = None,
) -> _LMResult:
    """Batched Levenberg–Marquardt over candidates, in groups fitted to the same points.

    Marquardt damping (A + λ diag A) δ = −g with A = J̃ᵀJ̃, g = J̃ᵀr̃ (robust losses by
    iteratively reweighted rows, J̃ = sqrt(ρ') J: the exact gradient of the robust cost,
    the Gauss–Newton Hessian of it); λ by Nielsen's gain-ratio rule. Box bounds on
    (a, e, t) by projection: variables on a bound whose gradient pushes outward are held
    (their rows of the system fixed to δ = 0), the step is clipped into the box and its
    predicted decrease computed for the clipped step. All candidates' 11 × 11 systems are
    solved in one batched ``np.linalg.solve``.

    A candidate stops when an accepted step lowers its cost by less than
    ``SQ_LM_FTOL`` relative, when its step is below ``SQ_LM_XTOL`` relative, or when its
    point residuals are within ``exact_rms`` (RMS of F^e1 − 1, over 2 ≈ the relative
    radial distance; 0 = off): then every candidate stops (an exact fit cannot be
    beaten). ``schedule`` drops losers: ``(iteration, keep)`` keeps the ``keep`` lowest
    costs · s0² (comparable across candidates) after that many iterations.

    ``groups`` (s,) numbers the candidates' groups 0 … g − 1 (default: one group): the
    starts of one point set each, several sets solved in one batch (``batch`` holds each
    candidate's points, padded rows masked out). The schedule, the exact-fit stop and
    the iteration cap (``max_iter``, one or one per group) act within a group, so each
    group's result is that of the group solved alone. ``lb``, ``ub``: (8,) or (s, 8).
    """
    s = len(x)
    out_x, out_rot = x.copy(), rot.copy()
    out_cost = np.zeros(s)
    out_evals = np.zeros(s, dtype=int)
    status = np.zeros(s, dtype=int)
    n = batch.points_t.shape[2]
    f2 = f_scale**2
    gid = np.zeros(s, dtype=int) if groups is None else np.asarray(groups, dtype=int)
    gid_all = gid
    n_groups = int(gid.max()) + 1
    budget = np.broadcast_to(np.asarray(max_iter, dtype=int), (n_groups,))
    caps = {int(b) for b in budget}

    def cost_of(r: NDArray) -> tuple[NDArray, NDArray | None]:
        if loss == "linear":
            return 0.5 * np.einsum("ij,ij->i", r, r), None
        rho, drho = _robust(loss, r[:, :n] ** 2 / f2)
        c = 0.5 * (f2 * rho.sum(axis=1) + np.einsum("ij,ij->i", r[:, n:], r[:, n:]))
        return c, drho

    def normal_equations(jt: NDArray, r: NDArray, wts: NDArray | None
                         ) -> tuple[NDArray, NDArray]:
        """A = J̃ᵀJ̃ (k, 11, 11) and g = J̃ᵀr̃ (k, 11); scales a fresh ``jt`` in place."""
        if wts is not None:
            sw = np.sqrt(wts)
            jt[:, :, :n] *= sw[:, None, :]
            r = r.copy()
            r[:, :n] *= sw
        return (np.matmul(jt, jt.transpose(0, 2, 1)),
                np.matmul(jt, r[:, :, None])[:, :, 0])

    # Working arrays hold the candidates still in the race (ids); a candidate that has
    # converged stays in them with its step forced to 0 (it still ranks in the schedule
    # and the exact-fit test) until a schedule drop compacts the race; only the running
    # ones are evaluated. Only the normal equations of the current points are kept, not
    # their residuals or Jacobians. x carries the 11 unknowns of a step, the last three
    # (the rotation increment) always 0 between steps.
    ids = np.arange(s)
    x11 = np.zeros((s, 11))
    x11[:, :8] = x
    rot = rot.copy()
    r, jt, h = batch.evaluate(x11, rot)
    cost, wts = cost_of(r)
    a_mat, grad = normal_equations(jt, r, wts)
    del jt, r, wts
    n_evals = np.ones(s, dtype=int)
    lam = np.full(s, C.SQ_LM_LAMBDA0)
    nu = np.full(s, 2.0)
    running = np.ones(s, dtype=bool)
    inf3 = np.full((s, 3), np.inf)
    lb_full = np.concatenate([np.broadcast_to(lb, (s, 8)), -inf3], axis=1)
    ub_full = np.concatenate([np.broadcast_to(ub, (s, 8)), inf3], axis=1)
    schedule_at = dict(schedule)
    n_rows = (np.full(s, float(n)) if batch.mask is None else batch.mask.sum(axis=1))
    s0sq = batch.s0**2
    cap = budget[gid]
    member = gid[None, :] == np.arange(n_groups)[:, None]   # (g, s)

    def keep(sel: NDArray) -> None:
        nonlocal ids, gid, x11, rot, a_mat, grad, h, cost, lam, nu, running, batch
        nonlocal lb_full, ub_full, n_rows, s0sq, cap, member, n_evals
        ids, gid, x11, rot, h = ids[sel], gid[sel], x11[sel], rot[sel], h[sel]
        a_mat, grad, n_evals = a_mat[sel], grad[sel], n_evals[sel]
        cost, lam, nu, running = cost[sel], lam[sel], nu[sel], running[sel]
        lb_full, ub_full, n_rows = lb_full[sel], ub_full[sel], n_rows[sel]
        s0sq, cap, member = s0sq[sel], cap[sel], member[:, sel]
        batch = batch.take(sel)

    def write_out() -> None:
        out_x[ids], out_rot[ids], out_cost[ids], out_evals[ids] = x11[:, :8], rot, cost, n_evals

    for it in range(int(budget.max())):
        if it in caps:
            running &= cap > it  # a group's cap ends its candidates (status 0)
        if it in schedule_at:
            score = cost * s0sq
            sel = np.ones(len(ids), dtype=bool)
            for g in range(n_groups):
                members = np.flatnonzero(gid == g)
                if budget[g] > it and schedule_at[it] < len(members):
                    sel[members[np.argsort(score[members])[schedule_at[it]:]]] = False
            if not sel.all():
                status[ids[~sel]] = -1
                write_out()
                keep(np.flatnonzero(sel))
        if not running.any():
            break
        if exact_rms > 0:
            # Every group at once (groups are few): its lowest cost · s0², and whether
            # that candidate's point residuals F^e1 − 1 have an RMS below exact_rms.
            best = np.where(member, cost * s0sq, np.inf).argmin(axis=1)   # (g,)
            res2 = np.square(h[best] - 1.0)
            if batch.mask is not None:
                res2 *= batch.mask[best]
            exact = ((0.5 * np.sqrt(res2.sum(axis=1) / n_rows[best]) < exact_rms)
                     & (member & running).any(axis=1))
            if exact.any():
                status[ids[best[exact]]] = 3
                running &= ~exact[gid]
                if not running.any():
                    break
        held = ((x11 <= lb_full) & (grad > 0)) | ((x11 >= ub_full) & (grad < 0))
        held |= ~running[:, None]                                    # converged: δ = 0
        free = ~held
        # (A + λ diag A) δ = −g on the free variables, δ = 0 on the held ones.
        diag = np.diagonal(a_mat, axis1=1, axis2=2)
        m = a_mat * (free[:, :, None] & free[:, None, :])
        m[:, _DIAG11, _DIAG11] = np.where(held, 1.0,
                                          diag + lam[:, None] * np.maximum(diag, 1e-30))
        step = np.linalg.solve(m, (-grad * free)[:, :, None])[:, :, 0]
        trial = np.minimum(np.maximum(x11 + step, lb_full), ub_full)
        step = trial - x11
        predicted = -np.einsum("ij,ij->i", step,
                               grad + 0.5 * np.matmul(a_mat, step[:, :, None])[:, :, 0])
        rot_trial = np.matmul(rot, _rodrigues(step[:, 8:]))
        run = np.flatnonzero(running)
        all_run = len(run) == len(ids)
        if all_run:
            r_t, jt_lazy, h_t = batch.evaluate(trial, rot_trial, jac="lazy")
            cost_t, wts_t = cost_of(r_t)
        else:
            # Converged candidates (step 0) wait for the next compaction: only the
            # running ones are evaluated; the others keep their cost (gain 0).
            r_t, jt_lazy, h_t = batch.evaluate(trial[run], rot_trial[run], jac="lazy",
                                               sel=run)
            cost_run, wts_t = cost_of(r_t)
            cost_t = cost.copy()
            cost_t[run] = cost_run
        n_evals += running
        near_gauss_newton = lam <= C.SQ_LM_LAMBDA_CONVERGED
        gain = (cost - cost_t) / np.maximum(predicted, 1e-12 * cost + 1e-300)
        accept = running & (gain > 0) & np.isfinite(cost_t)
        # Nielsen's update of λ.
        gain = np.minimum(np.maximum(gain, 0.0), 1.0)
        lam = np.where(accept, lam * np.maximum(1.0 / 3.0, 1.0 - (2.0 * gain - 1.0) ** 3),
                       lam * nu)
        nu = np.where(accept, 2.0, 2.0 * nu)
        small_step = (np.abs(step) <= C.SQ_LM_XTOL * (np.abs(x11) + C.SQ_LM_XTOL)).all(axis=1)
        # A small decrease means convergence only for a nearly undamped step: a heavily
        # damped one is short and decreases little anywhere.
        small_change = accept & near_gauss_newton & (cost - cost_t <= C.SQ_LM_FTOL * cost)
        # The accepted steps (accepted ⊆ running = run), and their Jacobians' normal
        # equations; x11's rotation increment stays 0 (the step is in rot).
        acc = np.flatnonzero(accept)
        if len(acc):
            pos = acc if all_run else np.searchsorted(run, acc)
            every = len(pos) == len(r_t)
            x11[acc, :8] = trial[acc, :8]
            rot[acc] = rot_trial[acc]
            cost[acc] = cost_t[acc]
            h[acc] = h_t if every else h_t[pos]
            jt_acc = jt_lazy(None if every else pos)
            a_mat[acc], grad[acc] = normal_equations(
                jt_acc, r_t if every else r_t[pos],
                None if wts_t is None else (wts_t if every else wts_t[pos]))
        done = running & (small_change | small_step | (lam > C.SQ_LM_LAMBDA_MAX))
        if done.any():
            status[ids[done]] = np.where(small_change[done], 1, 2)
            running &= ~done
    write_out()
    evaluations = np.bincount(gid_all, weights=out_evals, minlength=n_groups).astype(int)
    return _LMResult(out_x, out_rot, out_cost, evaluations, status)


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


def _starts(points: NDArray, prior: str | None, lo_e: NDArray, hi_e: NDArray
            ) -> list[tuple[NDArray, NDArray, NDArray]]:
    """Initial (R0, scale, eps) per start: core §3.2 (ellipsoid, centroid, inertia axes)
    with each principal axis in turn as the superquadric z, in two exponent regimes."""
    centred = points - _mean(points)
    # The inertia axes: eigenvectors of the scatter matrix (those of np.cov, whose own
    # column means and checks cost more than the fit's setup otherwise does).
    ev, vecs = np.linalg.eigh(centred.T @ centred)
    # Scales from the spread along the inertia axes: sqrt(3 var) is exact for the surface
    # of an ellipsoid (var = a^2/3 for points spread over the surface); the variance
    # along eigenvector j is its eigenvalue / n.
    spread = np.sqrt(3.0 * np.maximum(ev / len(points), 1e-12))
    if prior is not None:
        regimes = [np.array(C.SQ_PRIOR_EPS[prior], dtype=float)]
    else:
        regimes = [np.array(e, dtype=float) for e in _REGIMES]
    clipped = [np.minimum(np.maximum(eps, lo_e), hi_e) for eps in regimes]
    handed = np.linalg.det(vecs)
    starts = []
    # z = each axis in turn, (x, y) the other two in order: permutations of parity +, −, +.
    for z_axis, parity in ((2, 1.0), (1, -1.0), (0, 1.0)):
        perm = [k for k in range(3) if k != z_axis] + [z_axis]
        r0 = vecs[:, perm]
        if parity * handed < 0:  # right-handed: flip the first axis
            r0[:, 0] = -r0[:, 0]
        for eps, eps0 in zip(regimes, clipped, strict=True):
            # With e1 = e2 the start is the same shape whichever axis is z: try it once.
            # (Without a prior only for the ellipsoid: the boxy start's three versions
            # lead to different basins often enough to keep.)
            if z_axis != 2 and eps[0] == eps[1] and (prior is not None or eps[0] == 1.0):
                continue
            starts.append((r0, spread[perm], eps0))
    return starts


@functools.lru_cache(maxsize=1)
def _thread_controller() -> Any:
    from threadpoolctl import ThreadpoolController

    # Built once: discovering the loaded BLAS/OpenMP libraries costs ~1 ms, limiting
    # through a known controller ~20 us.
    return ThreadpoolController()


def _single_threaded(func: Any) -> Any:
    """Run with one BLAS/OpenMP thread: the fit's matrices are tiny (11 × ≤ 1000), and
    on a busy machine a multi-threaded BLAS made them several times slower."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with _thread_controller().limit(limits=1):
            return func(*args, **kwargs)

    return wrapper


def fit_superquadric(
    points: ArrayLike,
    prior: str | None = None,
    concave: bool = False,
    max_points: int | None = None,
    loss: str = "linear",
    random_state: int | None = 0,
    *,
    f_scale: float = 0.1,
    max_nfev: int = C.SQ_MAX_NFEV,
    n_probe: int = C.SQ_PROBE_NFEV,
    n_refine: int = C.SQ_REFINE_STARTS,
    trim_rounds: int = C.SQ_TRIM_ROUNDS,
    extent_penalty: bool = True,
    outlier_filter: bool | None = None,
    extent_margin: float | None = None,
    refine: str | None = "radial",
    refine_points: int = C.SQ_REFINE_POINTS,
    support: tuple[ArrayLike, float] | None = None,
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
        Loss of the residuals (scipy's definitions); the robust ones down-weight
        outliers, with ``f_scale`` in units of F^e1 − 1 (0.1 ≈ a point 5 % of the size
        off the surface).
    random_state : int or None
        Seed of the subsample.
    f_scale : float
        Robust-loss scale (see ``loss``).
    max_nfev : int
        Iteration cap of the multi-start search (each iteration evaluates every
        running start once).
    n_probe, n_refine : int
        After ``n_probe`` iterations only the ``n_refine`` lowest starts go on; after
        ``n_probe + SQ_CHALLENGER_NFEV`` only the lowest.
    trim_rounds : int
        Outlier-trimming refits (robust losses only).
    extent_penalty : bool
        Bound each scale by the points' reach along its axis (see ``_Batch``); keeps
        fits of open slices (segmented parts, single views) from growing.
    extent_margin : float or None
        Allowed overshoot of that bound (default ``kb.constants.SQ_EXTENT_MARGIN``, 10 %).
    outlier_filter : bool or None
        Drop sparse clutter by the k-NN rule first; None = on for robust losses.
    refine : {"radial", None}
        After the Eq. 19 fit, refine on the radial distance to the surface (same bounds,
        loss and extent bound). Eq. 19's F^e1 − 1 grows quadratically with the distance
        outside, so noisy clouds bias it; the radial residual is linear in the distance
        (benchmark, noisy clouds: median IoU 0.961 → 0.976). ``None`` returns the plain
        Eq. 19 optimum of the paper.
    refine_points : int
        Points (seeded subsample) the radial refinement uses, at least ``max_points``.
    support : (array_like (3,), float) or None
        A support plane (normal, offset): the solid is kept in the half-space
        normal · p >= offset by a penalty on its lowest point along the normal (weight
        ``kb.constants.SQ_SUPPORT_WEIGHT``; see ``_Batch``). :func:`decompose` passes the
        table top under an object standing on it, whose bottom no view sees.

    Returns
    -------
    Superquadric
        With ``diagnostics``: ``cost`` (Eq. 19 at the result, m³), ``iterations``
        (start-evaluations of the residuals and Jacobian, summed over starts),
        ``rms`` (RMS radial distance, m), ``time`` (s), ``n_points``, ``restarts``
        (starts tried), ``trimmed``, ``status`` (1 cost change below tolerance, 2 step
        below tolerance, 3 exact fit, 0 iteration cap).

    Notes
    -----
    Starts (core §3.2): e1 = e2 = 1, the centroid, scales and axes from the inertia
    (covariance) matrix. Because the superquadric's z axis is special (e1 acts along it),
    each of the three principal axes is tried as z, and without a prior two more exponent
    starts — boxy (0.3, 0.3) and pointy-profile (1.5, 0.3) — reach basins the ellipsoid
    start misses (7 starts: the e = (1, 1) ellipsoid is the same for every z choice, so
    it is tried once). All starts run together in one batched Levenberg–Marquardt
    (:func:`_levenberg_marquardt`) on a seeded subsample of ``SQ_SEARCH_POINTS`` of the
    fit points; losers are dropped on the schedule of ``n_probe`` / ``n_refine``, and the
    search ends early once the leading start passes through the points (RMS radial
    distance < 0.1 % of its size). The leader continues on all fit points when the plain
    Eq. 19 result is asked for (``refine=None``) or before trimming; with
    ``loss != "linear"``, points farther than median + 3 MAD (radial distance) are
    trimmed and the fit repeated; finally the radial refinement (``refine``) of the
    leader and the ``SQ_RADIAL_CANDIDATES - 1`` runners-up in one batch, the lowest
    radial cost winning, with an extent bound that has no margin along axes where the
    data is as wide at its reach as the shape (open cuts of segmented slices, flat
    faces; see ``_open_margins``).
    Eq. 18 of the core paper prints the inside-outside function without the y exponent;
    the standard form of DESIGN.md is used (module docstring).
    """
    return _fit([points], ["points"], prior=prior, concave=concave, max_points=max_points,
                loss=loss, random_state=random_state, f_scale=f_scale, max_nfev=max_nfev,
                n_probe=n_probe, n_refine=n_refine, trim_rounds=trim_rounds,
                extent_penalty=extent_penalty, outlier_filter=outlier_filter,
                extent_margin=extent_margin, refine=refine, refine_points=refine_points,
                support=support)[0]


def fit_superquadrics(
    point_sets: Sequence[ArrayLike],
    prior: str | None = None,
    concave: bool = False,
    max_points: int | None = None,
    loss: str = "linear",
    random_state: int | None = 0,
    *,
    f_scale: float = 0.1,
    max_nfev: int = C.SQ_MAX_NFEV,
    n_probe: int = C.SQ_PROBE_NFEV,
    n_refine: int = C.SQ_REFINE_STARTS,
    trim_rounds: int = C.SQ_TRIM_ROUNDS,
    extent_penalty: bool = True,
    outlier_filter: bool | None = None,
    extent_margin: float | None = None,
    refine: str | None = "radial",
    refine_points: int = C.SQ_REFINE_POINTS,
    support: tuple[ArrayLike, float] | None = None,
) -> list[Superquadric]:
    """Fit one superquadric to each of several point sets (the parts of an object) at once.

    Each result is that of :func:`fit_superquadric` on its set with the same arguments
    (same seeded subsamples, starts, start dropping, stopping and radial refinement, up
    to rounding in the sums); the sets' starts are solved together in each stage's
    batched Levenberg–Marquardt, so a stage costs one solver's numpy overhead per
    iteration for all sets instead of one per set. Ragged sets are padded to a common
    size with a 0/1 row mask (padded rows add nothing to the cost, the Jacobian or the
    stopping tests).

    Parameters
    ----------
    point_sets : sequence of array_like, each shape (n_i, 3)
        Points of each part (m), n_i ≥ 11.
    prior, concave, max_points, loss, random_state, f_scale, max_nfev, n_probe, n_refine,
    trim_rounds, extent_penalty, outlier_filter, extent_margin, refine, refine_points, support
        As :func:`fit_superquadric`, for every set (``random_state`` seeds each set's
        subsamples alike, as a separate call would).

    Returns
    -------
    list of Superquadric
        One per set, in order; ``diagnostics["time"]`` is the time of the whole batch.
    """
    sets = list(point_sets)
    if not sets:
        raise ValueError("point_sets must hold at least one (n, 3) array of points, got none")
    return _fit(sets, [f"point_sets[{i}]" for i in range(len(sets))], prior=prior,
                concave=concave, max_points=max_points, loss=loss,
                random_state=random_state, f_scale=f_scale, max_nfev=max_nfev,
                n_probe=n_probe, n_refine=n_refine, trim_rounds=trim_rounds,
                extent_penalty=extent_penalty, outlier_filter=outlier_filter,
                extent_margin=extent_margin, refine=refine, refine_points=refine_points,
                support=support)


@dataclass
class _Problem:
    """One set's stage problem: its points, starts and bounds (see ``_stack``)."""

    points: NDArray       # (n, 3)
    x0: NDArray           # (k, 8) starts, clipped into the bounds
    rot0: NDArray         # (k, 3, 3)
    s0: NDArray           # (k,) residual units
    weight: float         # extent-row weight
    lb: NDArray           # (8,)
    ub: NDArray           # (8,)
    margin: float | NDArray = 0.0  # extent margin, or one per start and axis (k, 3)
    support_weight: float = 0.0  # support-row weight (0: no support plane)


def _stack(problems: list[_Problem], radial: bool, dtype: type = np.float64,
           support: NDArray | None = None
           ) -> tuple[_Batch, NDArray, NDArray, NDArray, NDArray, NDArray]:
    """One batch of every problem's starts: batch, x0, rot0, lb, ub (s, 8), groups (s,);
    ``support`` is the support plane (4,) of every set, or None.

    Sets of fewer points than the largest are padded with copies of their first point
    (so the extent rows' maxima and their arg-maxima are those of the set) and masked."""
    counts = np.array([len(p.x0) for p in problems])
    groups = np.repeat(np.arange(len(problems)), counts)
    x0 = np.concatenate([p.x0 for p in problems])
    rot0 = np.concatenate([p.rot0 for p in problems])
    s0 = np.concatenate([p.s0 for p in problems])
    lb = np.repeat(np.stack([p.lb for p in problems]), counts, axis=0)
    ub = np.repeat(np.stack([p.ub for p in problems]), counts, axis=0)
    margin = np.concatenate([np.broadcast_to(p.margin, (len(p.x0), 3)) for p in problems])
    if len(problems) == 1:
        p = problems[0]
        batch = _Batch(np.ascontiguousarray(p.points.T), s0, p.weight, margin, radial,
                       dtype=dtype, support=support, support_weight=p.support_weight)
        return batch, x0, rot0, lb, ub, groups
    n = max(len(p.points) for p in problems)
    points_t = np.empty((len(x0), 3, n), dtype=dtype)
    mask = np.ones((len(x0), n))
    for p, first in zip(problems, np.cumsum(counts) - counts, strict=True):
        block = slice(first, first + len(p.x0))
        points_t[block, :, :len(p.points)] = p.points.T
        points_t[block, :, len(p.points):] = p.points[0, :, None]
        mask[block, len(p.points):] = 0.0
    weight = np.repeat([p.weight for p in problems], counts)[:, None]
    support_weight = np.repeat([p.support_weight for p in problems], counts)[:, None]
    batch = _Batch(points_t, s0, weight, margin, radial,
                   None if mask.all() else mask, dtype, support, support_weight)
    return batch, x0, rot0, lb, ub, groups


@dataclass
class _PartFit:
    """The state of one set's fit between the stages of ``_fit``."""

    all_pts: NDArray
    rng: np.random.Generator
    fit_pts: NDArray
    extent: float
    weight: float
    support_weight: float = 0.0
    starts: list = field(default_factory=list)
    search_pts: NDArray | None = None
    two_phase: bool = False
    n_search: int = 0
    x: NDArray | None = None
    rot: NDArray | None = None
    status: int = 0
    evaluations: int = 0
    runners_x: NDArray | None = None
    runners_rot: NDArray | None = None
    kept: NDArray | None = None
    trimmed: int = 0
    points_in: NDArray | None = None


@_single_threaded
def _fit(sets: list[ArrayLike], names: list[str], *, prior: str | None, concave: bool,
         max_points: int | None, loss: str, random_state: int | None, f_scale: float,
         max_nfev: int, n_probe: int, n_refine: int, trim_rounds: int,
         extent_penalty: bool, outlier_filter: bool | None, extent_margin: float | None,
         refine: str | None, refine_points: int, support: Any = None
         ) -> list[Superquadric]:
    """The fit of :func:`fit_superquadric` for every set, each stage one batch."""
    t_start = time.perf_counter()
    plane = _check_support(support)
    if prior is not None and prior not in C.SQ_PRIOR_EPS:
        raise ValueError(f"unknown prior {prior!r}; valid priors: none, {', '.join(PRIORS)}")
    if refine not in (None, "radial"):
        raise ValueError(f"refine must be None or 'radial', got {refine!r}")
    if loss not in _LOSSES:
        raise ValueError(f"unknown loss {loss!r}; valid losses: {', '.join(_LOSSES)}")
    if max_points is None:
        max_points = C.SQ_MAX_POINTS_PRIOR if prior is not None else C.SQ_MAX_POINTS
    if max_points < 11:
        raise ValueError(f"max_points must be at least 11 (11 parameters), got {max_points}")
    if outlier_filter is None:
        outlier_filter = loss != "linear"
    lo_e, hi_e = _eps_bounds(prior, concave)
    margin = C.SQ_EXTENT_MARGIN if extent_margin is None else extent_margin
    # F^e1 - 1 is about twice the relative radial distance: same robust scale for both.
    robust = {"loss": loss, "f_scale": f_scale}
    schedule = ((n_probe, n_refine), (n_probe + C.SQ_CHALLENGER_NFEV, 1))

    def prepare(points: ArrayLike, name: str) -> _PartFit:
        pts = check_points(points, name, min_points=11)
        try:
            check_degenerate(pts)
        except ValueError as exc:
            if name == "points":
                raise
            raise ValueError(f"{name}: {exc}") from None
        if outlier_filter and len(pts) > 4 * C.SQ_OUTLIER_K:
            # Sparse points far from any surface (uniform clutter, sensor flying pixels)
            # are removed by the k-NN rule of decomposition.cleaning before the robust fit.
            from .cleaning import remove_statistical_outliers

            keep = remove_statistical_outliers(pts, C.SQ_OUTLIER_K, C.SQ_OUTLIER_STD_RATIO)
            if np.count_nonzero(keep) >= 11:
                pts = pts[keep]
        rng = np.random.default_rng(random_state)
        fit_pts = _subsample(pts, max_points, rng)
        extent = float(np.ptp(fit_pts, axis=0).max())
        weight = (C.SQ_EXTENT_WEIGHT * np.sqrt(len(fit_pts)) / extent if extent_penalty
                  else 0.0)
        part = _PartFit(pts, rng, fit_pts, extent, weight, kept=pts)
        if plane is not None:
            part.support_weight = C.SQ_SUPPORT_WEIGHT * np.sqrt(len(fit_pts)) / extent
        part.starts = _starts(fit_pts, prior, lo_e, hi_e)
        # The multi-start search runs on a smaller seeded subsample (which basin, not the
        # last digit); the leader then continues on all fit points (for the plain Eq. 19
        # result; the radial refinement, on more points still, does that job otherwise).
        part.search_pts = _subsample(fit_pts, C.SQ_SEARCH_POINTS, rng)
        part.two_phase = (len(part.search_pts) < len(fit_pts)
                          and (refine is None or loss != "linear"))
        # Once only the leader is left, the search stops if another stage polishes it.
        finished_later = part.two_phase or refine is not None
        part.n_search = (min(n_probe + C.SQ_CHALLENGER_NFEV, max_nfev) if finished_later
                         else max_nfev)
        return part

    def setup(part: _PartFit, points: NDArray, scale0: NDArray, eps0: NDArray,
              t0: NDArray, rot0: NDArray, radial: bool = False) -> _Problem:
        """The problem on `points` from starts (k, 3) scales, (k, 2) exponents, (k, 3)
        centres, (k, 3, 3) rotations."""
        a_lo, a_hi = max(1e-6, 1e-3 * part.extent), 2.0 * part.extent
        scale0 = np.clip(scale0, a_lo, a_hi)
        # Residual unit: sqrt(a1 a2 a3) of the start (Eq. 19) or its mean scale (radial).
        s0 = scale0.mean(axis=1) if radial else np.sqrt(np.prod(scale0, axis=1))
        ext = float(np.ptp(points, axis=0).max())
        centre = _mean(points)
        lb = np.concatenate([[a_lo] * 3, lo_e, centre - ext])
        ub = np.concatenate([[a_hi] * 3, hi_e, centre + ext])
        x0 = np.clip(np.concatenate([scale0, eps0, t0], axis=1), lb, ub)
        return _Problem(points, x0, rot0, s0, part.weight * ext / part.extent, lb, ub,
                        margin, part.support_weight * ext / part.extent)

    def restart(part: _PartFit, points: NDArray) -> _Problem:
        x = part.x
        return setup(part, points, x[None, :3], x[None, 3:5], x[None, 5:8], part.rot[None])

    def solve(parts: list[_PartFit], problems: list[_Problem], budgets: list[int],
              radial: bool = False, **kwargs: Any) -> tuple[_LMResult, _Batch, NDArray]:
        dtype = np.float32 if C.SQ_FLOAT32 else np.float64
        batch, x0, rot0, lb, ub, groups = _stack(problems, radial, dtype, plane)
        res = _levenberg_marquardt(batch, x0, rot0, lb, ub, budgets, groups=groups,
                                   **kwargs)
        for part, evaluations in zip(parts, res.evaluations, strict=True):
            part.evaluations += int(evaluations)
        return res, batch, groups

    parts = [prepare(p, name) for p, name in zip(sets, names, strict=True)]

    # Stage 1: the multi-start search of every set.
    problems = [setup(p, p.search_pts, np.stack([s[1] for s in p.starts]),
                      np.stack([s[2] for s in p.starts]),
                      np.tile(_mean(p.search_pts), (len(p.starts), 1)),
                      np.stack([s[0] for s in p.starts])) for p in parts]
    res, batch, groups = solve(parts, problems, [p.n_search for p in parts],
                               schedule=schedule, exact_rms=C.SQ_EXACT_RMS, **robust)
    for g, part in enumerate(parts):
        alive = np.flatnonzero((groups == g) & (res.status >= 0))
        ranked = alive[np.argsort(res.cost[alive] * batch.s0[alive] ** 2)]
        k = ranked[0]
        part.x, part.rot, part.status = res.x[k], res.rot[k], int(res.status[k])
        # The runners-up the radial stage also refines (in the same batch): a search
        # stopped at its budget can rank the right basin second (a short, wide open slice).
        runners = (ranked[1:C.SQ_RADIAL_CANDIDATES]
                   if refine is not None and loss == "linear" and res.status[k] != 3
                   else ranked[:0])
        part.runners_x, part.runners_rot = res.x[runners], res.rot[runners]

    # Stage 2: the leader continues on all fit points.
    two = [p for p in parts if p.two_phase]
    if two:
        res, _, _ = solve(two, [restart(p, p.fit_pts) for p in two],
                          [max(max_nfev - p.n_search, 1) for p in two],
                          exact_rms=C.SQ_EXACT_RMS, **robust)
        for g, part in enumerate(two):
            part.x, part.rot, part.status = res.x[g], res.rot[g], int(res.status[g])

    # Outlier rejection (robust losses): drop points whose radial distance is beyond
    # median + 3 robust standard deviations (MAD) of the current fit and refit from it,
    # while that removes a noticeable share of the points (clean clouds stop at once).
    trimming = parts if loss != "linear" else []
    for _ in range(trim_rounds):
        refit = []
        for part in trimming:
            sq = _from_state(part.x, part.rot)
            dist = sq.radial_distance(part.all_pts)
            med = float(np.median(dist))
            mad = 1.4826 * float(np.median(np.abs(dist - med)))
            tau = med + 3.0 * max(mad, C.SQ_TRIM_MIN_SPREAD * float(np.mean(sq.scale)))
            inliers = dist <= tau
            if np.count_nonzero(~inliers) <= C.SQ_TRIM_MIN_FRACTION * len(part.all_pts):
                continue
            if np.count_nonzero(inliers) < 11:
                continue
            part.trimmed = int(np.count_nonzero(~inliers))
            part.kept = part.all_pts[inliers]
            part.fit_pts = _subsample(part.kept, max_points, part.rng)
            refit.append(part)
        if not refit:
            break
        res, _, _ = solve(refit, [restart(p, p.fit_pts) for p in refit],
                          [max_nfev] * len(refit), **robust)
        for g, part in enumerate(refit):
            part.x, part.rot, part.status = res.x[g], res.rot[g], int(res.status[g])
        trimming = refit

    if refine == "radial":
        # More points here than in the multi-start search: with noise, the radial stage's
        # accuracy is limited by the sample size (benchmark, noisy clouds: 300 -> 1000
        # points lifts the median IoU 0.979 -> 0.988 for ~5 % more time a fit).
        problems = []
        for part in parts:
            part.points_in = _subsample(part.kept, max(max_points, refine_points), part.rng)
            xs = np.vstack([part.x[None], part.runners_x])
            rots = np.concatenate([part.rot[None], part.runners_rot])
            problem = setup(part, part.points_in, xs[:, :3], xs[:, 3:5], xs[:, 5:8], rots,
                            radial=True)
            problem.margin = _open_margins(part.points_in, xs, rots, margin)
            problems.append(problem)
        res, batch, groups = solve(parts, problems,
                                   [min(max_nfev, C.SQ_REFINE_NFEV)] * len(parts),
                                   radial=True, loss=loss, f_scale=f_scale / 2.0,
                                   schedule=((C.SQ_RADIAL_RACE_NFEV, 1),),
                                   exact_rms=C.SQ_REFINE_EXACT_RMS)
        for g, part in enumerate(parts):
            members = np.flatnonzero(groups == g)
            k = members[np.argmin(res.cost[members] * batch.s0[members] ** 2)]
            part.x, part.rot, part.status = res.x[k], res.rot[k], int(res.status[k])
    else:
        for part in parts:
            part.points_in = part.fit_pts

    elapsed = time.perf_counter() - t_start
    # Eq. 19 at the returned parameters (m^3), on the points of each set's last stage:
    # every set in one (padded, masked) evaluation.
    n_max = max(len(part.points_in) for part in parts)
    points_t = np.empty((len(parts), 3, n_max))
    mask = np.zeros((len(parts), n_max))
    for i, part in enumerate(parts):
        m = len(part.points_in)
        points_t[i, :, :m] = part.points_in.T
        points_t[i, :, m:] = part.points_in[0, :, None]
        mask[i, :m] = 1.0
    eq19 = _Batch(points_t, np.ones(len(parts)), mask=mask)
    r = eq19.evaluate(np.stack([part.x for part in parts]),
                      np.stack([part.rot for part in parts]), jac=False)[0]
    costs = np.einsum("ij,ij->i", r, r)
    out = []
    for part, cost in zip(parts, costs, strict=True):
        diagnostics: dict[str, Any] = {}  # filled below (one validated Superquadric a part)
        sq = Superquadric(part.x[:3], (part.x[3], part.x[4]), part.x[5:8], part.rot,
                          diagnostics)
        rms = float(np.sqrt(np.mean(sq.radial_distance(part.fit_pts) ** 2)))
        diagnostics.update({
            "cost": float(cost),
            "iterations": part.evaluations,
            "rms": rms,
            "time": elapsed,
            "n_points": len(part.fit_pts),
            "restarts": len(part.starts),
            "trimmed": part.trimmed,
            "status": part.status,
            "points_centroid": _mean(part.all_pts).tolist(),
        })
        out.append(sq)
    return out


def _check_support(support: Any) -> NDArray | None:
    """``(normal, offset)`` → the plane (4,) (unit normal n, offset c: n · p >= c), or None."""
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


def _open_margins(points: NDArray, x: NDArray, rot: NDArray, margin: float) -> NDArray:
    """Extent-bound margin per candidate (states x (k, ≥ 8), rotations (k, 3, 3)) and local
    axis, (k, 3): μ (1 − w_k), w_k the width of the data (n, 3) at its reach along axis k.

    The margin lets a scale pass the points' reach where a sampled surface misses its
    true extreme: the tip of a rounded or pointy end, whose cross-section shrinks to a
    point (w → 0, margin μ). Where the data is as wide at its reach as the shape is —
    a flat face, or the open cut of a segmented slice, whose rim lies on the side at
    the cut — the reach is the extent itself (w → 1, margin 0): a slice of a cylinder
    would otherwise grow past its cut by the margin, because the rounded edges of
    e1 ≥ 0.1 fit the rim better when they lie beyond it. w_k is the largest normalised
    cross-section radius, sqrt(Σ_j≠k (l_j / a_j)²) capped at 1, of the points within
    ``SQ_REACH_BAND`` of the reach (the superquadric's own cross-section there is
    ~0.3 for an ellipsoid, ~1 for a box or cylinder).
    """
    # Local coordinates (k, 3, n), reductions along the points (contiguous).
    local = np.matmul(rot.transpose(0, 2, 1), points.T - x[:, 5:8, None])
    rel = np.abs(local) / x[:, :3, None]
    near = rel >= (1.0 - C.SQ_REACH_BAND) * rel.max(axis=2, keepdims=True)  # per axis k
    sq = rel * rel
    others = sq[:, [1, 0, 0]] + sq[:, [2, 2, 1]]                      # Σ_j≠k (l_j / a_j)²
    width = np.sqrt(np.where(near, others, 0.0).max(axis=2))
    return margin * (1.0 - np.minimum(width, 1.0))


def _from_state(x: NDArray, rot: NDArray) -> Superquadric:
    return Superquadric(x[:3], (x[3], x[4]), x[5:8], rot)


def _subsample(points: NDArray, n: int, rng: np.random.Generator) -> NDArray:
    if len(points) <= n:
        return points
    return points[rng.choice(len(points), size=n, replace=False)]


def _mean(points: NDArray) -> NDArray:
    """Column means of (n, 3) points as one BLAS product (``mean(axis=0)`` reduces
    along the short rows, ~20 times slower on 20 000 points)."""
    return np.ones(len(points)) @ points / len(points)


def _scatter(points: NDArray) -> NDArray:
    """Scatter matrix Σ (p − p̄)(p − p̄)ᵀ (3, 3) of (n, 3) points, centred and multiplied
    as contiguous (3, n) rows (broadcasting over the rows of 3 and the (3, n) × (n, 3)
    product of the transposed view are each ~3 times slower on 20 000 points)."""
    # a new C-ordered (3, n) array whatever the layout of `points`: np.ascontiguousarray
    # of the transpose of a Fortran-ordered cloud is a view, and centring it in place
    # moved the caller's cloud
    rows = np.subtract(points.T, _mean(points)[:, None], order="C")
    return np.einsum("in,jn->ij", rows, rows)


def check_degenerate(points: NDArray, rtol: float = 1e-6) -> None:
    """Raise ``ValueError`` for clouds with no volume: identical, collinear or planar.

    Judged from the singular values of the centred cloud relative to the largest: the
    square roots of the eigenvalues of its 3 × 3 scatter matrix (a (3, n) product and a
    3 × 3 eigen-solve instead of an SVD of the whole (n, 3) cloud).
    """
    ev = np.linalg.eigvalsh(_scatter(points))[::-1]
    sv = np.sqrt(np.maximum(ev, 0.0))
    if sv[0] <= 1e-12:
        raise ValueError("all points are identical; a superquadric needs a 3-D spread of "
                         "points")
    if sv[1] <= rtol * sv[0]:
        raise ValueError("the points are collinear; a superquadric needs a 3-D spread of "
                         "points")
    if sv[2] <= rtol * sv[0]:
        raise ValueError("the points are planar; a superquadric needs a 3-D spread of points "
                         "(check the cloud is not a single face or a table plane)")
