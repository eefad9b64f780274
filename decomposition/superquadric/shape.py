"""The superquadric shape: inside-outside function, volume, support function, sampling.

A superquadric (superellipsoid) in its own frame has the inside-outside function
(DESIGN.md, the standard form of Barr / Solina & Bajcsy)::

    F(x, y, z) = ((|x|/a1)^(2/e2) + (|y|/a2)^(2/e2))^(e2/e1) + (|z|/a3)^(2/e1)

F < 1 inside, F = 1 on the surface, F > 1 outside. The core paper's Eq. 18 prints the
y term without its exponent 2/e2 and without the absolute values; that is a typo, the
standard form above is used everywhere here.

Its pose maps the local frame to the outer one, world = R · local + t, with R given by
the Euler angles (φ, θ, ψ) intrinsic Z-Y-X in the 11 parameters
Λ = (a1, a2, a3, e1, e2, px, py, pz, φ, θ, ψ).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C
from graspkb.kb.validation import check_points

from ..primitives import classify_primitive

__all__ = [
    "Superquadric",
    "euler_zyx",
    "inside_outside",
    "rotation_zyx",
    "superquadric_volume",
    "support_function",
]


# --------------------------------------------------------------------------- rotations

def rotation_zyx(phi: float, theta: float, psi: float) -> NDArray[np.float64]:
    """The rotation of Euler angles intrinsic Z-Y-X: R = Rz(φ) Ry(θ) Rx(ψ).

    Parameters
    ----------
    phi, theta, psi : float
        Yaw, pitch and roll (rad), the last three numbers of Λ.

    Returns
    -------
    ndarray, shape (3, 3)
        R, columns = the local axes in the outer frame.
    """
    cz, sz = np.cos(phi), np.sin(phi)
    cy, sy = np.cos(theta), np.sin(theta)
    cx, sx = np.cos(psi), np.sin(psi)
    rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    return rz @ (ry @ rx)


def euler_zyx(rotation: ArrayLike) -> NDArray[np.float64]:
    """The Euler angles intrinsic Z-Y-X of a rotation, the inverse of :func:`rotation_zyx`.

    Parameters
    ----------
    rotation : array_like, shape (3, 3)
        A proper rotation matrix.

    Returns
    -------
    ndarray, shape (3,)
        (φ, θ, ψ) = (yaw, pitch, roll), rad.
    """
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

    Parameters
    ----------
    scale : array_like, shape (3,)
        a1, a2, a3 (m).
    eps : array_like, shape (2,)
        e1, e2.

    Returns
    -------
    float
        The volume of the solid F <= 1 (m³).
    """
    from scipy.special import beta

    a1, a2, a3 = (float(v) for v in scale)
    e1, e2 = (float(v) for v in eps)
    return float(2.0 * a1 * a2 * a3 * e1 * e2 * beta(e1 / 2.0 + 1.0, e1)
                 * beta(e2 / 2.0, e2 / 2.0))


