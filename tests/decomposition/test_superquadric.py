import numpy as np
import pytest
from scipy.optimize._numdiff import approx_derivative
from scipy.spatial.transform import Rotation

from graspkb.decomposition.superquadric import (
    Superquadric,
    _Batch,
    fit_superquadric,
    fit_superquadrics,
    superquadric_volume,
)


def _pose(seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(-0.3, 0.3, 3), Rotation.random(random_state=rng).as_matrix()


def test_inside_outside_at_known_points():
    sq = Superquadric([0.1, 0.2, 0.3], (1.0, 1.0))  # an ellipsoid at the origin
    f = sq.inside_outside([[0.1, 0, 0], [0, 0.2, 0], [0, 0, 0.3], [0, 0, 0], [0.2, 0, 0]])
    # on the surface: 1; centre: 0 (floored); twice out along x: (0.2/0.1)^2 = 4.
    assert f == pytest.approx([1, 1, 1, 0, 4], abs=1e-12)
    box = Superquadric([0.1, 0.1, 0.1], (0.5, 0.5))
    # F((a, a, 0)) = (1 + 1)^(e2/e1) = 2 for any e1 = e2.
    assert box.inside_outside([[0.1, 0.1, 0.0]]) == pytest.approx([2.0])


def test_pose_convention_world_equals_r_local_plus_t():
    t, r = _pose(3)
    sq = Superquadric([0.05, 0.02, 0.1], (0.5, 1.2), t, r)
    tip = r @ np.array([0.0, 0.0, 0.1]) + t  # the local +z pole
    assert sq.inside_outside(tip[None]) == pytest.approx([1.0])
    np.testing.assert_allclose(sq.world_T_local[:3, :3], r)
    np.testing.assert_allclose(Superquadric.from_params(sq.params).rotation, r, atol=1e-12)
    assert sq.as_vector().shape == (15,) and sq.as_vector()[-1] == pytest.approx(sq.volume)


def test_volume_sphere_and_box_limit():
    assert superquadric_volume([0.1] * 3, (1, 1)) == pytest.approx(4 / 3 * np.pi * 0.1**3)
    # Octahedron |x|+|y|+|z| <= a (e1 = e2 = 2): volume 4/3 a^3.
    assert superquadric_volume([0.1] * 3, (2, 2)) == pytest.approx(4 / 3 * 0.1**3)
    # Box limit: 8 a1 a2 a3 as e -> 0; at e = 0.01 within 1 %.
    v = superquadric_volume([0.1, 0.2, 0.3], (0.01, 0.01))
    assert v == pytest.approx(8 * 0.1 * 0.2 * 0.3, rel=0.01)
    # Cylinder limit e1 -> 0, e2 = 1: pi a^2 * 2 h.
    v = superquadric_volume([0.1, 0.1, 0.3], (0.01, 1.0))
    assert v == pytest.approx(np.pi * 0.01 * 0.6, rel=0.01)


def test_surface_samples_lie_on_surface_and_mesh_is_closed():
    t, r = _pose(1)
    sq = Superquadric([0.03, 0.05, 0.08], (0.3, 1.5), t, r)
    pts = sq.sample_surface(2000, seed=0)
    assert np.abs(sq.inside_outside(pts) - 1).max() < 1e-9
    mesh = sq.to_mesh(resolution=48)
    assert mesh.is_watertight
    assert mesh.volume == pytest.approx(sq.volume, rel=0.02)


def test_surface_sampling_is_area_uniform_on_a_sphere():
    # On a sphere a uniform sample puts 1/2 of the points in |z| < r/2 (Archimedes).
    pts = Superquadric([1.0, 1.0, 1.0], (1.0, 1.0)).sample_surface(20000, seed=0)
    assert np.mean(np.abs(pts[:, 2]) < 0.5) == pytest.approx(0.5, abs=0.015)


def _assert_jacobian_is_finite_differences(batch, x, rots, jt):
    """Each candidate's analytic Jacobian jt[k] (11, rows) against 3-point differences of
    its residuals alone (``batch.take``); columns a, e, t, then the rotation increment ω."""
    for k in range(len(x)):
        one = batch.take(np.array([k]))

        def res(v, k=k, one=one):
            rot = rots[k] @ Rotation.from_rotvec(v[8:]).as_matrix()
            return one.evaluate(v[None, :8], rot[None], jac=False)[0][0]

        num = approx_derivative(res, np.r_[x[k], 0.0, 0.0, 0.0], method="3-point",
                                rel_step=1e-7, abs_step=1e-7)
        np.testing.assert_allclose(jt[k].T, num, rtol=1e-5, atol=1e-6 * np.abs(num).max())


@pytest.mark.parametrize("radial", [False, True])
def test_analytic_jacobian_matches_finite_differences(radial):
    # Columns: a (3), e (2), t (3), then a rotation increment ω with R <- R exp([ω]x).
    rng = np.random.default_rng(0)
    pts = rng.uniform(-0.1, 0.1, (40, 3))
    rots = Rotation.from_euler("ZYX", [[0.4, -0.3, 0.2], [-1.0, 0.5, 2.0], [0.0, 0.0, 0.0],
                                       [0.3, 0.2, -0.1]]).as_matrix()
    x = np.array([[0.04, 0.06, 0.07, 0.5, 0.8, 0.01, -0.02, 0.03],
                  [0.05, 0.03, 0.09, 1.6, 0.2, 0.0, 0.01, 0.0],
                  [0.05, 0.05, 0.05, 3.0, 3.5, 0.0, 0.0, 0.0],
                  [0.30, 0.02, 0.25, 0.7, 1.1, 0.01, 0.0, -0.01]])  # extent rows on
    batch = _Batch(np.ascontiguousarray(pts.T), np.array([0.01, 0.02, 0.03, 0.04]),
                   extent_weight=2.0, extent_margin=0.1, radial=radial)
    _, jt, _ = batch.evaluate(x, rots)
    assert jt.shape == (4, 11, 46)
    _assert_jacobian_is_finite_differences(batch, x, rots, jt)



def test_support_is_the_farthest_reach_of_the_solid():
    # An ellipsoid's support is sqrt(sum (a_k u_k)^2) (+ u . t): along (1, 1, 0) / sqrt 2,
    # sqrt((0.03^2 + 0.04^2) / 2) = 0.035355; its lowest point along z is 0.2 - 0.12.
    ell = Superquadric([0.03, 0.04, 0.12], (1.0, 1.0), [0.0, 0.0, 0.2])
    assert ell.support([1.0, 1.0, 0.0]) == pytest.approx(0.035355, abs=1e-6)
    assert -ell.support([0.0, 0.0, -1.0]) == pytest.approx(0.08, abs=1e-12)
    # Any shape and pose: the farthest of 200 000 surface samples along the direction, to
    # 0.05 mm (e1 = 3 is concave, reached as its hull with e = 1.9: to 1 mm).
    rng = np.random.default_rng(0)
    for k, eps in enumerate([(0.1, 0.1), (0.1, 1.0), (0.5, 1.5), (1.8, 0.3), (3.0, 0.5)]):
        sq = Superquadric([0.03, 0.05, 0.08], eps, *_pose(k))
        pts = sq.sample_surface(200_000, seed=k, resolution=96)
        for u in rng.normal(size=(3, 3)):
            u /= np.linalg.norm(u)
            tol = 1e-3 if eps[0] > 2 else 5e-5
            assert sq.support(u) == pytest.approx((pts @ u).max(), abs=tol)
    with pytest.raises(ValueError, match="finite non-zero 3-vector"):
        ell.support([0.0, 0.0, 0.0])


@pytest.mark.parametrize("radial", [False, True])
def test_support_row_jacobian_matches_finite_differences(radial):
    # The support row w max(0, c - n . t + h(R^T n)) after the six extent rows: tilted
    # plane n . p >= c that candidates 0, 1 and 3 reach below and candidate 2 clears.
    rng = np.random.default_rng(2)
    pts = rng.uniform(-0.1, 0.1, (40, 3))
    rots = Rotation.from_euler("ZYX", [[0.4, -0.3, 0.2], [-1.0, 0.5, 2.0], [0.0, 0.0, 0.0],
                                       [0.3, 0.2, -0.1]]).as_matrix()
    x = np.array([[0.04, 0.06, 0.07, 0.5, 0.8, 0.01, -0.02, 0.03],
                  [0.05, 0.03, 0.09, 1.6, 0.2, 0.0, 0.01, 0.0],
                  [0.02, 0.02, 0.02, 1.0, 1.0, 0.0, 0.0, 0.2],
                  [0.30, 0.02, 0.25, 0.7, 0.1, 0.01, 0.0, -0.01]])
    normal = np.array([0.2, -0.3, 0.9]) / np.linalg.norm([0.2, -0.3, 0.9])
    plane = np.append(normal, -0.02)
    batch = _Batch(np.ascontiguousarray(pts.T), np.array([0.01, 0.02, 0.03, 0.04]),
                   extent_weight=2.0, extent_margin=0.1, radial=radial, support=plane,
                   support_weight=5.0)
    r, jt, _ = batch.evaluate(x, rots)
    assert jt.shape == (4, 11, 47)
    assert (r[[0, 1, 3], -1] > 0).all() and r[2, -1] == 0.0
    _assert_jacobian_is_finite_differences(batch, x, rots, jt)


def test_support_plane_keeps_a_dome_on_the_table():
    # The upper half of a 5 cm sphere resting on its cut (a dome on the table z = 0): the
    # whole sphere fits its points exactly and reaches 5 cm into the table. With the
    # table as support plane the solid stays above it (within a millimetre), still as
    # tall and as wide as the dome to 1 cm, its surface within 1 cm of the points.
    pts = Superquadric([0.05] * 3, (1.0, 1.0)).sample_surface(3000, seed=0)
    pts = pts[pts[:, 2] > 0.0]
    free = fit_superquadric(pts)
    assert -free.support([0.0, 0.0, -1.0]) == pytest.approx(-0.05, abs=1e-3)
    fit = fit_superquadric(pts, support=([0.0, 0.0, 1.0], 0.0))
    assert -fit.support([0.0, 0.0, -1.0]) >= -1e-3
    assert fit.support([0.0, 0.0, 1.0]) == pytest.approx(0.05, abs=0.01)
    assert fit.support([1.0, 0.0, 0.0]) == pytest.approx(0.05, abs=0.01)
    assert fit.diagnostics["rms"] < 0.01
    # the normal need not be unit: n . p >= c is scaled with it
    twice = fit_superquadric(pts, support=([0.0, 0.0, 2.0], 0.0))
    np.testing.assert_allclose(twice.scale, fit.scale, rtol=1e-9)
    for bad, match in [(([0.0, 0.0, 0.0], 0.0), "finite non-zero"),
                       ("table", r"support must be \(normal, offset\)"),
                       (([0.0, 1.0], 0.0), r"support must be \(normal, offset\)"),
                       (([0.0, 0.0, 1.0], np.nan), "offset finite")]:
        with pytest.raises(ValueError, match=match):
            fit_superquadric(pts, support=bad)


@pytest.mark.parametrize("radial", [False, True])
def test_float32_evaluation_matches_float64(radial):
    # The solver's fast path: the same residuals and Jacobian to float32 rounding (the
    # analytic Jacobian itself is checked in float64 above).
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.1, 0.1, (50, 3))
    rots = Rotation.from_euler("ZYX", [[0.4, -0.3, 0.2], [-1.0, 0.5, 2.0]]).as_matrix()
    x = np.array([[0.04, 0.06, 0.07, 0.5, 0.8, 0.01, -0.02, 0.03],
                  [0.08, 0.03, 0.09, 0.1, 1.9, 0.0, 0.01, 0.0]])
    out = {}
    for dtype in (np.float64, np.float32):
        batch = _Batch(np.ascontiguousarray(pts.T), np.array([0.01, 0.02]),
                       extent_weight=2.0, extent_margin=0.1, radial=radial, dtype=dtype)
        out[dtype] = batch.evaluate(x, rots)
    (r64, jt64, h64), (r32, jt32, h32) = out[np.float64], out[np.float32]
    assert r32.dtype == jt32.dtype == np.float64  # what the solver sums stays float64
    np.testing.assert_allclose(h32, h64, rtol=1e-5)
    np.testing.assert_allclose(r32, r64, rtol=1e-4, atol=1e-5 * np.abs(r64).max())
    np.testing.assert_allclose(jt32, jt64, rtol=1e-3, atol=1e-5 * np.abs(jt64).max())

