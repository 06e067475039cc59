r"""Compiled (numba) element loop of the mixed neo-Hookean residual and tangent.

The same element residual and matrix as the ``"structured"`` numpy kernel of
:class:`fem.forms.MembraneSystem` (Taylor–Hood P2/P1, perturbed-Lagrangian neo-Hookean energy),
one element at a time: :func:`element_loop` (compiled on first use, cached on disk) and
:func:`assemble`, which runs it over :data:`CHUNKS` fixed element chunks on one or more threads
(the summation order, hence the result, does not depend on the thread count). :func:`available`
tells whether numba imports; :func:`scatter_map` maps element entries to the CSR data of the
free-DOF matrix.

``docs/fem.md`` ("fem.compiled_kernel") has the element formulas and the measured speed-up.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

__all__ = ["CHUNKS", "ElementArrays", "assemble", "available", "element_loop", "scatter_map"]

#: Fixed element chunks of :func:`assemble` (the summation order, hence the result, depends on
#: this number only, not on the threads that run them).
CHUNKS = 2


def available() -> bool:
    """Whether numba imports here (else :mod:`fem.forms` falls back to its numpy kernel)."""
    try:
        import numba  # noqa: F401
    except Exception:  # ImportError, or a numba built against another numpy
        return False
    return True


def local_order(nb: int = 10, n_extra: int = 4) -> np.ndarray:
    """Element DOF (order of :class:`fem.forms.MembraneSystem`: 3 a + i, then the pressures) of
    each row of the compiled kernel's local matrix (component-major: i nb + a, then the pressures)."""
    comp, node = np.divmod(np.arange(3 * nb), nb)
    return np.concatenate([3 * node + comp, 3 * nb + np.arange(n_extra)])


def scatter_map(edofs_free: np.ndarray, positions: np.ndarray, nb: int) -> tuple[np.ndarray, np.ndarray]:
    """The free-DOF index of every local element DOF ``(ne, nd)`` and the position in the CSR data
    of every local element entry ``(ne, nd, nd)`` (−1 where the row or column is constrained), in
    the kernel's local order (:func:`local_order`), from the element-order ``positions`` of
    :class:`fem.forms._Pattern`."""
    ne, nd = edofs_free.shape
    order = local_order(nb, nd - 3 * nb)
    return (
        np.ascontiguousarray(edofs_free[:, order]),
        np.ascontiguousarray(positions[:, order][:, :, order], dtype=np.int32),
    )


@functools.lru_cache(maxsize=None)
def element_loop():
    """The compiled function (built on first call; numba's on-disk cache makes later processes
    skip the compilation)::

        loop(x, udofs, pdofs, dN, Np, dx, mu, kappa, efree, positions, r_out, data_out, with_matrix)

    ``x`` full DOF vector; ``udofs (ne, 3 nb)``, ``pdofs (ne, np)`` global DOFs of each element
    (nb = 10, np = 4 for P2/P1 tetrahedra, 27 and 8 for Q2/Q1 hexahedra);
    ``dN (ne, nq, nb, 3)`` reference shape-function gradients, ``Np (ne, nq, np)`` pressure shape
    values, ``dx (ne, nq)`` quadrature weights × |det J|; ``efree (ne, nd)`` free-DOF index of
    each local element DOF (−1 constrained) and ``positions (ne, nd, nd)``, nd = 3 nb + np, both
    from :func:`scatter_map`.
    Adds the residual into ``r_out`` (free DOFs) and, if ``with_matrix``, the tangent into
    ``data_out`` (CSR data of the free-DOF matrix). Returns the smallest J met (≤ 0: the state is
    inverted somewhere; the outputs are then not to be used).
    """
    import numba

    return numba.njit(cache=True, nogil=True, boundscheck=False)(_element_loop)


@dataclass(frozen=True)
class ElementArrays:
    """The fixed element data of the loop (:func:`element_loop`): per element its displacement and
    pressure DOFs ``udofs``, ``pdofs``, the basis gradients ``dN``, pressure shape values ``Np`` and
    quadrature weights ``dx``; the moduli ``mu``, ``kappa`` (Pa); the free-DOF index of each
    element DOF ``efree`` and the CSR position of each element-matrix entry ``positions``
    (:func:`scatter_map`); the numbers of free DOFs ``n_free`` and of CSR entries ``nnz``."""

    udofs: np.ndarray
    pdofs: np.ndarray
    dN: np.ndarray
    Np: np.ndarray
    dx: np.ndarray
    mu: float
    kappa: float
    efree: np.ndarray
    positions: np.ndarray
    n_free: int
    nnz: int