def support_function(scale: NDArray, eps: NDArray, d: NDArray, grad: bool = False) -> Any:
    """Support function h(d) = max d · l over the solid F(l) <= 1 (local frame), for a
    batch of candidates.

    F <= 1 is the unit ball of the nested norm ((|x/a1|^p2 + |y/a2|^p2)^(p1/p2) +
    |z/a3|^p1)^(1/p1), p = 2/e; its support function is the dual norm of a ∘ d, nested
    alike with the dual exponents q = p / (p − 1) = 2 / (2 − e)::

        h = ((|a1 d1|^q2 + |a2 d2|^q2)^(q1/q2) + |a3 d3|^q1)^(1/q1)

    (an ellipsoid's sqrt(Σ (a_k d_k)²) at e = 1, a box's Σ |a_k d_k| as e → 0). Exponents
    above ``SQ_SUPPORT_EPS_MAX`` are taken at it: a concave shape (e > 2) reaches as far
    as its convex hull, whose support is that of e = 2 (q = ∞, max_k |a_k d_k|), which
    q = 2 / (2 − 1.9) = 20 overestimates by at most 3^(1/20) − 1 = 6 %.

    Computed on β = |b| / max|b|, floored at 1e-12 (h is homogeneous of degree 1 in
    b = a ∘ d, its gradient of degree 0), so that no power underflows.

    Parameters
    ----------
    scale : ndarray, shape (s, 3)
        a1, a2, a3 of each candidate (m).
    eps : ndarray, shape (s, 2)
        e1, e2 of each candidate.
    d : ndarray, shape (s, 3)
        A unit direction per candidate, in its local frame.
    grad : bool
        Also return the gradients.

    Returns
    -------
    h : ndarray, shape (s,)
        The reach along ``d`` from the centre (m).
    dh_da, dh_de, dh_dd : ndarray, shapes (s, 3), (s, 2), (s, 3)
        With ``grad`` only: the gradients of ``h`` in the scales, exponents and direction.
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
        """Build from the 11 parameters Λ.

        Parameters
        ----------
        params : array_like, shape (11,)
            Λ = (a1, a2, a3 (m), e1, e2, px, py, pz (m), φ, θ, ψ (rad, intrinsic Z-Y-X)).
        diagnostics : dict, optional
            Stored as :attr:`diagnostics`.

        Returns
        -------
        Superquadric
        """
        p = np.asarray(params, dtype=np.float64)
        if p.shape != (11,):
            raise ValueError(f"params must have shape (11,), got {p.shape}")
        return cls(p[:3], (p[3], p[4]), p[5:8], rotation_zyx(*p[8:11]), diagnostics or {})

    # -- derived quantities -------------------------------------------------------------
    @property
    def euler(self) -> NDArray[np.float64]:
        """(φ, θ, ψ) = (yaw, pitch, roll), intrinsic Z-Y-X, radians."""
        return euler_zyx(self.rotation)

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
        """The 15 numbers of the core paper.

        Returns
        -------
        ndarray, shape (15,)
            Λ (:attr:`params`), the centroid (cx, cy, cz) (m) and the volume v (m³).
        """
        return np.concatenate([self.params, self.centroid, [self.volume]])

    @property
    def world_T_local(self) -> NDArray[np.float64]:
        """(4, 4) pose of the superquadric frame in the outer frame."""
        out = np.eye(4)
        out[:3, :3] = self.rotation
        out[:3, 3] = self.translation
        return out

    def to_local(self, points: ArrayLike) -> NDArray[np.float64]:
        """Outer-frame points in the superquadric frame: Rᵀ (p − t).

        Parameters
        ----------
        points : array_like, shape (n, 3)
            Points in the outer frame (m).

        Returns
        -------
        ndarray, shape (n, 3)
            The same points in the local frame (m).
        """
        return (check_points(points) - self.translation) @ self.rotation

    def inside_outside(self, points: ArrayLike) -> NDArray[np.float64]:
        """The inside-outside function F at outer-frame points.

        Parameters
        ----------
        points : array_like, shape (n, 3)
            Points in the outer frame (m).

        Returns
        -------
        ndarray, shape (n,)
            F: < 1 inside, 1 on the surface, > 1 outside.
        """
        return inside_outside(self.to_local(points), self.scale, self.eps)

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Which points lie in the solid (F <= 1, the surface included).

        Parameters
        ----------
        points : array_like, shape (n, 3)
            Points in the outer frame (m).

        Returns
        -------
        ndarray of bool, shape (n,)
        """
        return self.inside_outside(points) <= 1.0

    def radial_distance(self, points: ArrayLike) -> NDArray[np.float64]:
        """|p_local| · |1 − F^(−e1/2)|: distance to the surface along the ray from the
        centre, the usual approximation of the Euclidean distance.

        Parameters
        ----------
        points : array_like, shape (n, 3)
            Points in the outer frame (m).

        Returns
        -------
        ndarray, shape (n,)
            The radial distances (m), >= 0.
        """
        local = self.to_local(points)
        ln_f = _log_terms(local, self.scale, *self.eps)[-1]
        return np.linalg.norm(local, axis=1) * np.abs(1.0 - np.exp(-0.5 * self.eps[0] * ln_f))

    def support(self, direction: ArrayLike) -> float:
        """max over the solid of u · p: how far the solid reaches along a direction;
        −support(−u) is its lowest point along u (the closed form of
        :func:`support_function`).

        Parameters
        ----------
        direction : array_like, shape (3,)
            The direction u in the outer frame (any non-zero length; normalised).

        Returns
        -------
        float
            The reach along the unit u from the outer frame's origin (m).
        """
        u = np.asarray(direction, dtype=np.float64).reshape(3)
        norm = float(np.linalg.norm(u))
        if not np.isfinite(norm) or norm == 0.0:
            raise ValueError(f"direction must be a finite non-zero 3-vector, got {u.tolist()}")
        u = u / norm
        h = support_function(self.scale[None], np.array([self.eps]), (u @ self.rotation)[None])
        return float(h[0] + u @ self.translation)

    def project_to_surface(self, unit: NDArray) -> NDArray:
        """Move local points radially onto the surface: u / F(u)^(e1/2) (F is homogeneous).

        Parameters
        ----------
        unit : ndarray, shape (n, 3)
            Non-zero points or directions in the local frame (m).

        Returns
        -------
        ndarray, shape (n, 3)
            The points of the surface (F = 1) on the same rays from the centre, local
            frame (m).
        """
        ln_f = _log_terms(unit, self.scale, *self.eps)[-1]
        return unit * np.exp(-0.5 * self.eps[0] * ln_f)[:, None]

    def _local_mesh(self, resolution: int) -> tuple[NDArray, NDArray]:
        if resolution < 4:
            raise ValueError(f"resolution must be at least 4, got {resolution}")
        verts, faces = _unit_sphere(resolution, 2 * resolution)
        return self.project_to_surface(verts * self.scale), faces

    def sample_surface(self, n: int, seed: int | None = 0,
                       resolution: int = 48) -> NDArray[np.float64]:
        """Points approximately uniform in area on the surface.

        A closed mesh is built by projecting a UV sphere radially onto the surface;
        triangles are drawn with probability proportional to their area, a uniform
        barycentric point is drawn in each and projected radially back onto the exact
        surface (F = 1). The density is uniform up to the mesh's approximation of the
        surface, which the fine default grid keeps small even for sharp boxes.

        Parameters
        ----------
        n : int
            How many points, >= 1.
        seed : int or None
            Seed of the draw.
        resolution : int
            Latitude rings of the mesh (>= 4; twice as many meridians).

        Returns
        -------
        ndarray, shape (n, 3)
            Points on the surface in the outer frame (m).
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
        local = self.project_to_surface(local)
        return local @ self.rotation.T + self.translation

    def to_mesh(self, resolution: int = 32) -> Any:
        """A closed mesh of the surface in the outer frame.

        Parameters
        ----------
        resolution : int
            Latitude rings (>= 4; twice as many meridians).

        Returns
        -------
        trimesh.Trimesh
            Vertices in metres, faces outward.
        """
        import trimesh

        verts, faces = self._local_mesh(resolution)
        return trimesh.Trimesh(verts @ self.rotation.T + self.translation, faces,
                               process=False)

    def to_dict(self) -> dict[str, Any]:
        """The superquadric as JSON-ready values.

        Returns
        -------
        dict
            The 15 numbers of :meth:`as_vector` by name (``a1`` … ``volume``; m, rad,
            m³), ``rotation`` (3 × 3 nested lists), ``primitive``, ``margin`` and
            ``diagnostics``.
        """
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

