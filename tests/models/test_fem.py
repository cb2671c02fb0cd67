"""Patch tests of the small FE package against closed-form beam results."""
import numpy as np
import pytest

from models.fem import FeModel, mac_matrix, solve_modes
from models.fem.elements import conm2_mass, frame_from_axis
from models.fem.eigen import static_solve

E, G = 70e9, 27e9
B, H = 0.05, 0.02
A = B * H
I_OUT = B * H ** 3 / 12          # bending with deflection along the orientation normal
I_IN = H * B ** 3 / 12
J = 0.3 * B * H ** 3
RHO = 2700.0
L = 2.0
AXIS = np.array([0.6, 0.8, 0.0])     # an oblique beam
ORIENT = np.array([0.0, 0.0, 1.0])   # local y = global z


def cantilever(n=20, rho=0.0):
    fe = FeModel()
    for i in range(n + 1):
        fe.add_grid(i, AXIS * L * i / n)
    for i in range(n):
        # local y = z: deflection along z is resisted by Iz, along the in-plane normal by Iy
        fe.add_beam("b", i, i + 1, E, G, A, Iy=I_IN, Iz=I_OUT, J=J, orientation=ORIENT, rho=rho)
    fe.fix(0)
    return fe


def tip_displacement(fe, n, load):
    asm = fe.assemble()
    f = np.zeros(fe.n_dof)
    f[fe.dofs(n)] = load
    return (asm.T @ static_solve(asm.K, asm.T.T @ f))[fe.dofs(n)]


def test_cantilever_static_deflections_match_closed_form():
    n = 8
    fe = cantilever(n)
    F = 100.0
    side = np.cross(ORIENT, AXIS)
    u = tip_displacement(fe, n, np.r_[0, 0, F, 0, 0, 0])
    assert u[2] == pytest.approx(F * L ** 3 / (3 * E * I_OUT), rel=1e-10)
    u = tip_displacement(fe, n, np.r_[F * side, 0, 0, 0])
    assert u[:3] @ side == pytest.approx(F * L ** 3 / (3 * E * I_IN), rel=1e-10)
    u = tip_displacement(fe, n, np.r_[F * AXIS, 0, 0, 0])
    assert u[:3] @ AXIS == pytest.approx(F * L / (E * A), rel=1e-10)
    T = 10.0
    u = tip_displacement(fe, n, np.r_[0, 0, 0, T * AXIS])
    assert u[3:] @ AXIS == pytest.approx(T * L / (G * J), rel=1e-10)
    # tip moment: rotation M L / EI
    u = tip_displacement(fe, n, np.r_[0, 0, 0, T * side])
    assert u[3:] @ side == pytest.approx(T * L / (E * I_OUT), rel=1e-10)


def test_cantilever_frequencies_match_euler_bernoulli():
    fe = cantilever(20, rho=RHO)
    asm = fe.assemble()
    f = solve_modes(asm.K, asm.M, 4).frequencies_hz
    beta = np.array([1.8751040687, 4.6940911330])
    w = lambda I: beta ** 2 * np.sqrt(E * I / (RHO * A * L ** 4)) / (2 * np.pi)
    expected = np.sort(np.r_[w(I_OUT), w(I_IN)])
    np.testing.assert_allclose(f, expected, rtol=2e-4)


def test_free_free_beam_has_six_rigid_modes_and_mass():
    fe = cantilever(10, rho=RHO)
    fe.spc.clear()
    asm = fe.assemble()
    r = solve_modes(asm.K, asm.M, 8)
    assert np.all(np.abs(r.frequencies_hz[:6]) < 1e-3)
    assert r.frequencies_hz[6] > 10.0
    R = fe.rigid_body_modes()
    Mrb = R.T @ (fe.global_matrix("M") @ R)
    assert Mrb[0, 0] == pytest.approx(RHO * A * L, rel=1e-12)


def test_conm2_offset_mass_rigid_body_properties():
    m, d, I = 3.0, np.array([0.2, -0.1, 0.4]), np.diag([0.1, 0.2, 0.3])
    fe = FeModel()
    fe.add_grid(1, (1.0, 2.0, 3.0))
    fe.add_mass("m", 1, m, offset=d, inertia=I)
    R = fe.rigid_body_modes(ref=(0, 0, 0))
    Mrb = R.T @ (fe.global_matrix("M") @ R)
    cg = np.array([1.0, 2.0, 3.0]) + d
    assert Mrb[0, 0] == pytest.approx(m)
    # static moments: M[0:3, 3:6] = -m skew(cg)
    np.testing.assert_allclose(Mrb[0:3, 3:6], -m * np.array([[0, -cg[2], cg[1]], [cg[2], 0, -cg[0]],
                                                             [-cg[1], cg[0], 0]]), atol=1e-12)
    np.testing.assert_allclose(Mrb[3:, 3:], I + m * (cg @ cg * np.eye(3) - np.outer(cg, cg)), atol=1e-12)