def _equivalent(fit, true):
    """Compare scales/exponents up to the symmetry that swaps the local axes.

    (a1, a2, a3, e1, e2) describes the same solid as (a2, a1, a3, e1, e2) rotated 90
    degrees about z, and when e1 = e2 the three axes are interchangeable."""
    cands = [(fit.scale, fit.eps), (fit.scale[[1, 0, 2]], fit.eps)]
    if abs(fit.eps[0] - fit.eps[1]) < 0.15:
        for perm in ([2, 1, 0], [0, 2, 1], [1, 2, 0], [2, 0, 1]):
            cands.append((fit.scale[perm], fit.eps))
    return min(cands, key=lambda c: np.abs(c[0] / true.scale - 1).max())


@pytest.mark.parametrize("scale, eps", [
    ((0.03, 0.05, 0.08), (0.5, 0.5)),
    ((0.04, 0.04, 0.10), (0.1, 1.0)),   # cylinder
    ((0.02, 0.06, 0.04), (0.1, 0.1)),   # box
    ((0.05, 0.05, 0.05), (1.0, 1.0)),   # sphere
    ((0.03, 0.07, 0.05), (1.5, 0.3)),
    ((0.06, 0.03, 0.02), (0.8, 1.8)),
])
def test_recovers_known_superquadrics(scale, eps):
    t, r = _pose(int(1000 * scale[0] + 10 * eps[1]))
    true = Superquadric(scale, eps, t, r)
    fit = fit_superquadric(true.sample_surface(1500, seed=2))
    scale_fit, eps_fit = _equivalent(fit, true)
    np.testing.assert_allclose(scale_fit, scale, rtol=0.05)
    np.testing.assert_allclose(eps_fit, eps, atol=0.1)
    np.testing.assert_allclose(fit.translation, t, atol=0.002)
    assert fit.diagnostics["rms"] < 1e-3 and fit.diagnostics["iterations"] > 0


