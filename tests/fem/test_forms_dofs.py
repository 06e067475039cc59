"""DOF maps of the membrane system (fem.forms_dofs): full and free vectors, the fixed sparsity
pattern extra terms add into, and the boundaries' validation."""

import numpy as np
import pytest
from _fem_testmesh import quarter_box

from fem.forms import MembraneBoundaries, MembraneSystem
from fem.material import NeoHooke

MAT = NeoHooke.from_young_poisson(0.75e6, 0.45)


@pytest.fixture(scope="module")
def system():
    return MembraneSystem(quarter_box(4, 3, 2), MAT)


def test_expand_puts_the_free_dofs_back_and_zeros_the_fixed(system):
    x_free = np.arange(1.0, system.n_free + 1.0)
    x = system.expand(x_free)
    assert x.shape == (system.n_dofs,) and np.array_equal(x[system.free_dofs], x_free)
    assert np.all(x[system.fixed] == 0.0) and np.all(system.zero_state() == 0.0)


def test_dof_scale_is_a_length_for_u_and_the_shear_modulus_for_p(system):
    s = system.dof_scale()
    n_u_free = int(np.count_nonzero(system.free_dofs < system.n_u))
    assert np.all(s[:n_u_free] == pytest.approx(np.ptp(system.mesh.p[2])))
    assert np.all(s[n_u_free:] == MAT.mu_pa)


def test_extra_entries_outside_the_pattern_are_refused(system):
    """A diagonal extra tangent lies in the pattern and adds to the diagonal; an entry coupling
    two DOFs that share no tetrahedron raises."""
    import scipy.sparse as sp

    _, K = system.residual_and_tangent(system.zero_state(), 0.0)
    before = K.diagonal().copy()
    system.add_to_pattern(K, sp.identity(system.n_free, format="csr"))
    assert np.allclose(K.diagonal(), before + 1.0)
    free = {int(d): i for i, d in enumerate(system.free_dofs)}
    X = system.node_locations()
    has_free = np.array([any(d in free for d in range(3 * n, 3 * n + 3)) for n in range(X.shape[1])])
    near = int(np.argmin(np.linalg.norm(X, axis=0)))  # the centre of the chamber face
    far = int(np.argmax(np.where(has_free, np.linalg.norm(X - X[:, [near]], axis=0), -1.0)))
    rows = [free[d] for d in range(3 * near, 3 * near + 3) if d in free]
    cols = [free[d] for d in range(3 * far, 3 * far + 3) if d in free]
    assert rows and cols
    with pytest.raises(ValueError, match="outside the sparsity pattern"):
        system.pattern_positions(np.array(rows[:1]), np.array(cols[:1]))


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("constraints", {"clamped": (0, 3)}, "`constraints` = .* is outside the allowed range: boundary names → comp"),
        ("pressure_face", "", "`pressure_face` = '' must be a boundary name"),
        ("facet_intorder", 0, "`facet_intorder` = 0 is outside the allowed range: an integer ≥ 1"),
    ],
)
def test_membrane_boundaries_refuse_a_bad_value(field, value, match):

    with pytest.raises(ValueError, match=match):
        MembraneBoundaries(**{field: value})
