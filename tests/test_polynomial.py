"""Cubic and quintic point-to-point segments: boundary conditions from the derivatives."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from robotraj_gym.planning import cubic, quintic
from robotraj_gym.planning.polynomial import cubic_coefficients, quintic_coefficients


def test_cubic_meets_position_and_velocity_at_both_ends():
    traj = cubic([0.0, 1.0], [2.0, -1.0], 3.0, v0=[0.5, -0.2], vf=[0.0, 0.4])
    np.testing.assert_allclose(traj.position([0.0, 3.0]), [[0.0, 1.0], [2.0, -1.0]], atol=1e-12)
    np.testing.assert_allclose(traj.velocity([0.0, 3.0]), [[0.5, -0.2], [0.0, 0.4]], atol=1e-12)
    assert traj.degree == 3
    # a cubic's acceleration is linear: third derivative constant
    jerk = traj.jerk(np.linspace(0.1, 2.9, 9))
    np.testing.assert_allclose(jerk, np.broadcast_to(jerk[0], jerk.shape), atol=1e-12)


def test_rest_to_rest_cubic_is_symmetric_and_peaks_at_1_5_times_average_speed():
    traj = cubic(0.0, 6.0, 2.0)
    assert traj.position(1.0)[0] == pytest.approx(3.0)
    assert traj.velocity(1.0)[0] == pytest.approx(1.5 * 6.0 / 2.0)


def test_quintic_meets_position_velocity_and_acceleration():
    q0, qf = np.array([0.0, 1.0, -2.0]), np.array([1.0, 3.0, 0.5])
    v0, vf = np.array([0.5, 0.0, -1.0]), np.array([0.2, 0.0, 0.0])
    a0, af = np.array([1.0, 0.0, 0.3]), np.array([0.0, -1.0, 2.0])
    traj = quintic(q0, qf, 2.0, v0=v0, vf=vf, a0=a0, af=af)
    np.testing.assert_allclose(traj.position([0.0, 2.0]), [q0, qf], atol=1e-12)
    np.testing.assert_allclose(traj.velocity([0.0, 2.0]), [v0, vf], atol=1e-12)
    np.testing.assert_allclose(traj.acceleration([0.0, 2.0]), [a0, af], atol=1e-11)


def test_quintic_coefficients_solve_the_six_boundary_equations():
    # Independent oracle: solve the 6x6 linear system of the boundary conditions.
    T, q0, qf, v0, vf, a0, af = 1.7, 0.3, -1.2, 0.4, -0.1, 2.0, -0.5
    rows = []
    for t in (0.0, T):
        rows.append([t**j for j in range(6)])
        rows.append([j * t ** (j - 1) if j else 0.0 for j in range(6)])
        rows.append([j * (j - 1) * t ** (j - 2) if j > 1 else 0.0 for j in range(6)])
    rhs = [q0, v0, a0, qf, vf, af]
    expected = np.linalg.solve(np.array(rows), rhs)
    traj = quintic(q0, qf, T, v0=v0, vf=vf, a0=a0, af=af)
    np.testing.assert_allclose(traj.coefficients[0, :, 0], expected, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("planner", [cubic, quintic])
def test_bad_input(planner):
    with pytest.raises(ValueError, match="tf"):
        planner(0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="v0"):
        planner(0.0, 1.0, 1.0, v0=float("nan"))
    with pytest.raises(ValueError, match="vf must be a scalar or have shape"):
        planner([0.0, 0.0], [1.0, 1.0], 1.0, vf=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="same number of joints"):
        planner([0.0, 0.0], [1.0], 1.0)


# ordinary magnitudes (zero or at least 1e-3): subnormal boundary values are test_extremes' business
entry = st.one_of(st.just(0.0), st.floats(1e-3, 3.0), st.floats(-3.0, -1e-3))
vectors = hnp.arrays(float, 7, elements=entry)
boundary = st.one_of(entry, vectors)


@settings(max_examples=200)
@given(vectors, vectors, st.floats(0.05, 20.0), boundary, boundary, boundary, boundary)
def test_quintic_ordinary_range_matches_the_general_coefficients(q0, qf, tf, v0, vf, a0, af):
    """In the ordinary range quintic() writes (Q1) as one product of weights and boundary values
    (vectors) plus Python-float terms (scalars); it must agree with the general formula
    quintic_coefficients to rounding, for every mix of zero, scalar and vector boundary values."""
    traj = quintic(q0, qf, tf, v0=v0, vf=vf, a0=a0, af=af)
    reference = quintic_coefficients(q0, qf, v0, vf, a0, af, tf)
    powers = tf ** np.arange(6)[:, None]  # a_k T^k: each term's size over the move
    scale = 1.0 + np.abs(reference * powers).max()
    np.testing.assert_allclose(traj.joint_coefficients[0] * powers, reference * powers, rtol=0.0, atol=1e-12 * scale)


@settings(max_examples=100)
@given(vectors, vectors, st.floats(0.05, 20.0), boundary, boundary)
def test_cubic_ordinary_range_matches_the_general_coefficients(q0, qf, tf, v0, vf):
    traj = cubic(q0, qf, tf, v0=v0, vf=vf)
    reference = cubic_coefficients(q0, qf, v0, vf, tf)
    powers = tf ** np.arange(4)[:, None]
    scale = 1.0 + np.abs(reference * powers).max()
    np.testing.assert_allclose(traj.joint_coefficients[0] * powers, reference * powers, rtol=0.0, atol=1e-12 * scale)
