import numpy as np
import pytest

from benchsuite.api import BenchsuiteError
from benchsuite.structure import modal_structure, typical_section


def test_state_space_form():
    st = typical_section(a=-0.2, x_alpha=0.1, r_alpha2=0.24, omega_ratio=0.4, mu=20)
    A, B = st.state_space()
    M, K = st.M, st.K
    np.testing.assert_allclose(A[:2, 2:], np.eye(2))
    np.testing.assert_allclose(A[2:, :2], -np.linalg.solve(M, K))
    np.testing.assert_allclose(B[2:], np.linalg.inv(M))
    np.testing.assert_allclose(B[:2], 0)


def test_uncoupled_section_has_its_natural_frequencies():
    st = typical_section(a=0.0, x_alpha=0.0, r_alpha2=0.25, omega_ratio=0.5, mu=20)
    np.testing.assert_allclose(st.natural_frequencies(), [0.5, 1.0])


def test_coupled_section_frequencies_bracket_uncoupled():
    # static coupling x_alpha pushes the two frequencies apart (Bisplinghoff et al. sec. 9-6)
    st = typical_section(a=-0.2, x_alpha=0.1, r_alpha2=0.24, omega_ratio=0.4, mu=20)
    w = st.natural_frequencies()
    assert w[0] < 0.4 and w[1] > 1.0


def test_added_mass_changes_only_M():
    st = typical_section(a=-0.2, x_alpha=0.1, r_alpha2=0.24, omega_ratio=0.4, mu=20)
    s2 = st.with_added_mass(np.eye(2) * 0.1)
    np.testing.assert_allclose(s2.M - st.M, np.eye(2) * 0.1)
    np.testing.assert_allclose(s2.K, st.K)
    assert st.with_added_mass(None) is st


def test_modal_structure():
    st = modal_structure([2.0, 1.0], [10.0, 30.0], mu=100.0, omega_ref=10.0, damping_ratios=[0.01, 0.02])
    np.testing.assert_allclose(st.natural_frequencies(), [1.0, 3.0])
    A, _ = st.state_space()
    lam = np.linalg.eigvals(A)
    zeta = -lam.real / np.abs(lam)
    np.testing.assert_allclose(np.sort(zeta), [0.01, 0.01, 0.02, 0.02], rtol=1e-10)


def test_bad_section_rejected():
    with pytest.raises(BenchsuiteError):
        typical_section(a=0, x_alpha=1.0, r_alpha2=0.5, omega_ratio=1, mu=10)  # M not positive definite
    with pytest.raises(BenchsuiteError):
        typical_section(a=0, x_alpha=0.1, r_alpha2=0.5, omega_ratio=1, mu=-1)


def test_modal_structure_from_generalized_stiffnesses():
    """A finite-element model's modal masses and stiffnesses give omega_i = sqrt(k_i / m_i)."""
    st = modal_structure([2.0, 1.0], generalized_stiffnesses=[200.0, 900.0], mu=100.0, omega_ref=10.0)
    np.testing.assert_allclose(st.natural_frequencies(), [1.0, 3.0])
    assert st.params["frequencies"] == pytest.approx([10.0, 30.0]) and st.params["generalized_stiffnesses"] == [200.0, 900.0]
    with pytest.raises(BenchsuiteError, match="one of them"):
        modal_structure([2.0, 1.0], [10.0, 30.0], mu=1.0, omega_ref=1.0, generalized_stiffnesses=[1.0, 1.0])
    with pytest.raises(BenchsuiteError, match="one of them"):
        modal_structure([2.0, 1.0], mu=1.0, omega_ref=1.0)
    with pytest.raises(BenchsuiteError, match="positive"):
        modal_structure([2.0, 1.0], generalized_stiffnesses=[1.0, -1.0], mu=1.0, omega_ref=1.0)
