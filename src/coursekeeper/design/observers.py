"""Observers for the travel-time LQR: Lee's functional observer (eqs 20-24, after Luenberger and
Inoue), a full-order Luenberger observer, and the observer cost of eq 30.

Functional observer of order ``p`` for the linear function ``W X`` from the output ``y = C X``::

    z' = D z + E y + F delta,      omega = P0 z + V y                     (eq 20)
    T A - D T = E C,   F = T B,    P0 T + V C = W                         (eqs 20-21)

Then ``e = z - T X`` obeys ``e' = D e`` and ``omega = W X + P0 e``.  ``D`` is the companion
matrix of eq 22 built from the chosen poles (characteristic polynomial
``s^p + lambda_1 s^(p-1) + ... + lambda_p``).  With ``E = (1, 0, ..., 0)'`` this is exactly
the construction of eqs 23-24 (see :func:`inoue_coefficients`, an independent route).

The Sylvester equation ``T A - D T = E C`` has a unique solution iff ``D`` and ``A`` share no
eigenvalue; Lee's own pole choice -0.1 equals the eigenvalue ``-1/T1`` of FUJI's ``A`` and is
rejected with a :class:`~coursekeeper.errors.DesignError`, as are ill-conditioned designs and
orders for which ``W`` is not in the row space of ``[T; C]`` (Inoue's existence condition).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike

from ..errors import DesignError

#: condition number above which a Sylvester operator or ``[T; C]`` counts as ill-conditioned
COND_MAX = 1e8


def _check_poles(poles, what="observer") -> np.ndarray:
    try:
        p = np.asarray(poles, dtype=complex).ravel()
    except (TypeError, ValueError):
        raise DesignError(f"{what} poles {poles!r}: must be numbers") from None
    if p.size == 0:
        raise DesignError(f"{what} poles: need at least one")
    if not np.all(np.isfinite(p)):
        raise DesignError(f"{what} poles {p}: must be finite")
    if np.any(p.real >= 0):
        raise DesignError(f"{what} poles {_fmt(p)}: must all have negative real part "
                          "(a stable observer)")
    # complex poles in conjugate pairs
    if not np.allclose(np.sort_complex(p), np.sort_complex(p.conj()), rtol=1e-9, atol=1e-12):
        raise DesignError(f"{what} poles {_fmt(p)}: complex poles must come in conjugate pairs")
    return p


def _fmt(p) -> str:
    return "(" + ", ".join(f"{z.real:g}" if abs(z.imag) < 1e-12 else f"{z:g}" for z in p) + ")"


def companion(poles: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Companion matrix ``D`` of eq 22 and its coefficients ``(lambda_1, ..., lambda_p)``.

    ``D`` has ones on the sub-diagonal and ``(-lambda_p, ..., -lambda_1)`` in its last column,
    so that ``det(sI - D) = s^p + lambda_1 s^(p-1) + ... + lambda_p = prod(s - pole)``.

    Parameters
    ----------
    poles : sequence of complex, 1/s

    Returns
    -------
    D : (p, p) ndarray
    lambdas : (p,) ndarray
        ``(lambda_1, ..., lambda_p)``.

    Raises
    ------
    DesignError
        If a pole is unstable, not finite, or a complex pole lacks its conjugate.

    Examples
    --------
    >>> import numpy as np
    >>> D, lam = companion([-1.0, -2.0])             # (s + 1)(s + 2) = s^2 + 3 s + 2
    >>> lam.tolist(), np.sort(np.linalg.eigvals(D).real).tolist()
    ([3.0, 2.0], [-2.0, -1.0])
    """
    p = _check_poles(poles)
    lam = np.real_if_close(np.poly(p), tol=1e6)[1:].real
    n = len(p)
    D = np.zeros((n, n))
    D[np.arange(1, n), np.arange(n - 1)] = 1.0
    D[:, -1] = -lam[::-1]
    return D, lam


