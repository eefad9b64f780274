"""Residuals of the superquadric fit and their analytic Jacobian, for a batch of candidates.

Core Eq. 19 (Solina & Bajcsy's error-of-fit) over the 11 parameters
Λ = (a1, a2, a3, e1, e2, px, py, pz, φ, θ, ψ)::

    sum_i ( sqrt(a1 a2 a3) (F(x_i; Λ)^e1 - 1) )^2

or the radial distance to the surface, plus the penalty rows that bound the scales by the
points' extent and keep the solid above a support plane (:class:`ResidualBatch`). The
solver (:mod:`.solver`) only sees residuals and Jacobians.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from graspkb.kb import constants as C

from .shape import support_function

__all__ = ["ResidualBatch", "log_add"]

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
class _Terms:
    """One evaluation's intermediates per candidate (k) and point (n), which the Jacobian
    of an accepted step reuses: the state in the batch's precision, 1/s0 (k, 1) with the
    row mask, local points and |local| (k, 3, n), ln(|l|/a) (k, 3, n), A/S, ln S, ln G −
    ln C, 1 + q of F's sum, ln F and F^e1 (k, n); the radial rows' |l|, F^(−e1/2) and
    1 − F^(−e1/2), or Eq. 19's sqrt(a1 a2 a3) / s0 (k, 1)."""

    x: NDArray
    rot: NDArray
    inv_s0: NDArray
    local: NDArray
    abs_l: NDArray
    lx: NDArray
    a_s: NDArray
    ln_s: NDArray
    diff: NDArray
    one_qf: NDArray
    ln_f: NDArray
    h: NDArray
    norm: NDArray | None = None
    inv_sqrt: NDArray | None = None
    w_dist: NDArray | None = None
    s: NDArray | None = None

    def take(self, sub: NDArray) -> _Terms:
        """The intermediates of the candidates at positions ``sub``."""
        return _Terms(*[None if (v := getattr(self, f.name)) is None else v[sub]
                        for f in fields(self)])


