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

    (Eleven parameters: the problem — batch, starts, bounds, budget, groups — and,
    keyword-only, the four knobs the fit's stages set differently: loss, scale, schedule,
    exact-fit stop. The state of a solve is :class:`_Race`.)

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
    race = _Race(batch, x, rot, lb, ub, max_iter, groups, loss, f_scale)
    schedule_at = dict(schedule)
    caps = {int(b) for b in race.budget}
    for it in range(int(race.budget.max())):
        if it in caps:
            race.running &= race.cap > it  # a group's cap ends its candidates (status 0)
        if it in schedule_at:
            race.drop_losers(it, schedule_at[it])
        if not race.running.any():
            break
        if exact_rms > 0:
            race.stop_exact(exact_rms)
            if not race.running.any():
                break
        race.iterate()
    return race.result()


class _Race:
    """The solver's state: the candidates still in the race and their outputs.

    Working arrays hold the candidates still in the race (``ids``); a candidate that has
    converged stays in them with its step forced to 0 (it still ranks in the schedule and
    the exact-fit test) until a schedule drop compacts the race; only the running ones are
    evaluated. Only the normal equations of the current points are kept, not their
    residuals or Jacobians. ``x11`` carries the 11 unknowns of a step, the last three
    (the rotation increment) always 0 between steps. The outputs (``out_*``, ``status``)
    are indexed by the original candidate.
    """

    def __init__(self, batch: ResidualBatch, x: NDArray, rot: NDArray, lb: NDArray,
                 ub: NDArray, max_iter: int | ArrayLike, groups: NDArray | None, loss: str,
                 f_scale: float) -> None:
        # the arguments of levenberg_marquardt that set up the state
        s = len(x)
        self.out_x, self.out_rot = x.copy(), rot.copy()
        self.out_cost = np.zeros(s)
        self.out_evals = np.zeros(s, dtype=int)
        self.status = np.zeros(s, dtype=int)
        self.n = batch.points_t.shape[2]
        self.loss, self.f2 = loss, f_scale**2
        gid = np.zeros(s, dtype=int) if groups is None else np.asarray(groups, dtype=int)
        self.gid_all = self.gid = gid
        self.n_groups = int(gid.max()) + 1
        self.budget = np.broadcast_to(np.asarray(max_iter, dtype=int), (self.n_groups,))
        self.batch = batch
        self.ids = np.arange(s)
        self.x11 = np.zeros((s, 11))
        self.x11[:, :8] = x
        self.rot = rot.copy()
        r, jt, self.h = batch.evaluate(self.x11, self.rot)
        self.cost, wts = self.cost_of(r)
        self.a_mat, self.grad = self.normal_equations(jt, r, wts)
        self.n_evals = np.ones(s, dtype=int)
        self.lam = np.full(s, C.SQ_LM_LAMBDA0)
        self.nu = np.full(s, 2.0)
        self.running = np.ones(s, dtype=bool)
        inf3 = np.full((s, 3), np.inf)
        self.lb_full = np.concatenate([np.broadcast_to(lb, (s, 8)), -inf3], axis=1)
        self.ub_full = np.concatenate([np.broadcast_to(ub, (s, 8)), inf3], axis=1)
        self.n_rows = (np.full(s, float(self.n)) if batch.mask is None
                       else batch.mask.sum(axis=1))
        self.s0sq = batch.s0**2
        self.cap = self.budget[gid]
        self.member = gid[None, :] == np.arange(self.n_groups)[:, None]   # (g, s)

    def cost_of(self, r: NDArray) -> tuple[NDArray, NDArray | None]:
        """½ Σ loss of residuals (k, n + m), and ρ' of the point rows (None: linear)."""
        n, f2 = self.n, self.f2
        if self.loss == "linear":
            return 0.5 * np.einsum("ij,ij->i", r, r), None
        rho, drho = robust_loss(self.loss, r[:, :n] ** 2 / f2)
        c = 0.5 * (f2 * rho.sum(axis=1) + np.einsum("ij,ij->i", r[:, n:], r[:, n:]))
        return c, drho

    def normal_equations(self, jt: NDArray, r: NDArray, wts: NDArray | None
                         ) -> tuple[NDArray, NDArray]:
        """A = J̃ᵀJ̃ (k, 11, 11) and g = J̃ᵀr̃ (k, 11); scales a fresh ``jt`` in place."""
        n = self.n
        if wts is not None:
            sw = np.sqrt(wts)
            jt[:, :, :n] *= sw[:, None, :]
            r = r.copy()
            r[:, :n] *= sw
        return (np.matmul(jt, jt.transpose(0, 2, 1)),
                np.matmul(jt, r[:, :, None])[:, :, 0])

    def keep(self, sel: NDArray) -> None:
        """Compact the race to the candidates at positions ``sel``."""
        for name in ("ids", "gid", "x11", "rot", "h", "a_mat", "grad", "n_evals", "cost",
                     "lam", "nu", "running", "lb_full", "ub_full", "n_rows", "s0sq", "cap"):
            setattr(self, name, getattr(self, name)[sel])
        self.member = self.member[:, sel]
        self.batch = self.batch.take(sel)

    def write_out(self) -> None:
        """Copy the race's states into the outputs."""
        ids = self.ids
        self.out_x[ids], self.out_rot[ids] = self.x11[:, :8], self.rot
        self.out_cost[ids], self.out_evals[ids] = self.cost, self.n_evals

    def drop_losers(self, it: int, n_keep: int) -> None:
        """Keep the ``n_keep`` lowest costs · s0² of every group still in its budget."""
        score = self.cost * self.s0sq
        sel = np.ones(len(self.ids), dtype=bool)
        for g in range(self.n_groups):
            members = np.flatnonzero(self.gid == g)
            if self.budget[g] > it and n_keep < len(members):
                sel[members[np.argsort(score[members])[n_keep:]]] = False
        if not sel.all():
            self.status[self.ids[~sel]] = -1
            self.write_out()
            self.keep(np.flatnonzero(sel))

    def stop_exact(self, exact_rms: float) -> None:
        """Stop every group whose leader passes through its points.

        Every group at once (groups are few): its lowest cost · s0², and whether that
        candidate's point residuals F^e1 − 1 have an RMS below ``exact_rms``."""
        member = self.member
        best = np.where(member, self.cost * self.s0sq, np.inf).argmin(axis=1)   # (g,)
        res2 = np.square(self.h[best] - 1.0)
        if self.batch.mask is not None:
            res2 *= self.batch.mask[best]
        exact = ((0.5 * np.sqrt(res2.sum(axis=1) / self.n_rows[best]) < exact_rms)
                 & (member & self.running).any(axis=1))
        if exact.any():
            self.status[self.ids[best[exact]]] = 3
            self.running &= ~exact[self.gid]

    def propose(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """The damped, projected step of every candidate: step (k, 11), trial state
        (k, 11), trial rotation (k, 3, 3) and predicted decrease (k,)."""
        x11, a_mat, grad = self.x11, self.a_mat, self.grad
        held = ((x11 <= self.lb_full) & (grad > 0)) | ((x11 >= self.ub_full) & (grad < 0))
        held |= ~self.running[:, None]                              # converged: δ = 0
        free = ~held
        # (A + λ diag A) δ = −g on the free variables, δ = 0 on the held ones.
        diag = np.diagonal(a_mat, axis1=1, axis2=2)
        m = a_mat * (free[:, :, None] & free[:, None, :])
        m[:, _DIAG11, _DIAG11] = np.where(held, 1.0,
                                          diag + self.lam[:, None] * np.maximum(diag, 1e-30))
        step = np.linalg.solve(m, (-grad * free)[:, :, None])[:, :, 0]
        trial = np.minimum(np.maximum(x11 + step, self.lb_full), self.ub_full)
        step = trial - x11
        predicted = -np.einsum("ij,ij->i", step,
                               grad + 0.5 * np.matmul(a_mat, step[:, :, None])[:, :, 0])
        return step, trial, np.matmul(self.rot, rodrigues(step[:, 8:])), predicted

    def iterate(self) -> None:
        """One step: propose, evaluate the running candidates, accept or damp, stop the
        converged."""
        step, trial, rot_trial, predicted = self.propose()
        running, cost = self.running, self.cost
        run = np.flatnonzero(running)
        all_run = len(run) == len(self.ids)
        if all_run:
            r_t, jt_lazy, h_t = self.batch.evaluate(trial, rot_trial, jac="lazy")
            cost_t, wts_t = self.cost_of(r_t)
        else:
            # Converged candidates (step 0) wait for the next compaction: only the
            # running ones are evaluated; the others keep their cost (gain 0).
            r_t, jt_lazy, h_t = self.batch.evaluate(trial[run], rot_trial[run], jac="lazy",
                                                    sel=run)
            cost_run, wts_t = self.cost_of(r_t)
            cost_t = cost.copy()
            cost_t[run] = cost_run
        self.n_evals += running
        lam, nu = self.lam, self.nu
        near_gauss_newton = lam <= C.SQ_LM_LAMBDA_CONVERGED
        gain = (cost - cost_t) / np.maximum(predicted, 1e-12 * cost + 1e-300)
        accept = running & (gain > 0) & np.isfinite(cost_t)
        # Nielsen's update of λ.
        gain = np.minimum(np.maximum(gain, 0.0), 1.0)
        self.lam = np.where(accept, lam * np.maximum(1.0 / 3.0, 1.0 - (2.0 * gain - 1.0) ** 3),
                            lam * nu)
        self.nu = np.where(accept, 2.0, 2.0 * nu)
        small_step = (np.abs(step) <= C.SQ_LM_XTOL * (np.abs(self.x11) + C.SQ_LM_XTOL)
                      ).all(axis=1)
        # A small decrease means convergence only for a nearly undamped step: a heavily
        # damped one is short and decreases little anywhere.
        small_change = accept & near_gauss_newton & (cost - cost_t <= C.SQ_LM_FTOL * cost)
        # The accepted steps (accepted ⊆ running = run), and their Jacobians' normal
        # equations; x11's rotation increment stays 0 (the step is in rot).
        acc = np.flatnonzero(accept)
        if len(acc):
            pos = acc if all_run else np.searchsorted(run, acc)
            every = len(pos) == len(r_t)
            self.x11[acc, :8] = trial[acc, :8]
            self.rot[acc] = rot_trial[acc]
            cost[acc] = cost_t[acc]
            self.h[acc] = h_t if every else h_t[pos]
            jt_acc = jt_lazy(None if every else pos)
            self.a_mat[acc], self.grad[acc] = self.normal_equations(
                jt_acc, r_t if every else r_t[pos],
                None if wts_t is None else (wts_t if every else wts_t[pos]))
        done = running & (small_change | small_step | (self.lam > C.SQ_LM_LAMBDA_MAX))
        if done.any():
            self.status[self.ids[done]] = np.where(small_change[done], 1, 2)
            running &= ~done

    def result(self) -> LMResult:
        """The outputs, after a last :meth:`write_out`."""
        self.write_out()
        evaluations = np.bincount(self.gid_all, weights=self.out_evals,
                                  minlength=self.n_groups).astype(int)
        return LMResult(self.out_x, self.out_rot, self.out_cost, evaluations, self.status)
