r"""The competent numpy/scipy peer: jaxbeam's reduced closed loop, written the way a scipy user would.

:mod:`benchmarks.baseline_numpy` is the naive loop (the full 2N-state ``scipy.linalg.eig`` per design). This
module solves the **same reduced model** as jaxbeam's forward path (:mod:`jaxbeam.control.reduced`: m
retained undamped modes + p static-correction orders, 2m + 4p states), per design, with the tools a
performance-aware scipy user reaches for — on the independent assembly of :mod:`benchmarks.baseline_numpy`
(M, K, F, C11, C22, vectorised over a chunk of designs at a time, as a numpy user would write it for
many designs; nothing of jaxbeam's numerics is imported), then per design (scipy's LAPACK wrappers take
one matrix at a time):

1. the m + 1 lowest modes of K φ = ω² M φ (the (m+1)-th only for the truncation frequency ω_{m+1}) by
   ``scipy.linalg.eigh(K, M, subset_by_index=[0, m], driver=EIGH_DRIVER)``, Φ_m M-orthonormal;
2. the static-correction vectors R_1 = K⁻¹F, R_{k+1} = K⁻¹ M R_k (``scipy.linalg.cho_factor`` of K once,
   ``cho_solve`` per order), each with its Φ_m components removed, R_k ← R_k − Φ_m Φ_mᵀ M R_k, and its
   columns scaled to unit length. Since K⁻¹ = Φ Ω⁻² Φᵀ, R_k spans Φ_r Ω_r^{-2k} Φ_rᵀ F — the vectors of reduced.py's
   derivation, here in physical coordinates;
3. Rayleigh–Ritz on R: ``scipy.linalg.eigh(RᵀKR, RᵀMR)`` → 2p pseudo-modes Ψ = R Y with frequencies √ν;
4. the balanced modal state matrix of Ω̃ = (ω_1 … ω_m, √ν), B̃ = (Φ_mᵀF; ΨᵀF) (2m + 4p states),
   A = [[0, Ω̃], [−Ω̃ − P Ω̃⁻¹, −D]], P = B̃ diag(K_p C) B̃ᵀ, D = B̃ diag(K_v C) B̃ᵀ, and its eigenvalues by
   ``numpy.linalg.eigvals`` (measured 20–30 % faster than ``scipy.linalg.eigvals`` at 20 states: less
   wrapper);
5. the modes selected as jaxbeam does: oscillatory eigenvalues (Im λ > 0) below ω_{m+1} by ascending |λ|,
   ξ = −Re λ/|λ| (eq 4.45).

Every scipy call passes ``check_finite=False`` (the user knows the inputs are finite; it saves a scan of
each array). :func:`damping_parallel` runs it on several processes with :mod:`multiprocessing` (spawn,
one BLAS thread per process). :func:`fd_value_and_grad` is the peer's gradient: central differences.

Design families (rows of X): the benchmark's six variables (:func:`six_variable`) and the ten-variable
tailoring family (:func:`ten_variable`), both as :mod:`benchmarks` defines them for jaxbeam.
"""

from __future__ import annotations

import os
import time

import numpy as np
import scipy.linalg

from benchmarks.baseline_numpy import assemble, diamond

#: ``scipy.linalg.eigh`` driver for the subset eigenproblem (generalized problem: ``"gvx"`` is the only one
#: that takes a subset). The alternative a user might write — Cholesky of M, the standard form
#: L⁻¹KL⁻ᵀ and ``driver="evr"`` or ``"evx"`` — was measured at most equally fast for N = 40 (see
#: :func:`undamped_modes`'s ``standard`` flag), so the direct call is kept.
EIGH_DRIVER = "gvx"
#: smooth-minimum temperature of the objective (as :data:`benchmarks.SMOOTH_MIN_TEMPERATURE`)
SMOOTH_MIN_TEMPERATURE = 0.01


# --- design families (the same as benchmarks/__init__.py's, written out again) ---------------------------


def six_variable(X):
    """(points (n, 4, 2), θ (n, 1), h (n, 1), L (n,), K_v (n,)) of rows x = (θ [deg], K_v [s], width, depth,
    span L, host thickness h [m]): one [θ]6 laminate for all walls."""
    X = np.asarray(X, dtype=float)
    return diamond(X[:, 2], X[:, 3]), X[:, 0:1], X[:, 5:6], X[:, 4], X[:, 1]


