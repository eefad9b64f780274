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

import functools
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

    With ``radial=True`` the residuals are instead the radial distances to the surface,
    ``|l| (1 − F^(−e1/2))`` (l the local point), divided by s0 (then a length): the
    refinement stage, whose residual is linear in the distance of a point from the
    surface, so that noise does not bias the scales as the F^e1 − 1 of Eq. 19 does.

    With ``extent_weight > 0`` three rows are appended: ``w · max(0, a_k − (1 + μ) m_k)``
    with m_k = max_i |local_ik| the data's reach along local axis k. They bound each
    scale by the extent of the points (the dimension bounds "from the volume occupancy"
    of priors paper Section IV-A, written in the moving superquadric frame), which keeps
    a fit of an open slice — the middle part of a cylinder, a single view — from growing
    along the open direction. A true superquadric never violates them: every axis has
    an extreme point on the visible side of a convex shape.
    """

    def __init__(self, points: NDArray, r0: NDArray, s0: float,
                 extent_weight: float = 0.0, extent_margin: float = 0.0,
                 radial: bool = False) -> None:
        self.q = points @ r0  # rows R0ᵀ p
        self.inv_s0 = 1.0 / s0
        self.radial = radial
        self.extent_weight = extent_weight
        self.extent_margin = extent_margin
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
        n = len(local)
        extra = 3 if self.extent_weight > 0 else 0
        r = np.empty(n + extra)

        g_f = np.exp(ln_g - ln_f)  # G/F
        c_f = np.exp(ln_c - ln_f)  # C/F
        a_s = np.exp(ln_a - ln_s)  # A/S
        b_s = 1.0 - a_s            # B/S
        hg = h * g_f
        # dH/d(local): 2 H (G/F)(A/S)/x, 2 H (G/F)(B/S)/y, 2 H (C/F)/z, with |x| floored.
        floor = C.SQ_COORD_FLOOR * a
        abs_local = np.abs(local)
        safe = np.where(local >= 0, 1.0, -1.0) * np.maximum(abs_local, floor)
        grad = np.empty_like(local)
        grad[:, 0] = 2.0 * hg * a_s / safe[:, 0]
        grad[:, 1] = 2.0 * hg * b_s / safe[:, 1]
        grad[:, 2] = 2.0 * h * c_f / safe[:, 2]
        # Points on a floored coordinate do not move F with it.
        grad[abs_local < floor] = 0.0

        jac = np.zeros((n + extra, 11))
        ln_x, ln_y, ln_z = lx[:, 0], lx[:, 1], lx[:, 2]
        # Scales: dH/da_k = -grad_k * local_k / a_k (F depends on local_k / a_k only).
        dh_a = -grad * local / a
        # dH/de1 = H [ln F - (e2 G ln S + 2 C ln Z) / (e1 F)]
        dh_e1 = h * (ln_f - (e2 * g_f * ln_s + 2.0 * c_f * ln_z) / e1)
        # dH/de2 = H (G/F) [ln S - 2 (A ln X + B ln Y) / (e2 S)]
        dh_e2 = hg * (ln_s - 2.0 * (a_s * ln_x + b_s * ln_y) / e2)
        dl_phi, dl_theta, dl_psi = d @ d_phi, d @ d_theta, d @ d_psi
        if self.radial:
            # d = |l| (1 - H^(-1/2)): dd = (1 - H^(-1/2)) d|l| + |l| H^(-3/2) / 2 dH.
            norm = np.maximum(np.sqrt(np.einsum("ij,ij->i", local, local)), 1e-12)
            hs = np.maximum(h, 1e-8)
            inv_sqrt = 1.0 / np.sqrt(hs)
            w_dist = 1.0 - inv_sqrt
            u = 0.5 * norm * inv_sqrt / hs * self.inv_s0
            r[:n] = norm * w_dist * self.inv_s0
            jac[:n, 0:3] = u[:, None] * dh_a
            jac[:n, 3] = u * dh_e1
            jac[:n, 4] = u * dh_e2
            # Pose: gradient of d with respect to the local point.
            g_pose = u[:, None] * grad + (w_dist * self.inv_s0 / norm)[:, None] * local
        else:
            r[:n] = s * (h - 1.0)  # Eq. 19
            # plus the derivative of the sqrt(a1 a2 a3) factor of Eq. 19.
            jac[:n, 0:3] = s * (dh_a + (h - 1.0)[:, None] / (2.0 * a))
            jac[:n, 3] = s * dh_e1
            jac[:n, 4] = s * dh_e2
            g_pose = s * grad
        # Translation: local = (q - t) Rδ -> d/dt = -Rδ g; angles: d local/dφ = d dRδ/dφ.
        jac[:n, 5:8] = -(g_pose @ rd.T)
        jac[:n, 8] = np.einsum("ij,ij->i", g_pose, dl_phi)
        jac[:n, 9] = np.einsum("ij,ij->i", g_pose, dl_theta)
        jac[:n, 10] = np.einsum("ij,ij->i", g_pose, dl_psi)
        if extra:
            w, grow = self.extent_weight, 1.0 + self.extent_margin
            i_max = abs_local.argmax(axis=0)
            k = np.arange(3)
            reach = abs_local[i_max, k]
            sign = np.where(local[i_max, k] >= 0, 1.0, -1.0)
            over = a - grow * reach
            active = over > 0
            r[n:] = w * np.where(active, over, 0.0)
            rows = jac[n:]
            rows[k, k] = w
            rows[:, 5:8] = (w * grow * sign)[:, None] * rd.T  # -d reach/dt = sign Rδ[:, k]
            rows[:, 8] = -w * grow * sign * dl_phi[i_max, k]
            rows[:, 9] = -w * grow * sign * dl_theta[i_max, k]
            rows[:, 10] = -w * grow * sign * dl_psi[i_max, k]
            rows[~active] = 0.0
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
        regimes = [np.array(e, dtype=float) for e in _REGIMES]
    for z_axis in (2, 1, 0):
        perm = [k for k in range(3) if k != z_axis] + [z_axis]
        r0 = _right_handed(vecs[:, perm])
        for eps in regimes:
            # With e1 = e2 the start is the same shape whichever axis is z: try it once.
            # (Without a prior only for the ellipsoid: the boxy start's three versions
            # lead to different basins often enough to keep.)
            if z_axis != 2 and eps[0] == eps[1] and (prior is not None or eps[0] == 1.0):
                continue
            starts.append((r0, spread[perm], np.clip(eps, lo_e, hi_e)))
    return starts


def _single_threaded(func: Any) -> Any:
    """Run with one BLAS/OpenMP thread: the fit's matrices are tiny (≤ 1000 × 11), and
    on a busy machine a multi-threaded BLAS made the 1000-point refinement 3× slower."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1):
            return func(*args, **kwargs)

    return wrapper


