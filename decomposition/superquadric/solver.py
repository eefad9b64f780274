"""A batched Levenberg–Marquardt solver for superquadric candidates.

All candidates' 11 × 11 systems are solved in one batched ``np.linalg.solve``; the
residuals and the analytic Jacobian come from a :class:`.residuals.ResidualBatch`. It is
faster than scipy's ``least_squares`` on these small problems (one call's overhead for
every start of every part instead of one per start) and has box bounds on the scales,
exponents and centre by projection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants as C

from .residuals import ResidualBatch

__all__ = ["LOSSES", "LMResult", "levenberg_marquardt", "robust_loss", "rodrigues"]

# scipy's robust losses, by its names.
LOSSES: tuple[str, ...] = ("linear", "soft_l1", "huber", "cauchy")

_DIAG = np.arange(3)
_SKEW_PLUS = np.array([7, 2, 3])    # raveled (2, 1), (0, 2), (1, 0)
_SKEW_MINUS = np.array([5, 6, 1])   # raveled (1, 2), (2, 0), (0, 1)
_DIAG11 = np.arange(11)


def rodrigues(omega: NDArray) -> NDArray:
    """exp([ω]×) for a batch of rotation vectors: I + sin θ K + (1 − cos θ) K²,
    K = [ω/θ]×, written as c I + s K + (1 − c) k kᵀ.

    Parameters
    ----------
    omega : ndarray, shape (s, 3)
        Rotation vectors (axis times angle, rad).

    Returns
    -------
    ndarray, shape (s, 3, 3)
        The rotation matrices.
    """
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


def robust_loss(loss: str, r2: NDArray) -> tuple[NDArray, NDArray]:
    """ρ(z) and ρ'(z) of scipy's losses, z = (r / f_scale)².

    Parameters
    ----------
    loss : {"linear", "soft_l1", "huber", "cauchy"}
        The loss, by scipy's name.
    r2 : ndarray, shape (s, n)
        z, the squared scaled residuals (dimensionless).

    Returns
    -------
    rho, drho : ndarray, shape (s, n)
        ρ(z) and its derivative ρ'(z).
    """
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
class LMResult:
    """What :func:`levenberg_marquardt` returns, per candidate s and group g.

    Attributes
    ----------
    x : ndarray, shape (s, 8)
        The final (a1, a2, a3 (m), e1, e2, tx, ty, tz (m)).
    rot : ndarray, shape (s, 3, 3)
        The final rotations.
    cost : ndarray, shape (s,)
        ½ Σ loss, in residual units.
    evaluations : ndarray of int, shape (g,)
        Candidate-evaluations per group (one per candidate a call).
    status : ndarray of int, shape (s,)
        0 budget, 1 cost change, 2 step size, 3 exact, −1 dropped by the schedule.
    """

    x: NDArray            # (s, 8) a, e, t
    rot: NDArray          # (s, 3, 3)
    cost: NDArray         # (s,) ½ Σ loss, in residual units
    evaluations: NDArray  # (g,) candidate-evaluations per group (one per candidate a call)
    status: NDArray       # (s,) 0 budget, 1 cost change, 2 step size, 3 exact, −1 dropped


def levenberg_marquardt(
    batch: ResidualBatch, x: NDArray, rot: NDArray, lb: NDArray, ub: NDArray,
    max_iter: int | ArrayLike, *, loss: str = "linear", f_scale: float = 1.0,
    schedule: tuple[tuple[int, int], ...] = (), exact_rms: float = 0.0,
    groups: NDArray | None = None,
) -> LMResult:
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
    group's result is that of the group solved alone.

    Parameters
    ----------
    batch : ResidualBatch
        The residuals and Jacobian of the s candidates.
    x : ndarray, shape (s, 8)
        The starts (a1, a2, a3 (m), e1, e2, tx, ty, tz (m)), inside the bounds.
    rot : ndarray, shape (s, 3, 3)
        The starts' rotations.
    lb, ub : ndarray, shape (8,) or (s, 8)
        Box bounds on ``x``.
    max_iter : int or array_like of int, shape (g,)
        Iteration cap, one or one per group.
    loss : {"linear", "soft_l1", "huber", "cauchy"}
        Robust loss of the point rows (scipy's definitions).
    f_scale : float
        Its scale, in residual units.
    schedule : tuple of (int, int)
        ``(iteration, keep)`` pairs: the candidates dropped per group.
    exact_rms : float
        The exact-fit stop (0 = off).
    groups : ndarray of int, shape (s,), optional
        The candidates' groups 0 … g − 1.

    Returns
    -------
    LMResult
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
        rho, drho = robust_loss(loss, r[:, :n] ** 2 / f2)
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
        rot_trial = np.matmul(rot, rodrigues(step[:, 8:]))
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
    return LMResult(out_x, out_rot, out_cost, evaluations, status)