def ten_variable(X, width: float = 0.254, depth: float = 0.254):
    """(points, θ (n, 4), h (n, 4), L, K_v) of rows x = (θ_1 … θ_4 [deg], h_1 … h_4 [m], K_v [s], span L [m])
    on a width × depth diamond: one [θ_i]6 host lay-up per wall (wall i from corner i to i + 1)."""
    X = np.asarray(X, dtype=float)
    pts = np.broadcast_to(diamond(width, depth), (len(X), 4, 2))
    return pts, X[:, 0:4], X[:, 4:8], X[:, 9], X[:, 8]


FAMILIES = {"six": six_variable, "ten": ten_variable}


# --- the reduced closed loop ---------------------------------------------------------------------------


def undamped_modes(K, M, n: int, *, standard: bool = False, driver: str | None = None):
    """The n lowest ω² and M-orthonormal Φ (N, n) of K φ = ω² M φ.

    ``standard``: solve the standard form L⁻¹KL⁻ᵀ y = ω² y (M = LLᵀ) with ``driver`` (``"evr"``, ``"evx"``)
    instead of the generalized ``driver`` (default :data:`EIGH_DRIVER`)."""
    if not standard:
        return scipy.linalg.eigh(K, M, subset_by_index=[0, n - 1], driver=driver or EIGH_DRIVER,
                                 check_finite=False)
    L = scipy.linalg.cholesky(M, lower=True, check_finite=False)
    Li = scipy.linalg.solve_triangular(L, np.eye(len(M)), lower=True, check_finite=False)
    lam, Y = scipy.linalg.eigh(Li @ K @ Li.T, subset_by_index=[0, n - 1], driver=driver or "evr",
                               check_finite=False)
    return lam, Li.T @ Y


def reduced_modes(M, K, F, n_modes: int, n_static: int, **eig_kw):
    """Ω̃ (m + 2p,) rad/s, B̃ (m + 2p, 2) and the truncation frequency ω_{m+1} of the reduced modal system."""
    lam, Phi = undamped_modes(K, M, n_modes + 1, **eig_kw)
    Pm = Phi[:, :n_modes]
    MPm = M @ Pm
    cf = scipy.linalg.cho_factor(K, check_finite=False)
    R, cols = F, []
    for k in range(n_static):
        R = scipy.linalg.cho_solve(cf, R if k == 0 else M @ R, check_finite=False)
        R = R - Pm @ (MPm.T @ R)  # remove the retained modes' components
        R = R / np.linalg.norm(R, axis=0)  # unit columns (the orders shrink like ω_{m+1}^{-2k})
        cols.append(R)
    R = np.hstack(cols)
    nu, Y = scipy.linalg.eigh(R.T @ K @ R, R.T @ (M @ R), check_finite=False)
    Om = np.sqrt(np.concatenate([lam[:n_modes], nu]))
    return Om, np.vstack([Pm.T @ F, (R @ Y).T @ F]), np.sqrt(lam[n_modes])


def state_matrix(Om, Bt, c, kv, kp=0.0):
    """The balanced closed-loop state matrix [[0, Ω̃], [−Ω̃ − P Ω̃⁻¹, −D]] (2n × 2n)."""
    n = len(Om)
    P = (Bt * (kp * c)) @ Bt.T
    D = (Bt * (kv * c)) @ Bt.T
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.diag(Om)
    A[n:, :n] = -np.diag(Om) - P / Om
    A[n:, n:] = -D
    return A


def select_damping(ev, cut, n_keep: int):
    """ξ of the n_keep lowest oscillatory eigenvalues below the truncation frequency, by ascending |λ|.

    (jaxbeam's order puts real eigenvalues, then eigenvalues at or above ω_{m+1}, after these; on these
    families the first n_keep are always oscillatory and below it, which the runner checks by agreement.)"""
    osc = ev[(ev.imag > 0) & (np.abs(ev) < cut)]
    osc = osc[np.argsort(np.abs(osc))][:n_keep]
    return -osc.real / np.abs(osc)


def damping(X, *, family=six_variable, n_terms: int, n_modes: int, n_static: int, n_keep: int = 3,
            kp: float = 0.0, chunk: int = 256, **eig_kw) -> np.ndarray:
    """The peer: damping factors (n_designs, n_keep) of the rows of X (``family`` maps rows to walls).

    Assembly is vectorised over ``chunk`` designs at a time (:func:`benchmarks.baseline_numpy.assemble`); the
    eigenproblems run one design at a time (scipy's LAPACK wrappers take one matrix)."""
    out = np.empty((len(X), n_keep))
    for s in range(0, len(X), chunk):
        pts, th, h, L, kv = family(X[s : s + chunk])
        M, K, F, c = assemble(pts, th, h, L, n_terms=n_terms)
        for i in range(len(L)):
            Om, Bt, cut = reduced_modes(M[i], K[i], F, n_modes, n_static, **eig_kw)
            ev = np.linalg.eigvals(state_matrix(Om, Bt, c[i], kv[i], kp))
            out[s + i] = select_damping(ev, cut, n_keep)
    return out