@_single_threaded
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
    f_scale : float
        Robust-loss scale (see ``loss``).
    max_nfev : int
        Function-evaluation cap of each refinement (probes use ``n_probe``).
    n_probe, n_refine : int
        Evaluations of each start's probe; how many of the best probes may be refined.
    trim_rounds : int
        Outlier-trimming refits (robust losses only).
    extent_penalty : bool
        Bound each scale by the points' reach along its axis (see ``_Problem``); keeps
        fits of open slices (segmented parts, single views) from growing.
    extent_margin : float or None
        Allowed overshoot of that bound (default ``kb.constants.SQ_EXTENT_MARGIN``, 10 %).
    outlier_filter : bool or None
        Drop sparse clutter by the k-NN rule first; None = on for robust losses.

    Returns
    -------
    Superquadric
        With ``diagnostics`` (cost of Eq. 19, iterations, RMS radial distance, …).

    refine : {"radial", None}
        After the Eq. 19 fit, refine on the radial distance to the surface (same bounds,
        loss and extent bound). Eq. 19's F^e1 − 1 grows quadratically with the distance
        outside, so noisy clouds bias it; the radial residual is linear in the distance
        (benchmark, noisy clouds: median IoU 0.961 → 0.976). ``None`` returns the plain
        Eq. 19 optimum of the paper.
    refine_points : int
        Points (seeded subsample) the radial refinement uses, at least ``max_points``.

    Notes
    -----
    Starts (core §3.2): e1 = e2 = 1, the centroid, scales and axes from the inertia
    (covariance) matrix. Because the superquadric's z axis is special (e1 acts along it),
    each of the three principal axes is tried as z, and without a prior two more exponent
    starts — boxy (0.3, 0.3) and pointy-profile (1.5, 0.3) — reach basins the ellipsoid
    start misses (7 starts: the e = (1, 1) ellipsoid is the same for every z choice, so
    it is tried once). Every start is probed for a few evaluations; the most promising (up to
    ``n_refine``) are refined in turn until one passes through the points (RMS radial
    distance < 0.1 % of its size), and the lowest objective wins. Then, with
    ``loss != "linear"``, points farther than median + 3 MAD (radial distance) are
    trimmed and the fit repeated; finally the radial refinement (``refine``).
    Eq. 18 of the core paper prints the inside-outside function without the y exponent;
    the standard form of DESIGN.md is used (module docstring).
    """
    from scipy.optimize import least_squares

    t_start = time.perf_counter()
    if prior is not None and prior not in C.SQ_PRIOR_EPS:
        raise ValueError(f"unknown prior {prior!r}; valid priors: none, {', '.join(PRIORS)}")
    if refine not in (None, "radial"):
        raise ValueError(f"refine must be None or 'radial', got {refine!r}")
    if loss not in _LOSSES:
        raise ValueError(f"unknown loss {loss!r}; valid losses: {', '.join(_LOSSES)}")
    pts = check_points(points, "points", min_points=11)
    if max_points is None:
        max_points = C.SQ_MAX_POINTS_PRIOR if prior is not None else C.SQ_MAX_POINTS
    if max_points < 11:
        raise ValueError(f"max_points must be at least 11 (11 parameters), got {max_points}")
    check_degenerate(pts)
    if outlier_filter is None:
        outlier_filter = loss != "linear"
    if outlier_filter and len(pts) > 4 * C.SQ_OUTLIER_K:
        # Sparse points far from any surface (uniform clutter, sensor flying pixels) are
        # removed by the k-NN rule of decomposition.cleaning before the robust fit.
        from .cleaning import remove_statistical_outliers

        keep = remove_statistical_outliers(pts, C.SQ_OUTLIER_K, C.SQ_OUTLIER_STD_RATIO)
        if np.count_nonzero(keep) >= 11:
            pts = pts[keep]
    all_pts = pts
    rng = np.random.default_rng(random_state)

    lo_e, hi_e = _eps_bounds(prior, concave)
    fit_pts = _subsample(all_pts, max_points, rng)
    centroid = fit_pts.mean(axis=0)
    extent = float(np.ptp(fit_pts, axis=0).max())
    a_lo, a_hi = max(1e-6, 1e-3 * extent), 2.0 * extent
    weight = C.SQ_EXTENT_WEIGHT * np.sqrt(len(fit_pts)) / extent if extent_penalty else 0.0
    margin = C.SQ_EXTENT_MARGIN if extent_margin is None else extent_margin

    def setup(points: NDArray, r0: NDArray, scale0: NDArray, eps0: NDArray,
              t0: NDArray, angles0: NDArray, radial: bool = False) -> tuple:
        # Residual unit: sqrt(a1 a2 a3) of the start (Eq. 19) or its mean scale (radial).
        s0 = float(np.mean(scale0) if radial else np.sqrt(np.prod(np.clip(scale0, a_lo,
                                                                          a_hi))))
        ext = float(np.ptp(points, axis=0).max())
        prob = _Problem(points, r0, s0, weight * ext / extent, margin, radial)
        centre = points.mean(axis=0) @ r0
        lb = np.concatenate([[a_lo] * 3, lo_e, centre - ext, [-np.inf] * 3])
        ub = np.concatenate([[a_hi] * 3, hi_e, centre + ext, [np.inf] * 3])
        pad = np.r_[1e-9 * (ub[:8] - lb[:8]), np.zeros(3)]  # strictly inside the box
        x0 = np.clip(np.concatenate([scale0, eps0, t0, angles0]), lb + pad, ub - pad)
        return prob, r0, s0, x0, lb, ub

    nfev_total = 0

    def solve(run: tuple, x0: NDArray, nfev: int) -> Any:
        nonlocal nfev_total
        prob, _, _, _, lb, ub = run
        # F^e1 - 1 is about twice the relative radial distance: same robust scale for both.
        scale = f_scale / 2.0 if prob.radial else f_scale
        res = least_squares(prob.residuals, x0, jac=prob.jacobian, bounds=(lb, ub),
                            method="trf", loss=loss, f_scale=scale, max_nfev=nfev,
                            x_scale="jac", xtol=C.SQ_TOL, ftol=C.SQ_TOL, gtol=C.SQ_TOL)
        nfev_total += res.nfev
        return res

    runs = [setup(fit_pts, r0, scale0, eps0, centroid @ r0, np.zeros(3))
            for r0, scale0, eps0 in _starts(fit_pts, prior, lo_e, hi_e)]
    # Short probes from every start; the lowest objectives are refined to convergence.
    probes = [solve(run, run[3], min(n_probe, max_nfev)) for run in runs]
    probe_obj = np.array([p.cost * run[2] ** 2 for p, run in zip(probes, runs, strict=True)])
    best = None
    for rank, k in enumerate(np.argsort(probe_obj)[:n_refine]):
        # Challengers (after the first) get a shorter run; one that overtakes the best
        # is continued to the full budget.
        budget = max_nfev if rank == 0 else min(max_nfev, C.SQ_CHALLENGER_NFEV)
        res = solve(runs[k], probes[k].x, budget)
        objective = float(res.cost) * runs[k][2] ** 2  # comparable across starts
        if rank > 0 and objective < best[0] and res.status == 0 and budget < max_nfev:
            res = solve(runs[k], res.x, max_nfev - budget)
            objective = float(res.cost) * runs[k][2] ** 2
        if best is None or objective < best[0]:
            best = (objective, runs[k], res)
        # A fit through the points (RMS radial distance ~0 relative to the size) cannot be
        # beaten: stop. Otherwise the next most promising start may find a deeper basin.
        sq = _from_internal(runs[k][1], res.x)
        rel_rms = np.sqrt(np.mean(sq.radial_distance(fit_pts) ** 2)) / np.mean(sq.scale)
        if best[2] is res and rel_rms < C.SQ_EXACT_RMS:
            break
    assert best is not None
    _, run, res = best

    # Outlier rejection (robust losses): drop points whose radial distance is beyond
    # median + 3 robust standard deviations (MAD) of the current fit and refit from it,
    # while that removes a noticeable share of the points (clean clouds stop at once).
    trimmed = 0
    kept = all_pts
    for _ in range(trim_rounds if loss != "linear" else 0):
        sq = _from_internal(run[1], res.x)
        dist = sq.radial_distance(all_pts)
        med = float(np.median(dist))
        mad = 1.4826 * float(np.median(np.abs(dist - med)))
        tau = med + 3.0 * max(mad, C.SQ_TRIM_MIN_SPREAD * float(np.mean(sq.scale)))
        inliers = dist <= tau
        if np.count_nonzero(~inliers) <= C.SQ_TRIM_MIN_FRACTION * len(all_pts):
            break
        if np.count_nonzero(inliers) < 11:
            break
        trimmed = int(np.count_nonzero(~inliers))
        kept = all_pts[inliers]
        pts_in = _subsample(kept, max_points, rng)
        r0 = sq.rotation
        new_run = setup(pts_in, r0, sq.scale, np.asarray(sq.eps), sq.translation @ r0,
                        np.zeros(3))
        res = solve(new_run, new_run[3], max_nfev)
        run = new_run

    prob, r0, s0 = run[0], run[1], run[2]
    eq19_cost = float(np.sum(prob.residuals(res.x)[: len(prob.q)] ** 2)) * s0**2
    if refine == "radial":
        sq = _from_internal(r0, res.x)
        # More points here than in the multi-start search: with noise, the radial stage's
        # accuracy is limited by the sample size (benchmark, noisy clouds: 300 -> 1000
        # points lifts the median IoU 0.979 -> 0.988 for ~5 % more time a fit).
        points_in = _subsample(kept, max(max_points, refine_points), rng)
        radial_run = setup(points_in, r0, sq.scale, np.asarray(sq.eps), res.x[5:8],
                           res.x[8:11], radial=True)
        refined = solve(radial_run, radial_run[3], min(max_nfev, C.SQ_REFINE_NFEV))
        res = refined
        eq19 = _Problem(points_in, r0, 1.0)
        eq19_cost = float(np.sum(eq19.residuals(res.x) ** 2))
    sq = _from_internal(r0, res.x)
    cost = eq19_cost  # Eq. 19 at the returned parameters (m^3)
    rms = float(np.sqrt(np.mean(sq.radial_distance(prob.q @ r0.T) ** 2)))
    diagnostics = {
        "cost": cost,
        "iterations": int(nfev_total),
        "rms": rms,
        "time": time.perf_counter() - t_start,
        "n_points": len(prob.q),
        "restarts": len(runs),
        "trimmed": trimmed,
        "status": int(res.status),
        "points_centroid": all_pts.mean(axis=0).tolist(),
    }
    return Superquadric(sq.scale, sq.eps, sq.translation, sq.rotation, diagnostics)


def _from_internal(r0: NDArray, x: NDArray) -> Superquadric:
    return Superquadric(x[:3], (x[3], x[4]), r0 @ x[5:8], r0 @ _rot_zyx(*x[8:11])[0])


def _subsample(points: NDArray, n: int, rng: np.random.Generator) -> NDArray:
    if len(points) <= n:
        return points
    return points[rng.choice(len(points), size=n, replace=False)]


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