def assemble(x, elements: ElementArrays, with_matrix: bool, threads: int = 1):
    """The residual (free DOFs) and, if ``with_matrix``, the CSR data of the tangent at the full
    state ``x``, by :func:`element_loop` over :data:`CHUNKS` fixed element chunks of ``elements``,
    on ``min(threads, CHUNKS)`` threads. Returns ``(r, data or None, smallest J)``."""
    import threading

    e = elements
    udofs, pdofs, dN, Np, dx, mu, kappa = e.udofs, e.pdofs, e.dN, e.Np, e.dx, e.mu, e.kappa
    efree, positions, n_free, nnz = e.efree, e.positions, e.n_free, e.nnz
    loop = element_loop()
    ne = udofs.shape[0]
    bounds = np.linspace(0, ne, CHUNKS + 1).astype(int)
    outs = [(np.zeros(n_free), np.zeros(nnz if with_matrix else 1)) for _ in range(CHUNKS)]
    jmin = np.full(CHUNKS, np.inf)

    errors: list[BaseException] = []

    def run(c: int) -> None:
        a, b = bounds[c], bounds[c + 1]
        try:
            jmin[c] = loop(
                x,
                udofs[a:b],
                pdofs[a:b],
                dN[a:b],
                Np[a:b],
                dx[a:b],
                mu,
                kappa,
                efree[a:b],
                positions[a:b],
                outs[c][0],
                outs[c][1],
                with_matrix,
            )
        except BaseException as exc:  # raised again in the caller's thread, not lost with a helper
            errors.append(exc)

    helpers = []
    if threads > 1:
        for c in range(1, min(threads, CHUNKS)):
            helpers.append(threading.Thread(target=run, args=(c,), daemon=True))
            helpers[-1].start()
    for c in range(CHUNKS):
        if threads <= 1 or c == 0 or c >= threads:
            run(c)
    for t in helpers:
        t.join()
    if errors:
        raise errors[0]
    r, data = outs[0]
    for r_c, data_c in outs[1:]:
        r += r_c
        if with_matrix:
            data += data_c
    return r, (data if with_matrix else None), float(jmin.min())