def test_rbe2_transfers_moment_and_hinge_frees_one_rotation():
    fe = cantilever(4)
    fe.add_grid(100, AXIS * L + np.array([0.0, 0.0, 0.5]))
    fe.add_rbe2(4, [100])
    side = np.cross(ORIENT, AXIS)
    F = 10.0
    asm = fe.assemble()
    f = np.zeros(fe.n_dof)
    f[fe.dofs(100)[:3]] = F * AXIS            # axial force with a 0.5 m offset: tip moment 5 N·m
    u = asm.T @ static_solve(asm.K, asm.T.T @ f)
    rot = u[fe.dofs(4)[3:]] @ side
    assert abs(rot) == pytest.approx(F * 0.5 * L / (E * I_OUT), rel=1e-9)
    # a second beam hinged at the tip about the beam axis: one extra zero-stiffness DOF
    fe2 = cantilever(4, rho=RHO)
    fe2.add_grid(200, AXIS * L)
    fe2.add_grid(201, AXIS * L + side * 0.3)
    fe2.add_beam("flap", 200, 201, E, G, A, I_IN, I_OUT, J, orientation=ORIENT, rho=RHO)
    fe2.add_hinge(4, 200, AXIS)
    asm = fe2.assemble()
    f = solve_modes(asm.K, asm.M, 3).frequencies_hz
    assert abs(f[0]) < 1e-3 < f[1]


def test_mac_identity_and_orthogonality():
    a = np.eye(5)[:, :3]
    m = mac_matrix(a, a)
    np.testing.assert_allclose(m, np.eye(3))


@pytest.mark.parametrize("call, word", [
    (lambda fe: fe.add_beam("b", 1, 2, E, G, -1e-4, 1e-8, 1e-8, 1e-8), "A"),
    (lambda fe: fe.add_beam("b", 1, 1, E, G, 1e-4, 1e-8, 1e-8, 1e-8), "length"),
    (lambda fe: fe.add_rod("r", 1, 2, E, -1.0), "area"),
    (lambda fe: fe.add_hinge(1, 3, (0.0, 0.0, 0.0)), "hinge"),
    (lambda fe: fe.add_mass("m", 1, -2.0), "mass"),
    (lambda fe: fe.add_rotational_spring("s", 1, 2, (1, 0, 0), -5.0), "stiffness"),
])
def test_bad_input_raises_naming_the_parameter(call, word):
    fe = FeModel()
    fe.add_grid(1, (0, 0, 0))
    fe.add_grid(2, (1, 0, 0))
    fe.add_grid(3, (0, 0, 0))
    with pytest.raises(ValueError, match=word):
        call(fe)


def test_frame_and_conm2_validation():
    with pytest.raises(ValueError, match="axis"):
        frame_from_axis((0, 0, 0))
    with pytest.raises(ValueError, match="inertia"):
        conm2_mass(1.0, inertia=np.diag([-1.0, 1.0, 1.0]))


def test_canonical_modes_do_not_depend_on_the_solver_basis():
    """A repeated eigenvalue's basis and every mode's sign are fixed by the structure (models.fem.canonical_modes)."""
    import numpy as np

    from models.fem import canonical_modes
    rng = np.random.default_rng(3)
    n = 8
    m = np.diag(rng.uniform(1.0, 2.0, n))
    # M-orthonormal modes with a triple eigenvalue 0 (rigid-body-like) and distinct others
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    phi = q / np.sqrt(np.diag(m))[:, None]
    phi = np.linalg.solve(np.linalg.cholesky(phi.T @ m @ phi), phi.T).T
    w2 = np.array([0.0, 1e-9, -1e-9, 5.0, 7.0, 9.0, 11.0, 13.0])
    ref = canonical_modes(w2, phi, m)
    # another basis of the triple eigenspace and flipped signs: same canonical modes
    rot, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    other = phi.copy()
    other[:, :3] = phi[:, :3] @ rot
    other[:, [4, 6]] *= -1
    np.testing.assert_allclose(canonical_modes(w2, other, m), ref, atol=1e-12)
    # still M-orthonormal, same span per eigenvalue
    np.testing.assert_allclose(ref.T @ m @ ref, np.eye(n), atol=1e-12)
    np.testing.assert_allclose(np.abs(ref[:, 3:].T @ m @ phi[:, 3:]), np.eye(n - 3), atol=1e-12)


def test_canonical_modes_keep_a_soft_mode_out_of_the_rigid_body_cluster():
    """A soft fictitious-mass mode just above the rigid-body modes (0.027 Hz against max ω² ≈ 8e5, the sized
    VLA bush basis) is its own eigenvalue, not part of the repeated zero: canonical_modes leaves it alone."""
    import numpy as np

    from models.fem import canonical_modes
    rng = np.random.default_rng(5)
    n = 8
    m = np.eye(n)
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    w2 = np.array([-4e-7, 1e-7, 3e-7, 0.0286, 0.065, 40.0, 5e3, 8e5])
    out = canonical_modes(w2, q, m)
    # the soft modes (columns 3, 4) and the others are unchanged up to sign; the zero cluster keeps its span
    for j in range(3, n):
        assert abs(abs(out[:, j] @ q[:, j]) - 1.0) < 1e-12
    np.testing.assert_allclose(np.abs(np.linalg.svd(out[:, :3].T @ q[:, :3])[1]), 1.0, atol=1e-12)