def test_prior_bounds_the_exponents():
    t, r = _pose(5)
    true = Superquadric([0.03, 0.04, 0.08], (0.3, 0.4), t, r)
    fit = fit_superquadric(true.sample_surface(800, seed=0), prior="sphere")
    # Sphere prior, Eq. 4 with deltas 0.2: e in [0.8, 1.2].
    assert 0.8 - 1e-9 <= min(fit.eps) and max(fit.eps) <= 1.2 + 1e-9
    assert fit.diagnostics["n_points"] == 50
    box = fit_superquadric(true.sample_surface(800, seed=0), prior="box")
    assert max(box.eps) <= 0.5 + 1e-9


def test_concave_range():
    true = Superquadric([0.05, 0.05, 0.05], (1.0, 3.0))  # spherical arch
    convex = fit_superquadric(true.sample_surface(1000, seed=0))
    assert max(convex.eps) <= 1.9 + 1e-9
    concave = fit_superquadric(true.sample_surface(1000, seed=0), concave=True)
    assert concave.primitive == "spherical_arch"


def test_fit_rejects_bad_input():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="unknown prior 'cone'"):
        fit_superquadric(rng.normal(size=(50, 3)), prior="cone")
    with pytest.raises(ValueError, match="unknown loss"):
        fit_superquadric(rng.normal(size=(50, 3)), loss="l1")
    with pytest.raises(ValueError, match="at least 11 points, got 5"):
        fit_superquadric(rng.normal(size=(5, 3)))
    with pytest.raises(ValueError, match="identical"):
        fit_superquadric(np.ones((30, 3)))
    with pytest.raises(ValueError, match="collinear"):
        fit_superquadric(np.outer(np.linspace(0, 1, 30), [1, 2, 3]))
    with pytest.raises(ValueError, match="planar"):
        fit_superquadric(np.c_[rng.normal(size=(30, 2)), np.zeros(30)])
    with pytest.raises(ValueError, match="proper rotation"):
        Superquadric([1, 1, 1], (1, 1), rotation=-np.eye(3))
    with pytest.raises(ValueError, match="scale must be positive"):
        Superquadric([1, 0, 1], (1, 1))