def sylvester_cond(A: np.ndarray, D: np.ndarray) -> float:
    """Condition number of the Sylvester operator ``T -> T A - D T`` (inf if singular).

    Returns
    -------
    float
        Ratio of the largest to the smallest singular value of ``A' (x) I - I (x) D``.

    Examples
    --------
    The operator is singular when ``D`` and ``A`` share an eigenvalue:

    >>> import numpy as np
    >>> sylvester_cond(np.diag([-1.0, -2.0]), np.diag([-1.0]))
    inf
    >>> sylvester_cond(np.diag([-1.0, -2.0]), np.diag([-3.0]))    # |(-1) - (-3)| / |(-2) - (-3)|
    2.0
    """
    n, p = A.shape[0], D.shape[0]
    M = np.kron(A.T, np.eye(p)) - np.kron(np.eye(n), D)
    s = np.linalg.svd(M, compute_uv=False)
    return np.inf if s[-1] == 0 else float(s[0] / s[-1])


def _shared_eigs(A, D, rtol=1e-9):
    ea, ed = np.linalg.eigvals(A), np.linalg.eigvals(D)
    # relative to the pair compared: a fast pole elsewhere must not make -0.5 "equal" to 0
    return [(d, a) for d in ed for a in ea if abs(d - a) <= rtol * max(1.0, abs(d), abs(a))]


@dataclass(frozen=True)
class FunctionalObserver:
    """A functional observer ``z' = D z + E y + F delta``, ``omega = P0 z + V y`` (eq 20).

    Attributes
    ----------
    D : (p, p)  E : (p, r)  F : (p, m)  T : (p, n)  P0 : (m, p)  V : (m, r)
    W : (m, n)
        The linear function of the state that ``omega`` estimates.
    poles : (p,) complex, 1/s
    lambdas : (p,)
        Coefficients of the characteristic polynomial of ``D`` (eq 22).
    sylvester_cond : float
        Condition number of the Sylvester operator (large: nearly singular).
    """

    D: np.ndarray
    E: np.ndarray
    F: np.ndarray
    T: np.ndarray
    P0: np.ndarray
    V: np.ndarray
    W: np.ndarray
    poles: np.ndarray
    lambdas: np.ndarray
    sylvester_cond: float

    @property
    def order(self) -> int:
        return self.D.shape[0]

    def cost_matrix(self, R: ArrayLike = 1.0) -> np.ndarray:
        """``Y`` with ``D' Y + Y D = -P0' R P0`` (eq 30), by ``solve_continuous_lyapunov``."""
        R = np.atleast_2d(np.asarray(R, float))
        Y = sla.solve_continuous_lyapunov(self.D.T, -self.P0.T @ R @ self.P0)
        return 0.5 * (Y + Y.T)

    def cost_increase(self, e0: ArrayLike, R: ArrayLike = 1.0) -> float:
        """Increase of ``J = 1/2 int (theta^2 + rho delta^2) dt`` due to the observer error.

        Returns ``1/2 e0' Y e0`` with ``e0 = z(0) - T X(0)``.  Eq 30 as printed,
        ``int (omega - delta_0)' R (omega - delta_0) dt = e0' Y e0``, omits the factor 1/2 that
        eq 14 puts on ``J``; this method is on the scale of eq 14 (so that ``J_obs = J_opt +
        cost_increase`` for the linear plant, exactly).

        Parameters
        ----------
        e0 : (p,)
            Initial observer error ``z(0) - T X(0)``.
        R : rudder weight ``rho`` (1/rad^2)
        """
        e0 = np.asarray(e0, float).ravel()
        return 0.5 * float(e0 @ self.cost_matrix(R) @ e0)

    def as_dict(self) -> dict:
        """JSON-ready dictionary (the ``design observer --json`` contract)."""
        return {"order": self.order, "D": self.D.tolist(), "E": self.E.tolist(),
                "F": self.F.tolist(), "T": self.T.tolist(), "P0": self.P0.tolist(),
                "V": self.V.tolist(), "W": self.W.tolist(),
                "poles": [[z.real, z.imag] for z in self.poles],
                "lambdas": self.lambdas.tolist(), "sylvester_cond": self.sylvester_cond}