@dataclass
class ResidualBatch:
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
    support function h (:func:`.shape.support_function`). A view of an object on a table
    sees its top and one side, never its bottom, and the extent rows measure the reach
    from the fitted centre, which can sink below the table with the solid around it.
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

    def take(self, sel: NDArray) -> ResidualBatch:
        """The batch of some of the candidates.

        Parameters
        ----------
        sel : ndarray of int, shape (k,)
            Their indices.

        Returns
        -------
        ResidualBatch
            The same residuals for those k candidates.
        """
        def per(a: Any) -> Any:
            return a[sel] if isinstance(a, np.ndarray) and a.ndim == 2 else a

        pts = self.points_t if len(self.points_t) == 1 else self.points_t[sel]
        return ResidualBatch(pts, self.s0[sel], per(self.extent_weight),
                             per(self.extent_margin), self.radial,
                             None if self.mask is None else self.mask[sel], self.dtype,
                             self.support, per(self.support_weight))

    def evaluate(self, x: NDArray, rot: NDArray, jac: bool | str = True,
                 sel: NDArray | None = None) -> tuple[NDArray, Any, NDArray]:
        """Residuals, Jacobian and F^e1 of the candidates at a state.

        Parameters
        ----------
        x : ndarray, shape (k, ≥ 8)
            The candidates' (a1, a2, a3 (m), e1, e2, tx, ty, tz (m), …).
        rot : ndarray, shape (k, 3, 3)
            Their rotations.
        jac : bool or "lazy"
            False skips the Jacobian (None); "lazy" returns a function that computes it
            from this evaluation's intermediates (for a step that is accepted), of every
            evaluated candidate or, given ``sub``, of those positions among them.
        sel : ndarray of int, shape (k,), optional
            ``x`` and ``rot`` are the states of the batch's candidates ``sel`` only (the
            others are not evaluated); default: all s candidates (k = s).

        Returns
        -------
        r : ndarray, shape (k, n + m)
            The residuals: n point rows, then m = 6 extent rows (if on) + 1 support row
            (if on).
        jt : ndarray, shape (k, 11, n + m), callable or None
            The Jacobian transposed (columns a, e, t, then the rotation increment ω).
        h : ndarray, shape (k, n)
            F^e1 at the points.
        """
        pts = self.points_t if sel is None or len(self.points_t) == 1 else self.points_t[sel]
        t = self._terms(x, rot, pts, self._inv_s0 if sel is None else self._inv_s0[sel])
        k, n = t.h.shape
        r = np.empty((k, n + self._extra + self._sup))
        self._point_rows(t, r[:, :n])
        ext = self._extent_rows(x, t.local, sel, r[:, n:n + 6]) if self._extra else None
        sup = None
        if self._sup:
            sup_w = self._sup_weight if sel is None else self._sup_weight[sel]
            d_n, depth = self._support_depth(x, rot)
            np.multiply(sup_w, np.maximum(depth, 0.0), out=r[:, -1])
            sup = (x, d_n, depth, sup_w)
        if not jac:
            return r, None, t.h

        def jacobian(sub: NDArray | None = None) -> NDArray:
            if sup is not None:  # the support row's, for the candidates asked for only
                sup_sub = sup if sub is None else [v[sub] for v in sup]
                sup_jac = self._support_jacobian(*sup_sub)
            else:
                sup_jac = None
            if sub is None:
                return self._jacobian(t, ext, sup_jac)
            return self._jacobian(t.take(sub), None if ext is None else [v[sub] for v in ext],
                                  sup_jac)

        return r, (jacobian if jac == "lazy" else jacobian()), t.h

    def _terms(self, x: NDArray, rot: NDArray, pts: NDArray, inv_s0: NDArray) -> _Terms:
        """F^e1 at the points and the pieces of it the Jacobian reuses."""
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
        ln_s, one_q, diff_ab = log_add(ln_a, ln_b)
        a_s = np.divide(1.0, one_q, out=ln_a)                # A/S; B/S = 1 − A/S
        a_s -= 0.5
        np.copysign(a_s, diff_ab, out=a_s)
        a_s += 0.5
        ln_g = (e2 / e1) * ln_s
        ln_c = (2.0 / e1) * lx[:, 2]
        ln_f, one_qf, diff = log_add(ln_g, ln_c)
        h = e1 * ln_f
        np.exp(h, out=h)                                     # F^e1
        return _Terms(xf, rot_f, inv_s0, local, abs_l, lx, a_s, ln_s, diff, one_qf, ln_f, h)

    def _point_rows(self, t: _Terms, out: NDArray) -> None:
        """The point rows (k, n) into ``out``, Eq. 19's or the radial distance; keeps in
        ``t`` the factors their Jacobian needs."""
        if self.radial:
            t.norm = np.sqrt(np.einsum("sjn,sjn->sn", t.local, t.local))
            inv_sqrt = np.maximum(t.h, 1e-8)
            np.sqrt(inv_sqrt, out=inv_sqrt)
            np.divide(1.0, inv_sqrt, out=inv_sqrt)
            t.inv_sqrt = inv_sqrt
            t.w_dist = 1.0 - inv_sqrt
            np.multiply(t.norm * t.w_dist, t.inv_s0, out=out)
        else:
            xf = t.x
            t.s = np.sqrt(xf[:, 0] * xf[:, 1] * xf[:, 2])[:, None] * t.inv_s0
            np.multiply(t.s, t.h - 1.0, out=out)             # Eq. 19

    def _extent_rows(self, x: NDArray, local: NDArray, sel: NDArray | None,
                     out: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """The six extent rows (k, 6) into ``out``; returns what their Jacobian needs."""
        grow = self._grow if sel is None else self._grow[sel]
        weight = self._weight if sel is None else self._weight[sel]
        # The reach along each local axis and the reach on the other side of the
        # centre, max_i (−σ_k l_ik) with σ_k the sign of the extreme point: below
        # −δ a_k the points lie all on one side of the centre (a slice fitted as
        # part of a longer shape); never for a view of a symmetric shape, whose
        # silhouette crosses every central plane.
        l_hi, neg_lo = local.max(axis=2), -local.min(axis=2)          # (s, 3)
        over = np.empty((len(x), 6))
        over[:, :3] = x[:, :3] - grow * np.maximum(l_hi, neg_lo)
        over[:, 3:] = -np.minimum(l_hi, neg_lo) - C.SQ_EXTENT_ONE_SIDED * x[:, :3]
        np.multiply(weight, np.maximum(over, 0.0), out=out)
        return l_hi >= neg_lo, over, grow, weight

    def _support_depth(self, x: NDArray, rot: NDArray) -> tuple[NDArray, NDArray]:
        """Rᵀ n (s, 3) and the solid's depth below the plane, c − n · t + h(Rᵀ n) (s,)."""
        normal, offset = self.support[:3], self.support[3]
        d = np.matmul(normal, rot)                                  # Rᵀ n
        return d, offset - x[:, 5:8] @ normal + support_function(x[:, :3], x[:, 3:5], d)

    def _support_jacobian(self, x: NDArray, d: NDArray, depth: NDArray,
                          weight: NDArray) -> NDArray | None:
        """The support row's Jacobian (s, 11), None where no candidate is below."""
        below = np.flatnonzero(depth > 0)
        if not len(below):
            return None
        d = d[below]
        _, dh_da, dh_de, dh_dd = support_function(x[below, :3], x[below, 3:5], d, grad=True)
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

    def _jacobian(self, t: _Terms, ext: Any, sup: NDArray | None = None) -> NDArray:
        """The Jacobian transposed (k, 11, n + m) from an evaluation's intermediates."""
        k, n = t.h.shape
        jt = np.empty((k, 11, n + (6 if ext is not None else 0) + self._sup))
        g_pose = self._point_jacobian(t, jt[:, :, :n])
        np.negative(np.matmul(t.rot, g_pose), out=jt[:, 5:8, :n])  # local = Rᵀ (p − t)
        # ∇ · (l × ω) = ω · (∇ × l)
        gx, gy, gz = g_pose[:, 0], g_pose[:, 1], g_pose[:, 2]
        lxx, lyy, lzz = t.local[:, 0], t.local[:, 1], t.local[:, 2]
        np.multiply(gy, lzz, out=jt[:, 8, :n])
        jt[:, 8, :n] -= gz * lyy
        np.multiply(gz, lxx, out=jt[:, 9, :n])
        jt[:, 9, :n] -= gx * lzz
        np.multiply(gx, lyy, out=jt[:, 10, :n])
        jt[:, 10, :n] -= gy * lxx
        if self._sup:
            jt[:, :, -1] = 0.0 if sup is None else sup
        if ext is not None:
            _extent_jacobian(t.local, t.rot, ext, jt[:, :, n:n + 6])
        return jt

    def _point_jacobian(self, t: _Terms, jt: NDArray) -> NDArray:
        """The point rows' columns a and e into ``jt`` (k, 11, n); returns the residuals'
        gradient in the local coordinates (k, 3, n), for the pose columns."""
        a = t.x[:, :3, None]
        e1, e2 = t.x[:, 3, None], t.x[:, 4, None]
        h, lx, a_s, ln_s = t.h, t.lx, t.a_s, t.ln_s
        # G/F = 1/(1 + q) if G >= C else q/(1 + q); C/F = 1 − G/F (as A/S above).
        g_f = np.divide(1.0, t.one_qf)
        g_f -= 0.5
        np.copysign(g_f, t.diff, out=g_f)
        g_f += 0.5
        h2 = 2.0 * h
        hg2 = h2 * g_f
        # dH/d ln|l_k| = −dH/d ln a_k per axis: 2 H (G/F)(A/S), 2 H (G/F)(B/S), 2 H (C/F).
        w = np.empty_like(t.local)
        np.multiply(hg2, a_s, out=w[:, 0])
        np.subtract(hg2, w[:, 0], out=w[:, 1])
        np.subtract(h2, hg2, out=w[:, 2])
        grad = np.maximum(t.abs_l, C.SQ_COORD_FLOOR * a)
        np.copysign(grad, t.local, out=grad)
        np.divide(w, grad, out=grad)                         # dH/d local
        # dH/de1 = H [ln F − (e2 (G/F) ln S + 2 (C/F) ln Z) / e1]
        dh_e1 = h * (t.ln_f - (e2 * g_f * ln_s + 2.0 * (1.0 - g_f) * lx[:, 2]) / e1)
        # dH/de2 = H (G/F) [ln S − 2 ((A/S) ln X + (B/S) ln Y) / e2]
        dh_e2 = 0.5 * hg2 * (ln_s - 2.0 * (lx[:, 1] + a_s * (lx[:, 0] - lx[:, 1])) / e2)
        if self.radial:
            # d = |l| (1 − H^(−1/2)): dd = (1 − H^(−1/2)) d|l| + |l| H^(−3/2) / 2 dH,
            # and dH/da_k = −w_k / a_k.
            inv_sqrt = t.inv_sqrt
            u = 0.5 * t.norm * inv_sqrt * inv_sqrt * inv_sqrt * t.inv_s0
            np.multiply(w, -u[:, None] / a, out=jt[:, 0:3])
            np.multiply(u, dh_e1, out=jt[:, 3])
            np.multiply(u, dh_e2, out=jt[:, 4])
            g_pose = grad
            g_pose *= u[:, None]
            g_pose += (t.w_dist * t.inv_s0 / np.maximum(t.norm, 1e-12))[:, None] * t.local
        else:
            # plus the derivative of the sqrt(a1 a2 a3) factor of Eq. 19:
            # s (dH/da_k + (H − 1) / (2 a_k)) = s / a_k ((H − 1) / 2 − w_k).
            s = t.s
            w -= (0.5 * (h - 1.0))[:, None]
            np.multiply(w, -s[:, None] / a, out=jt[:, 0:3])
            np.multiply(s, dh_e1, out=jt[:, 3])
            np.multiply(s, dh_e2, out=jt[:, 4])
            g_pose = grad
            g_pose *= s[:, None]
        return g_pose


def _extent_jacobian(local: NDArray, rot: NDArray, ext: Any, out: NDArray) -> None:
    """The six extent rows' Jacobian (k, 11, 6) into ``out``, from the local points
    (k, 3, n), the rotations and :meth:`ResidualBatch._extent_rows`' record."""
    k = len(local)
    pos, over, grow, weight = ext
    violated = over > 0
    if not violated.any():  # about half the calls: six zero rows
        out[...] = 0.0
        return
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
    out[...] = ext_t


def log_add(ln_u: NDArray, ln_v: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """ln(u + v) = max + ln(1 + q), q = exp(−|ln u − ln v|) <= 1, from ln u and ln v.

    Parameters
    ----------
    ln_u, ln_v : ndarray, same shape
        The logarithms of two positive arrays (untouched).

    Returns
    -------
    total : ndarray
        ln(u + v).
    one_q : ndarray
        1 + q.
    diff : ndarray
        ln u − ln v.
    """
    diff = ln_u - ln_v
    one_q = np.abs(diff)
    np.negative(one_q, out=one_q)
    np.exp(one_q, out=one_q)
    one_q += 1.0
    total = np.maximum(ln_u, ln_v)
    total += np.log(one_q)
    return total, one_q, diff