def test_open_slice_does_not_grow_along_its_open_axis():
    # The side of a cylinder (radius 4 cm) between z = -3 and +3 cm, no caps: every longer
    # cylinder fits the side as well (unbounded, the fit drifts along that flat direction
    # to a3 = 0.048 m); the soft extent bound (margin 10 %) keeps a3 near 0.03 m.
    side = Superquadric([0.04, 0.04, 0.2], (0.1, 1.0)).sample_surface(20000, seed=0)
    side = side[np.abs(side[:, 2]) <= 0.03]
    fit = fit_superquadric(side)
    axis = np.abs(fit.rotation[2]).argmax()  # the local axis along world z
    assert fit.scale[axis] <= 1.2 * 0.03
    loose = fit_superquadric(side, extent_penalty=False)
    assert loose.scale.max() > 1.4 * 0.03
    radial = [fit.scale[k] for k in range(3) if k != axis]
    assert radial == pytest.approx([0.04, 0.04], rel=0.05)


def test_robust_loss_rejects_fifteen_percent_outliers():
    rng = np.random.default_rng(0)
    true = Superquadric([0.05, 0.03, 0.04], (0.5, 0.8), [0.1, 0.0, 0.2])
    clean = true.sample_surface(1700, seed=0)
    clutter = true.translation + rng.uniform(-0.1, 0.1, (300, 3))  # 15 %
    pts = np.vstack([clean, clutter])
    robust = fit_superquadric(pts, loss="soft_l1")
    np.testing.assert_allclose(np.sort(robust.scale), [0.03, 0.04, 0.05], rtol=0.05)
    assert robust.diagnostics["n_points"] <= 300
    plain = fit_superquadric(pts)
    assert np.abs(np.sort(plain.scale) / [0.03, 0.04, 0.05] - 1).max() > 0.1