def _element_loop(x, udofs, pdofs, dN, Np, dx, mu, kappa, efree, positions, r_out, data_out, with_matrix):
    ne, nq, nb, _ = dN.shape
    nu = 3 * nb
    npb = Np.shape[2]
    nd = nu + npb
    ue = np.empty((3, nb))
    pe = np.empty(npb)
    g = np.empty((3, nb))
    h = np.empty((3, nb))
    t = np.empty((3, nb))
    lap = np.empty((nb, nb))
    F = np.empty((3, 3))
    cof = np.empty((3, 3))
    re = np.empty(nd)
    Ke = np.empty((nd, nd))  # local order: component-major, row/column nb i + a, then the npb pressures
    jmin = np.inf
    third = 1.0 / 3.0
    for e in range(ne):
        for a in range(nb):
            for i in range(3):
                ue[i, a] = x[udofs[e, 3 * a + i]]
        for b in range(npb):
            pe[b] = x[pdofs[e, b]]
        re[:] = 0.0
        if with_matrix:
            Ke[:, :] = 0.0
        for q in range(nq):
            w = dx[e, q]
            for i in range(3):
                for jj in range(3):
                    s = 1.0 if i == jj else 0.0
                    for a in range(nb):
                        s += ue[i, a] * dN[e, q, a, jj]
                    F[i, jj] = s
            cof[0, 0] = F[1, 1] * F[2, 2] - F[1, 2] * F[2, 1]
            cof[0, 1] = F[1, 2] * F[2, 0] - F[1, 0] * F[2, 2]
            cof[0, 2] = F[1, 0] * F[2, 1] - F[1, 1] * F[2, 0]
            cof[1, 0] = F[0, 2] * F[2, 1] - F[0, 1] * F[2, 2]
            cof[1, 1] = F[0, 0] * F[2, 2] - F[0, 2] * F[2, 0]
            cof[1, 2] = F[0, 1] * F[2, 0] - F[0, 0] * F[2, 1]
            cof[2, 0] = F[0, 1] * F[1, 2] - F[0, 2] * F[1, 1]
            cof[2, 1] = F[0, 2] * F[1, 0] - F[0, 0] * F[1, 2]
            cof[2, 2] = F[0, 0] * F[1, 1] - F[0, 1] * F[1, 0]
            J = F[0, 0] * cof[0, 0] + F[0, 1] * cof[0, 1] + F[0, 2] * cof[0, 2]
            if J < jmin:
                jmin = J
            if not J > 0.0:
                continue
            I1 = 0.0
            for i in range(3):
                for jj in range(3):
                    I1 += F[i, jj] * F[i, jj]
            p = 0.0
            for b in range(npb):
                p += Np[e, q, b] * pe[b]
            m = mu * J ** (-2.0 / 3.0)
            iJ = 1.0 / J
            for i in range(3):
                for a in range(nb):
                    sg = 0.0
                    sh = 0.0
                    for jj in range(3):
                        d = dN[e, q, a, jj]
                        sg += F[i, jj] * d
                        sh += cof[i, jj] * d
                    g[i, a] = sg
                    h[i, a] = sh * iJ
            cg = w * m
            ch = w * (p * J - m * I1 * third)
            for i in range(3):
                for a in range(nb):
                    re[i * nb + a] += cg * g[i, a] + ch * h[i, a]
            cp = w * (J - 1.0 - p / kappa)
            for b in range(npb):
                re[nu + b] += cp * Np[e, q, b]
            if not with_matrix:
                continue
            c1 = -2.0 * third * cg
            c3 = w * (2.0 / 9.0 * m * I1 + p * J)
            c4 = w * (m * I1 * third - p * J)
            wJ = w * J
            wk = w / kappa
            # K[(i a), (k b)] = c1 g_ia h_kb + h_ia (c1 g_kb + c3 h_kb) + c4 h_ka h_ib + δ_ik cg ∇N_a·∇N_b,
            # accumulated for the blocks k ≥ i only (the matrix is symmetric; mirrored at the scatter)
            for k in range(3):
                for b in range(nb):
                    t[k, b] = c1 * g[k, b] + c3 * h[k, b]
            for a in range(nb):
                for b in range(nb):
                    lap[a, b] = cg * (
                        dN[e, q, a, 0] * dN[e, q, b, 0]
                        + dN[e, q, a, 1] * dN[e, q, b, 1]
                        + dN[e, q, a, 2] * dN[e, q, b, 2]
                    )
            for i in range(3):
                for a in range(nb):
                    row = i * nb + a
                    gai = c1 * g[i, a]
                    hai = h[i, a]
                    for k in range(i, 3):
                        hak = c4 * h[k, a]
                        base = k * nb
                        for b in range(nb):
                            Ke[row, base + b] += gai * h[k, b] + hai * t[k, b] + hak * h[i, b]
                    base = i * nb
                    for b in range(nb):
                        Ke[row, base + b] += lap[a, b]
                    hj = wJ * h[i, a]
                    for b in range(npb):
                        Ke[row, nu + b] += hj * Np[e, q, b]
            for a in range(npb):
                na = wk * Np[e, q, a]
                for b in range(npb):
                    Ke[nu + a, nu + b] -= na * Np[e, q, b]
        # scatter (efree and positions are in the local order)
        for rl in range(nd):
            f = efree[e, rl]
            if f >= 0:
                r_out[f] += re[rl]
        if with_matrix:
            for rl in range(nu):
                if efree[e, rl] < 0:
                    continue
                ib = rl // nb
                for cl in range(nd):
                    pos = positions[e, rl, cl]
                    if pos >= 0:
                        # blocks below the diagonal (k < i) from their mirror image
                        data_out[pos] += Ke[cl, rl] if cl < ib * nb else Ke[rl, cl]
            for rl in range(nu, nd):  # K_pu = K_upᵀ (only the u-rows were accumulated)
                if efree[e, rl] < 0:
                    continue
                for cl in range(nu):
                    pos = positions[e, rl, cl]
                    if pos >= 0:
                        data_out[pos] += Ke[cl, rl]
                for cl in range(nu, nd):
                    pos = positions[e, rl, cl]
                    if pos >= 0:
                        data_out[pos] += Ke[rl, cl]
    return jmin
