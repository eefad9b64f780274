"""Grasp-type detection from fingertip positions in the wrist frame (core Alg. 3).

Input ``X`` is the wrist-frame fingertip positions, shape ``(n, 15)`` (thumb x y z, index
x y z, …, little x y z; metres) or ``(n, 5, 3)``; labels are grasp ids ``g1``-``g33``.

* :class:`PsiGraspClassifier` — the paper's detector: ``D_v`` (Eq. 25), the mean squared
  distance over the seven fingertip pairs of :data:`kb.vocabulary.FINGER_PAIRS`; ψ of a
  grasp type is the mean ``D_v`` of its labelled examples; the nearest ψ wins (Eq. 26).
  One scalar cannot separate 33 types, hence
* :class:`GaussianGraspClassifier` — a regularised per-class Gaussian (QDA-like) on the
  seven pair distances and the 15 wrist-frame positions. It keeps its sufficient
  statistics (``n``, ``sum x``, ``sum x x^T`` per class), so the knowledge base stores them
  as plain numbers, learning more logs adds them up exactly, and :meth:`from_moments`
  rebuilds the classifier without pickle.

Both follow the scikit-learn estimator contract (``fit`` returns ``self``, learned state
ends in ``_``) and expose ``classes_`` and ``psi_``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted

from graspkb.kb import constants
from graspkb.kb.vocabulary import FINGER_PAIRS, FINGERS, grasp

__all__ = [
    "FEATURE_NAMES",
    "PsiGraspClassifier",
    "GaussianGraspClassifier",
    "DetectorAccuracy",
    "pair_distances",
    "mean_squared_distance",
    "grasp_features",
    "evaluate_detectors",
]

_PAIR_INDEX = np.array([[FINGERS.index(a), FINGERS.index(b)] for a, b in FINGER_PAIRS])
FEATURE_NAMES: tuple[str, ...] = (
    *(f"d_{a}_{b}" for a, b in FINGER_PAIRS),
    *(f"{f}_{c}" for f in FINGERS for c in "xyz"),
)


def _positions(X: ArrayLike) -> NDArray[np.float64]:
    X = np.asarray(X, dtype=np.float64)
    if X.ndim == 2 and X.shape[1] == 15:
        X = X.reshape(-1, 5, 3)
    if X.ndim != 3 or X.shape[1:] != (5, 3):
        raise ValueError(f"fingertip positions must have shape (n, 15) or (n, 5, 3), got "
                         f"{X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError("fingertip positions must be finite")
    return X


def pair_distances(X: ArrayLike) -> NDArray[np.float64]:
    """Euclidean distances ``d_pq`` of the seven fingertip pairs (Alg. 3 steps 3-4).

    Returns
    -------
    ndarray, shape (n, 7)
        Metres, in the order t-i, t-m, t-r, t-l, i-m, m-r, r-l.
    """
    p = _positions(X)
    return np.linalg.norm(p[:, _PAIR_INDEX[:, 0]] - p[:, _PAIR_INDEX[:, 1]], axis=2)


def mean_squared_distance(X: ArrayLike) -> NDArray[np.float64]:
    """Eq. 25: ``D_v = (1/N) sum_k d_k^2`` over the seven pairs, shape (n,), m^2."""
    return np.mean(pair_distances(X) ** 2, axis=1)


def grasp_features(X: ArrayLike) -> NDArray[np.float64]:
    """Feature vector of the stronger classifier: 7 pair distances + 15 positions (n, 22)."""
    p = _positions(X)
    return np.hstack([pair_distances(p), p.reshape(len(p), 15)])


def _check_labels(y: ArrayLike, n: int) -> NDArray[np.str_]:
    y = np.asarray(y)
    if y.shape != (n,):
        raise ValueError(f"y must have shape ({n},), got {y.shape}")
    if n == 0:
        raise ValueError("cannot fit a grasp classifier on zero labelled grasps")
    return np.array([grasp(str(v)).id for v in y])


def _sorted_classes(labels: Sequence[str]) -> NDArray[np.str_]:
    return np.array(sorted(set(labels), key=lambda g: grasp(g).number))


class PsiGraspClassifier(ClassifierMixin, BaseEstimator):
    """The ψ-threshold grasp detector of core Eqs. 25-26.

    Attributes
    ----------
    classes_ : ndarray of str, shape (k,)
        Grasp ids seen in ``fit``, in taxonomy order.
    psi_ : ndarray, shape (k,)
        ψ per class: mean ``D_v`` of its examples (m^2).
    n_ : ndarray, shape (k,)
        Examples per class.
    """

    def fit(self, X: ArrayLike, y: ArrayLike) -> PsiGraspClassifier:
        dv = mean_squared_distance(X)
        labels = _check_labels(y, len(dv))
        self.classes_ = _sorted_classes(labels)
        index = {g: i for i, g in enumerate(self.classes_)}
        codes = np.array([index[g] for g in labels])
        self.n_ = np.bincount(codes, minlength=len(self.classes_)).astype(np.float64)
        self.psi_ = np.bincount(codes, weights=dv, minlength=len(self.classes_)) / self.n_
        return self

    @classmethod
    def from_moments(cls, classes: Sequence[str], n: ArrayLike,
                     dv_sum: ArrayLike) -> PsiGraspClassifier:
        """Rebuild from stored counts: ψ = ``dv_sum / n`` per class."""
        est = cls()
        est.classes_ = np.asarray(classes)
        est.n_ = np.asarray(n, dtype=np.float64)
        est.psi_ = np.asarray(dv_sum, dtype=np.float64) / est.n_
        return est

    def predict(self, X: ArrayLike) -> NDArray[np.str_]:
        """Eq. 26: the grasp whose ψ is nearest ``D_v`` (ties to the lower grasp number)."""
        check_is_fitted(self, "psi_")
        dv = mean_squared_distance(X)
        return self.classes_[np.argmin(np.abs(dv[:, None] - self.psi_[None, :]), axis=1)]


class GaussianGraspClassifier(ClassifierMixin, BaseEstimator):
    """Regularised per-class Gaussian (QDA-like) on :func:`grasp_features`.

    Parameters
    ----------
    shrinkage : float
        Weight in [0, 1] of the pooled covariance in each class covariance.
    reg_covar : float
        Added to every covariance diagonal (m^2).

    Attributes
    ----------
    classes_, psi_, n_ : as :class:`PsiGraspClassifier`
    sum_ : ndarray, shape (k, 22)
        ``sum x`` per class; ``sumsq_`` shape (k, 22, 22) ``sum x x^T``.
    means_ : ndarray, shape (k, 22)
    covariances_ : ndarray, shape (k, 22, 22)
    priors_ : ndarray, shape (k,)
    """

    def __init__(self, shrinkage: float = constants.GRASP_GAUSSIAN_SHRINKAGE,
                 reg_covar: float = constants.GRASP_GAUSSIAN_REG) -> None:
        self.shrinkage = shrinkage
        self.reg_covar = reg_covar

    @staticmethod
    def moments(X: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.str_], NDArray[np.float64],
                                                     NDArray[np.float64], NDArray[np.float64],
                                                     NDArray[np.float64]]:
        """Sufficient statistics ``(classes, n, dv_sum, sum x, sum x x^T)`` of labelled data."""
        feats = grasp_features(X)
        dv = mean_squared_distance(X)
        labels = _check_labels(y, len(feats))
        classes = _sorted_classes(labels)
        index = {g: i for i, g in enumerate(classes)}
        codes = np.array([index[g] for g in labels])
        k = len(classes)
        n = np.bincount(codes, minlength=k).astype(np.float64)
        dv_sum = np.bincount(codes, weights=dv, minlength=k)
        sums = np.zeros((k, feats.shape[1]))
        np.add.at(sums, codes, feats)
        prods = np.zeros((k, feats.shape[1], feats.shape[1]))
        np.add.at(prods, codes, feats[:, :, None] * feats[:, None, :])
        return classes, n, dv_sum, sums, prods

    def fit(self, X: ArrayLike, y: ArrayLike) -> GaussianGraspClassifier:
        return self._set_moments(*self.moments(X, y))

    @classmethod
    def from_moments(cls, classes: Sequence[str], n: ArrayLike, dv_sum: ArrayLike,
                     sums: ArrayLike, products: ArrayLike, **params: float,
                     ) -> GaussianGraspClassifier:
        """Rebuild from the sufficient statistics the knowledge base stores."""
        return cls(**params)._set_moments(np.asarray(classes), n, dv_sum, sums, products)

    def _set_moments(self, classes, n, dv_sum, sums, products) -> GaussianGraspClassifier:
        if not 0.0 <= self.shrinkage <= 1.0:
            raise ValueError(f"shrinkage must be in [0, 1], got {self.shrinkage}")
        if self.reg_covar <= 0:
            raise ValueError(f"reg_covar must be positive, got {self.reg_covar}")
        n = np.asarray(n, dtype=np.float64)
        if n.size == 0 or np.any(n <= 0):
            raise ValueError("every class needs at least one example")
        self.classes_ = np.asarray(classes)
        self.n_ = n
        self.psi_ = np.asarray(dv_sum, dtype=np.float64) / n
        self.sum_ = np.asarray(sums, dtype=np.float64)
        self.sumsq_ = np.asarray(products, dtype=np.float64)
        self.means_ = self.sum_ / n[:, None]
        scatter = self.sumsq_ - n[:, None, None] * self.means_[:, :, None] * self.means_[:, None, :]
        pooled = scatter.sum(axis=0) / n.sum()
        own = scatter / n[:, None, None]
        d = self.means_.shape[1]
        self.covariances_ = ((1 - self.shrinkage) * own + self.shrinkage * pooled
                             + self.reg_covar * np.eye(d))
        self.priors_ = n / n.sum()
        sign, logdet = np.linalg.slogdet(self.covariances_)
        if np.any(sign <= 0):
            raise ValueError("a class covariance is not positive definite; increase "
                             "reg_covar")
        self._precisions = np.linalg.inv(self.covariances_)
        self._log_norm = -0.5 * (logdet + d * np.log(2 * np.pi)) + np.log(self.priors_)
        return self

    def _joint_log_likelihood(self, X: ArrayLike) -> NDArray[np.float64]:
        check_is_fitted(self, "means_")
        feats = grasp_features(X)
        diff = feats[:, None, :] - self.means_[None, :, :]
        maha = np.einsum("nki,kij,nkj->nk", diff, self._precisions, diff)
        return self._log_norm[None, :] - 0.5 * maha

    def predict_proba(self, X: ArrayLike) -> NDArray[np.float64]:
        """Posterior over ``classes_`` per example, shape (n, k)."""
        jll = self._joint_log_likelihood(X)
        jll -= jll.max(axis=1, keepdims=True)
        p = np.exp(jll)
        return p / p.sum(axis=1, keepdims=True)

    def predict(self, X: ArrayLike) -> NDArray[np.str_]:
        return self.classes_[np.argmax(self._joint_log_likelihood(X), axis=1)]


@dataclass(frozen=True)
class DetectorAccuracy:
    """Accuracy of both detectors on held-out subjects (``None`` when not measurable)."""

    psi: float | None
    strong: float | None
    n_train: int
    n_test: int
    test_subjects: tuple[str, ...]


def evaluate_detectors(X: ArrayLike, y: ArrayLike, subjects: ArrayLike,
                       test_fraction: float = constants.HELD_OUT_SUBJECT_FRACTION,
                       random_state: int | None = 0) -> DetectorAccuracy:
    """Fit both detectors on some subjects and score them on the others.

    A seeded ``test_fraction`` of the subjects (at least one, never all) is held out. With
    fewer than two subjects nothing can be held out and the accuracies are ``None``.
    """
    X = _positions(X)
    y = np.asarray(y).astype(str)
    subjects = np.asarray(subjects).astype(str)
    unique = np.unique(subjects)
    if len(unique) < 2 or len(y) < 2:
        return DetectorAccuracy(None, None, len(y), 0, ())
    rng = np.random.default_rng(random_state)
    n_test = int(np.clip(round(test_fraction * len(unique)), 1, len(unique) - 1))
    test_subjects = np.sort(rng.permutation(unique)[:n_test])
    test = np.isin(subjects, test_subjects)
    psi = PsiGraspClassifier().fit(X[~test], y[~test])
    strong = GaussianGraspClassifier().fit(X[~test], y[~test])
    return DetectorAccuracy(
        psi=float(np.mean(psi.predict(X[test]) == y[test])),
        strong=float(np.mean(strong.predict(X[test]) == y[test])),
        n_train=int((~test).sum()), n_test=int(test.sum()),
        test_subjects=tuple(test_subjects.tolist()))