# --- the objective and its finite-difference gradient --------------------------------------------------


def smooth_min(v, tau: float = SMOOTH_MIN_TEMPERATURE, axis: int = -1):
    """−τ log Σ exp(−v/τ) along ``axis`` (as :func:`benchmarks.smooth_min`), overflow-safe."""
    v = np.asarray(v, dtype=float)
    lo = v.min(axis=axis, keepdims=True)
    return np.squeeze(lo, axis) - tau * np.log(np.sum(np.exp(-(v - lo) / tau), axis=axis))


def objective(X, **kw) -> np.ndarray:
    """Smooth minimum of the first two damping factors of each row (as :func:`benchmarks.objective_one`)."""
    return smooth_min(damping(X, n_keep=2, **kw))


def fd_steps(X, bounds, rel: float = 1e-5) -> np.ndarray:
    """Central-difference steps (n, d): rel·max(|x_i|, 0.1·(hi_i − lo_i)) (``bounds``: (lo, hi) per column)."""
    span = np.array([hi - lo for lo, hi in bounds])
    return rel * np.maximum(np.abs(np.asarray(X, dtype=float)), 0.1 * span)


def fd_value_and_grad(X, steps, **kw) -> tuple[np.ndarray, np.ndarray]:
    """Objective (n,) and its central-difference gradient (n, d) for every row of X: the peer evaluated at
    the 2d + 1 designs x, x ± h_i e_i of each row (assembled together, :func:`damping`)."""
    X = np.asarray(X, dtype=float)
    n, d = X.shape
    E = np.eye(d)[None] * steps[:, None, :]  # (n, d, d): row i of E[j] is h_ji e_i
    Xs = np.concatenate([X[:, None], X[:, None] + E, X[:, None] - E], axis=1)  # (n, 2d + 1, d)
    f = objective(Xs.reshape(-1, d), **kw).reshape(n, 2 * d + 1)
    return f[:, 0], (f[:, 1 : d + 1] - f[:, d + 1 :]) / (2 * steps)


# --- several processes -----------------------------------------------------------------------------------


def _run_part(job):
    fn, X, kw = job
    return os.getpid(), fn(X, **kw)


def _pid_after(delay: float) -> int:
    time.sleep(delay)  # hold this worker so that the next task goes to another one
    return os.getpid()


class PeerPool:
    """``n`` spawned :mod:`multiprocessing` workers with one BLAS thread each, for the peer's loops.

    Start-up (interpreters, imports) is paid once, in the constructor, which returns when every worker
    has answered. (Unpickling the peer's functions imports the ``benchmarks`` package, hence jaxbeam, in
    each worker; the workers run numpy/scipy only.)
    """

    def __init__(self, n: int = 2):
        import multiprocessing as mp

        saved = {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
        os.environ.update({k: "1" for k in saved})  # inherited by the children at spawn
        try:
            self.n = n
            self.pool = mp.get_context("spawn").Pool(n)
            self.pids = sorted(set(self.pool.map(_pid_after, [0.2] * n, chunksize=1)))
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v

    def map(self, fn, X, **kw):
        """``fn(X_j, **kw)`` on the n contiguous parts X_j of the rows of X, one per worker, all at once.
        Returns (the n results in order, wall time s, the number of distinct worker processes used)."""
        jobs = [(fn, X[i], kw) for i in np.array_split(np.arange(len(X)), self.n)]
        t = time.perf_counter()
        out = self.pool.map(_run_part, jobs, chunksize=1)
        wall = time.perf_counter() - t
        return [o[1] for o in out], wall, len({o[0] for o in out})

    def close(self):
        self.pool.close()
        self.pool.join()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def damping_parallel(pool: PeerPool, X, **kw) -> tuple[np.ndarray, float, int]:
    """:func:`damping` split over the pool's processes: (damping, wall s, processes used)."""
    parts, wall, used = pool.map(damping, X, **kw)
    return np.concatenate(parts), wall, used