def test_radial_refinement_removes_the_noise_bias_of_eq19():
    # A pointy superquadric (e = 1.5, 1.2) with 2 mm noise: Eq. 19 alone shrinks the
    # scales by ~6 % and rounds the shape (e1 1.28); the radial refinement is within 1 %.
    rng = np.random.default_rng(0)
    true = Superquadric([0.05, 0.04, 0.03], (1.5, 1.2))
    pts = true.sample_surface(3000, 0) + rng.normal(0.0, 0.002, (3000, 3))
    plain = fit_superquadric(pts, refine=None, max_points=3000)
    refined = fit_superquadric(pts, max_points=3000)
    target = np.array([0.03, 0.04, 0.05])
    assert np.abs(np.sort(plain.scale) / target - 1).max() > 0.04
    np.testing.assert_allclose(np.sort(refined.scale), target, rtol=0.01)
    assert refined.eps == pytest.approx((1.5, 1.2), abs=0.06)
    with pytest.raises(ValueError, match="refine must be None or 'radial'"):
        fit_superquadric(pts, refine="geometric")


def _quarters(points):
    """Top / middle / bottom slices at the quarter points of z, as the major-axis
    segmentation (core Eq. 6) cuts a standing object: the end slices keep their cap or
    face, the cut faces are open."""
    z = points[:, 2]
    lo, hi = z.min(), z.max()
    quarter = (hi - lo) / 4.0
    return {"top": points[z >= hi - quarter],
            "middle": points[(z > lo + quarter) & (z < hi - quarter)],
            "bottom": points[z <= lo + quarter]}


def _surface(mesh, n, seed):
    import trimesh

    return trimesh.sample.sample_surface(mesh, n, seed=seed)[0]


@pytest.mark.parametrize("seed", [0, 1])
def test_slices_of_a_standing_cylinder_are_cylinders(seed):
    # Radius 3 cm, height 20 cm (the bottle of tests/learning): the top and bottom quarters
    # are 5 cm tall (a3 = 0.025 m) with one closed cap, the middle half 10 cm (a3 = 0.05 m)
    # with none. Every slice must come out a cylinder: e1 small, e2 near 1, a1 = a2 = 0.03.
    import trimesh

    cloud = _surface(trimesh.creation.cylinder(radius=0.03, height=0.2, sections=64),
                     20000, seed)
    half_height = {"top": 0.025, "middle": 0.05, "bottom": 0.025}
    for region, pts in _quarters(cloud).items():
        fit = fit_superquadric(pts, random_state=seed)
        assert fit.primitive == "cylinder", (region, fit)
        assert fit.eps[0] < 0.3 and abs(fit.eps[1] - 1.0) < 0.15, (region, fit.eps)
        axis = np.abs(fit.rotation[2]).argmax()  # the local axis along world z
        assert axis == 2, (region, fit.rotation)
        np.testing.assert_allclose(fit.scale, [0.03, 0.03, half_height[region]], rtol=0.1,
                                   err_msg=region)


@pytest.mark.parametrize("seed", [0, 1])
def test_slices_of_a_standing_box_are_boxes(seed):
    # A 4 x 9 x 24 cm box: the end quarters are 6 cm tall, half-sizes (0.02, 0.045, 0.03)
    # (all differ: 0.045 / 0.03 = 1.5 > 1.2), the middle half (0.02, 0.045, 0.06).
    import trimesh

    cloud = _surface(trimesh.creation.box([0.04, 0.09, 0.24]), 20000, seed)
    half = {"top": 0.03, "middle": 0.06, "bottom": 0.03}
    for region, pts in _quarters(cloud).items():
        fit = fit_superquadric(pts, random_state=seed)
        assert fit.primitive == "box", (region, fit)
        assert max(fit.eps) < 0.3, (region, fit.eps)
        np.testing.assert_allclose(np.sort(fit.scale), np.sort([0.02, 0.045, half[region]]),
                                   rtol=0.1, err_msg=region)