def _observer_dynamics(poles: ArrayLike | None, D: ArrayLike | None, n: int
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(D, poles, lambdas)`` of :func:`functional_observer`: the companion matrix of
    ``poles`` (order ``1..n``), or the given ``D`` with the poles of ``eig(D)``."""
    if D is None:
        p_poles = _check_poles(poles)
        p = len(p_poles)
        if not 1 <= p <= n:
            raise DesignError(f"observer order {p} (number of poles): accepted 1..{n} for this "
                              f"{n}-state model")
        D, lam = companion(p_poles)
    else:
        D = np.atleast_2d(np.asarray(D, float))
        p = D.shape[0]
        p_poles = _check_poles(np.linalg.eigvals(D), "eig(D)")
        lam = np.real(np.poly(p_poles))[1:]
    return D, p_poles, lam


def _sylvester_checked(A: np.ndarray, D: np.ndarray, p_poles: np.ndarray,
                       cond_max: float) -> float:
    """The condition number of ``T A - D T = E C``; :class:`DesignError` if singular (a pole
    shared with ``A``) or above ``cond_max``."""
    shared = _shared_eigs(A, D)
    if shared:
        d, a = shared[0]
        raise DesignError(
            f"observer pole {d.real:g}{'' if abs(d.imag) < 1e-12 else f'{d.imag:+g}j'} coincides "
            f"with the eigenvalue {a.real:g} of A: the Sylvester equation T A - D T = E C is "
            "singular (no unique T); move that pole")
    kc = sylvester_cond(A, D)
    if not kc <= cond_max:
        raise DesignError(f"observer poles {_fmt(p_poles)}: the Sylvester equation "
                          f"T A - D T = E C is ill-conditioned (condition {kc:.3g} > "
                          f"{cond_max:g}); "
                          "move the poles away from the eigenvalues of A "
                          f"{_fmt(np.linalg.eigvals(A))}")
    return kc


def functional_observer(A: ArrayLike, B: ArrayLike, C: ArrayLike, W: ArrayLike,
                        poles: ArrayLike | None, E: ArrayLike | None = None,
                        cond_max: float = COND_MAX,
                        D: ArrayLike | None = None) -> FunctionalObserver:
    """Design the functional observer of eqs 20-24 for ``W X``.

    Parameters
    ----------
    A : (n, n), B : (n, m), C : (r, n)
        Plant ``X' = A X + B delta``, ``y = C X`` (Lee eq 16: y = heading).
    W : (m, n) or (n,)
        Gain of the law ``delta = -W X`` (eq 17).
    poles : sequence of p complex, 1/s
        Observer poles, ``1 <= p <= n``; ``D`` is their companion matrix (eq 22).
    E : (p, r), optional
        Default ``(1, 0, ..., 0)'`` in the first output column: the choice of eqs 23-24.
    cond_max : float
        Largest accepted condition number of the Sylvester operator and of ``[T; C]``.
    D : (p, p), optional
        Use this ``D`` instead of the companion matrix of ``poles`` (e.g. the matrix printed
        in a paper); ``poles`` is then ignored and taken from ``eig(D)``.

    Returns
    -------
    FunctionalObserver
        ``D, E, F, T, P0, V`` of eq 20 and the design's poles, ``lambdas`` and conditioning.

    Raises
    ------
    DesignError
        Order out of range; unstable or unpaired poles; a pole equal to an eigenvalue of ``A``
        (singular Sylvester equation); an ill-conditioned design; no solution of
        ``P0 T + V C = W`` for this order and these poles.

    Examples
    --------
    An order-2 observer of FUJI's travel-time law from the heading alone: the design
    equations of eqs 20-21 hold, and eqs 23-24 (:func:`inoue_coefficients`) give the same
    ``P0`` and ``V``:

    >>> import numpy as np
    >>> from coursekeeper.models import get_ship
    >>> from coursekeeper.design import design_model, lqr_for_ship
    >>> A, B, C = design_model(get_ship("fuji"))
    >>> W = lqr_for_ship(get_ship("fuji")).W
    >>> o = functional_observer(A, B, C, W, [-0.3, -0.4])
    >>> o.order, bool(np.allclose(o.T @ A - o.D @ o.T, o.E @ C))
    (2, True)
    >>> bool(np.allclose(o.P0 @ o.T + o.V @ C, W)), bool(np.allclose(o.F, o.T @ B))
    (True, True)
    >>> P0, V = inoue_coefficients(A, C, W, o.lambdas)
    >>> bool(np.allclose(P0, o.P0) and np.allclose(V, o.V))
    True
    """
    A, B, C = (np.atleast_2d(np.asarray(M, float)) for M in (A, B, C))
    W = np.atleast_2d(np.asarray(W, float))
    n, r = A.shape[0], C.shape[0]
    D, p_poles, lam = _observer_dynamics(poles, D, n)
    p = D.shape[0]
    if E is None:
        E = np.zeros((p, r))
        E[0, 0] = 1.0
    E = np.atleast_2d(np.asarray(E, float)).reshape(p, r)
    kc = _sylvester_checked(A, D, p_poles, cond_max)
    T = sla.solve_sylvester(-D, A, E @ C)          # -D T + T A = E C
    F = T @ B                                      # eq 21
    M = np.vstack([T, C])                          # [P0 V] M = W
    sol, *_ = np.linalg.lstsq(M.T, W.T, rcond=None)
    G = sol.T
    res = float(np.linalg.norm(G @ M - W)) / max(float(np.linalg.norm(W)), 1e-300)
    if res > 1e-8:
        raise DesignError(f"no order-{p} functional observer of W X with poles {_fmt(p_poles)}: "
                          f"W is not in the row space of [T; C] (residual {res:.2g}; Inoue's "
                          f"existence condition fails); use order {min(p + 1, n)} or other poles")
    km = np.linalg.cond(M) if M.shape[0] == M.shape[1] else 1.0
    if not km <= cond_max:
        raise DesignError(f"observer poles {_fmt(p_poles)}: [T; C] is ill-conditioned "
                          f"(condition {km:.3g}); the gains P0, V would be unreliable")
    P0, V = G[:, :p], G[:, p:]
    return FunctionalObserver(D, E, F, T, P0, V, W, p_poles, np.asarray(lam, float), kc)


def inoue_coefficients(A: ArrayLike, C: ArrayLike, W: ArrayLike, lambdas: ArrayLike
                       ) -> tuple[np.ndarray, np.ndarray]:
    """``P0`` and ``V`` from eqs 23-24 (single output, ``E = (1, 0, ..., 0)'``).

    Solves ``W F(A) = V_0 C + V_1 C A + ... + V_p C A^p`` with
    ``F(A) = A^p + lambda_1 A^(p-1) + ... + lambda_p I`` (eq 24) for the scalars ``V_i``, then
    ``V = V_p`` and ``P_k = V_(p-k) - lambda_k V_p - sum_(j<k) lambda_(k-j) P_j`` (eq 23).
    An independent route to :func:`functional_observer` (which uses the Sylvester equation).

    Returns
    -------
    P0 : (1, p) ndarray
    V : (1, 1) ndarray

    Raises
    ------
    DesignError
        If eq 24 has no exact solution (order too low for these poles).

    Examples
    --------
    See :func:`functional_observer`: the two routes give the same ``P0`` and ``V``.
    For a first-order observer ``(s + 1)`` of the rate of a double integrator, ``W = (0, 1)``:
    ``omega = P0 z + V y`` estimates ``r`` with ``V = 1``, ``P0 = -1``.

    >>> P0, V = inoue_coefficients([[0.0, 1.0], [0.0, 0.0]], [[1.0, 0.0]], [0.0, 1.0], [1.0])
    >>> P0.tolist(), V.tolist()
    ([[-1.0]], [[1.0]])
    """
    A = np.asarray(A, float)
    C = np.atleast_2d(np.asarray(C, float))
    W = np.asarray(W, float).ravel()
    lam = np.asarray(lambdas, float).ravel()
    p = len(lam)
    FA = np.linalg.matrix_power(A, p) + sum(lam[k] * np.linalg.matrix_power(A, p - 1 - k)
                                             for k in range(p))
    rows = np.vstack([C[0] @ np.linalg.matrix_power(A, i) for i in range(p + 1)])
    rhs = W @ FA
    v, *_ = np.linalg.lstsq(rows.T, rhs, rcond=None)
    if np.linalg.norm(v @ rows - rhs) > 1e-8 * max(float(np.linalg.norm(rhs)), 1e-300):
        raise DesignError(f"eq 24 has no solution for order {p}: W F(A) is not a combination "
                          "of C, C A, ..., C A^p")
    Vp = v[p]
    P: list = []
    for k in range(1, p + 1):
        P.append(v[p - k] - lam[k - 1] * Vp - sum(lam[k - 1 - j] * P[j - 1] for j in range(1, k)))
    return np.array([P]), np.array([[Vp]])


# ---- full-order Luenberger observer ----------------------------------------------------------

@dataclass(frozen=True)
class LuenbergerObserver:
    """Full-order observer ``x_hat' = A x_hat + B delta + L (y - C x_hat)``.

    Attributes
    ----------
    L : (n, r)
        Observer gain; ``eig(A - L C)`` are the chosen poles.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    L: np.ndarray
    poles: np.ndarray


def luenberger(A: ArrayLike, B: ArrayLike, C: ArrayLike, poles: ArrayLike
               ) -> LuenbergerObserver:
    """Full-order Luenberger observer with ``eig(A - L C) = poles`` (scipy ``place_poles``).

    Parameters
    ----------
    poles : sequence of n complex, 1/s

    Returns
    -------
    LuenbergerObserver
        The model and the gain ``L``, with ``eig(A - L C) = poles``.

    Raises
    ------
    DesignError
        If the poles are not ``n`` stable ones or ``(A, C)`` is not observable.

    Examples
    --------
    >>> import numpy as np
    >>> from coursekeeper.models import get_ship
    >>> from coursekeeper.design import design_model
    >>> A, B, C = design_model(get_ship("fuji"))
    >>> ob = luenberger(A, B, C, [-0.5, -0.6, -0.7])
    >>> np.sort(np.linalg.eigvals(A - ob.L @ C).real).round(9).tolist()
    [-0.7, -0.6, -0.5]
    """
    A, B, C = (np.atleast_2d(np.asarray(M, float)) for M in (A, B, C))
    p = _check_poles(poles)
    n = A.shape[0]
    if len(p) != n:
        raise DesignError(f"full-order observer needs {n} poles, got {len(p)}")
    O = np.vstack([C @ np.linalg.matrix_power(A, i) for i in range(n)])
    if np.linalg.matrix_rank(O) < n:
        raise DesignError("full-order observer: (A, C) is not observable")
    if C.shape[0] == 1 and len(set(np.round(p, 12))) < n:
        # single output: place_poles cannot repeat poles; use Ackermann's formula
        phi = np.real(np.poly(p))
        PA = sum(c * np.linalg.matrix_power(A, n - k) for k, c in enumerate(phi))
        L = PA @ np.linalg.solve(O, np.eye(n)[:, -1:])
    else:
        try:
            from scipy.signal import place_poles  # ~1 s to import: on first use

            L = place_poles(A.T, C.T, p).gain_matrix.T
        except ValueError as e:
            raise DesignError(f"full-order observer poles {_fmt(p)}: {e}") from None
    return LuenbergerObserver(A, B, C, L, p)