def test_rotation_increment_is_the_exponential_map():
    from graspkb.decomposition.superquadric import _rodrigues

    omega = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, np.pi / 2], [0.3, -1.2, 2.0]])
    rot = _rodrigues(omega)
    np.testing.assert_allclose(rot[0], np.eye(3), atol=1e-15)
    # A quarter turn about z takes x to y.
    np.testing.assert_allclose(rot[1] @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(rot[2], Rotation.from_rotvec(omega[2]).as_matrix(), atol=1e-14)


def test_end_slice_is_not_fitted_as_the_shape_it_was_cut_from():
    # Points on a sampled 1 x 0.9 x 0.8 m box superquadric (e = 0.1) with x >= 0.25: the
    # whole box passes through them exactly, centred 0.25 m beyond the points. The
    # one-sided rows keep the centre within 5 % of a scale of the points (x >= ~0.24), so
    # the slice's x half-size is at most (0.5 - 0.24) / 1 instead of 0.5.
    box = Superquadric([0.5, 0.45, 0.4], (0.1, 0.1))
    pts = box.sample_surface(1500, seed=0)
    fit = fit_superquadric(pts[pts[:, 0] >= 0.25])
    along_x = np.abs(fit.rotation[0]).argmax()  # the local axis along world x
    assert fit.translation[0] >= 0.25 - 0.05 * fit.scale[along_x] - 1e-3
    assert fit.scale[along_x] <= 0.27


@pytest.mark.parametrize("kwargs", [{}, {"refine": None}, {"loss": "soft_l1"},
                                    {"prior": "cylinder"}, {"support": "under the cylinder"}])
def test_batched_fit_equals_separate_fits(kwargs):
    # A 2000-point noisy cylinder and a 150-point box in one batch: the box's rows are
    # padded to the cylinder's sample size and masked, and each set keeps its own start
    # dropping and stopping, so each result is the separate fit's up to rounding
    # (same starts, same steps; only the order of sums over padded rows may differ).
    rng = np.random.default_rng(3)
    true_cyl = Superquadric([0.03, 0.03, 0.08], (0.1, 1.0), *_pose(1))
    cyl = true_cyl.sample_surface(2000, seed=1) + rng.normal(0.0, 5e-4, (2000, 3))
    if kwargs.get("support"):  # a plane through the cylinder's lowest point
        kwargs = {"support": ([0.0, 0.0, 1.0], -true_cyl.support([0.0, 0.0, -1.0]))}
    box = Superquadric([0.05, 0.02, 0.04], (0.1, 0.1), *_pose(2)).sample_surface(150, seed=2)
    batched = fit_superquadrics([cyl, box], **kwargs)
    assert len(batched) == 2
    for pts, fit in zip([cyl, box], batched, strict=True):
        alone = fit_superquadric(pts, **kwargs)
        np.testing.assert_allclose(fit.scale, alone.scale, rtol=1e-6)
        np.testing.assert_allclose(fit.eps, alone.eps, rtol=1e-6)
        np.testing.assert_allclose(fit.translation, alone.translation, atol=1e-9)
        assert fit.diagnostics["iterations"] == alone.diagnostics["iterations"]
        assert fit.diagnostics["status"] == alone.diagnostics["status"]
    # And the batch is not one set twice: the cylinder is the longer (0.08 m vs 0.05 m;
    # the cylinder prior rounds the box a little, hence 15 %).
    assert batched[0].scale.max() == pytest.approx(0.08, rel=0.05)
    assert batched[1].scale.max() == pytest.approx(0.05, rel=0.15)


def test_batched_fit_rejects_bad_sets():
    rng = np.random.default_rng(0)
    good = rng.normal(size=(50, 3))
    with pytest.raises(ValueError, match="at least one"):
        fit_superquadrics([])
    with pytest.raises(ValueError, match=r"point_sets\[1\] needs at least 11 points"):
        fit_superquadrics([good, good[:5]])
    with pytest.raises(ValueError, match=r"point_sets\[1\]: the points are planar"):
        fit_superquadrics([good, np.c_[good[:, :2], np.zeros(50)]])
