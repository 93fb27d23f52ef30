"""picard's extended-infomax solver with its passes over the data fused and compiled.

picard (Ablin, Cardoso & Gramfort 2018, IEEE TSP 66:4040) fits extended infomax with a preconditioned
L-BFGS. With ``ortho=False, extended=True`` and the ``tanh`` density, each iteration reads the sources
``Y`` (components × samples) several times in NumPy: the score and its derivative, ``Y²``, two matrix
products for the gradient and the Hessian approximation, and for every trial of the line search the
product ``(I + αD)·Y`` and the loss. This module computes the same iterations (the same objective,
the same L-BFGS memory, sign updates, Hessian regularisation and backtracking) with two passes:

- a **trial pass** per line-search step: for each block of samples, the block's new sources (a BLAS
  product into a buffer that stays in cache) and, while they are there, the density's loss and the
  squares, summed per row, and ``e = exp(-2|y|)`` kept for the score;
- a **score pass** per iteration, on the trial that was kept: ``tanh y`` from ``e`` (one division),
  its derivative and ``y²``, per block, and the gradient's and the Hessian's products accumulated
  block by block.

The kernels' ``exp`` and ``log1p`` are :mod:`pipeline.preprocess.tanh_density`'s (IEEE operations
only, no fused multiply-add). Sums over samples go into a fixed number of lanes
(:data:`LANES`), so a compiler may run them four or eight values at a time and every CPU gives the same
bits; the matrix products are OpenBLAS's, pinned to one kernel (``pipeline/threads.py``). The bits
are not picard's (the sums run in another order), so the result is another, equally exact,
evaluation of the same optimum; ``docs/speed.md`` says how close it is, and where it is not.
"""

from __future__ import annotations

import warnings

import numba
import numpy as np

from pipeline.preprocess.tanh_density import _divide, _exp_nonpositive, _log1p_unit


#: Samples per block: a block of 32 components' sources (512 KB) and its products stay in the core's cache.
BLOCK = 2048
#: Independent partial sums per row for every sum over samples (a multiple of every vector width).
LANES = 8


@numba.njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")
def _lane_total(lanes: np.ndarray) -> float:
    """The sum of a row of :data:`LANES` partial sums, in a fixed pairwise order."""
    return (((lanes[0] + lanes[1]) + (lanes[2] + lanes[3]))
            + ((lanes[4] + lanes[5]) + (lanes[6] + lanes[7])))


@numba.njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")
def _add_to_lanes(values: np.ndarray, lanes: np.ndarray) -> None:
    """Add ``values[t]`` to lane ``t mod 8`` (``len(values)`` a multiple of :data:`LANES`).

    The lanes are held in eight scalars for the loop, so the compiler keeps them in registers and may run
    them four or eight at a time; every lane's additions keep their order either way."""
    s0, s1, s2, s3, s4, s5, s6, s7 = lanes[0], lanes[1], lanes[2], lanes[3], lanes[4], lanes[5], lanes[6], lanes[7]
    for start in range(0, values.shape[0], LANES):
        s0 += values[start]
        s1 += values[start + 1]
        s2 += values[start + 2]
        s3 += values[start + 3]
        s4 += values[start + 4]
        s5 += values[start + 5]
        s6 += values[start + 6]
        s7 += values[start + 7]
    lanes[0], lanes[1], lanes[2], lanes[3], lanes[4], lanes[5], lanes[6], lanes[7] = s0, s1, s2, s3, s4, s5, s6, s7


@numba.njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")
def trial_pass(transform: np.ndarray, sources: np.ndarray, trial: np.ndarray, e: np.ndarray, n_samples: int,
               sums: np.ndarray) -> None:
    """``trial = transform·sources`` block by block, with the trial's per-row sums of the density's loss
    ``|y| + log1p(e)`` (``sums[0]``) and of the squares (``sums[1]``), and its ``e = exp(-2|y|)``."""
    n_blocks, n_rows, block = sources.shape
    lanes = np.zeros((2, n_rows, LANES))
    loss = np.zeros(block)
    square = np.zeros(block)
    for k in range(n_blocks):
        y, ek = trial[k], e[k]
        np.dot(transform, sources[k], y)
        valid = min(block, n_samples - k * block)
        used = -(-valid // LANES) * LANES  # the lanes' length: the padding's zeros add nothing
        for i in range(n_rows):
            for t in range(valid):
                absolute = abs(y[i, t])
                ek[i, t] = _exp_nonpositive(-2.0 * absolute)
                loss[t] = absolute + _log1p_unit(ek[i, t])
                square[t] = y[i, t] * y[i, t]
            loss[valid:used] = 0.0
            square[valid:used] = 0.0
            _add_to_lanes(loss[:used], lanes[0, i])
            _add_to_lanes(square[:used], lanes[1, i])
    for which in range(2):
        for i in range(n_rows):
            sums[which, i] = _lane_total(lanes[which, i])


@numba.njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")
def score_pass(sources: np.ndarray, e: np.ndarray, n_samples: int, gradient: np.ndarray, hessian: np.ndarray,
               derivative_sums: np.ndarray) -> None:
    """From the sources and their ``e``: ``gradient = Σ tanh(y)·yᵀ``, ``hessian = Σ tanh'(y)·(y²)ᵀ`` and the
    per-row sums of ``tanh'(y) = 1 − tanh²(y)``, over the samples (no sign, no normalisation)."""
    n_blocks, n_rows, block = sources.shape
    score = np.zeros((n_rows, block))
    derivative = np.zeros((n_rows, block))
    square = np.zeros((n_rows, block))
    product = np.empty((n_rows, n_rows))
    lanes = np.zeros((n_rows, LANES))
    gradient[:] = 0.0
    hessian[:] = 0.0
    for k in range(n_blocks):
        y, ek = sources[k], e[k]
        valid = min(block, n_samples - k * block)
        for i in range(n_rows):
            for t in range(valid):
                tanh = np.copysign(_divide(1.0 - ek[i, t], 1.0 + ek[i, t]), y[i, t])
                score[i, t] = tanh
                derivative[i, t] = 1.0 - tanh * tanh
                square[i, t] = y[i, t] * y[i, t]
            score[i, valid:] = 0.0  # the last block's padding adds nothing to the products and the sums
            derivative[i, valid:] = 0.0
            square[i, valid:] = 0.0
            _add_to_lanes(derivative[i], lanes[i])
        np.dot(score, y.T, product)
        gradient += product
        np.dot(derivative, square.T, product)
        hessian += product
    for i in range(n_rows):
        derivative_sums[i] = _lane_total(lanes[i])


def _blocks(data: np.ndarray) -> np.ndarray:
    """``data`` (rows × samples) as contiguous blocks of :data:`BLOCK` samples, the last one padded with zeros."""
    n_rows, n_samples = data.shape
    n_blocks = -(-n_samples // BLOCK)
    blocks = np.zeros((n_blocks, n_rows, BLOCK))
    padded = np.zeros((n_rows, n_blocks * BLOCK))
    padded[:, :n_samples] = data
    blocks[:] = padded.reshape(n_rows, n_blocks, BLOCK).transpose(1, 0, 2)
    return blocks


def _regularized_hessian(h: np.ndarray, lambda_min: float) -> np.ndarray:
    """Shift the eigenvalues of every 2 × 2 block ``[[h_ij, 1], [1, h_ji]]`` below ``lambda_min`` up to it."""
    discriminant = np.sqrt((h - h.T) ** 2 + 4.0)
    eigenvalues = 0.5 * (h + h.T - discriminant)
    low = eigenvalues < lambda_min
    np.fill_diagonal(low, False)
    h[low] += lambda_min - eigenvalues[low]
    return h


def _lbfgs_direction(gradient: np.ndarray, h: np.ndarray, memory: list[tuple[np.ndarray, np.ndarray, float]]
                     ) -> np.ndarray:
    """The L-BFGS descent direction: the two-loop recursion around the 2 × 2-block Hessian approximation."""
    q = gradient.copy()
    coefficients = []
    for step, change, inverse in reversed(memory):
        coefficient = inverse * np.sum(step * q)
        coefficients.append(coefficient)
        q -= coefficient * change
    z = (h.T * q - q.T) / (h * h.T - 1.0)
    for (step, change, inverse), coefficient in zip(memory, reversed(coefficients)):
        z += (coefficient - inverse * np.sum(change * z)) * step
    return -z


class _Sources:
    """The current sources, a trial buffer, the trial's ``e`` and per-row sums, and the loss under given signs."""

    def __init__(self, data: np.ndarray) -> None:
        self.n_rows, self.n_samples = data.shape
        self.current = _blocks(data)
        self.trial = np.empty_like(self.current)
        self.e = np.empty_like(self.current)
        self.sums = np.empty((2, self.n_rows))  # the current sources' density loss and squares, per row
        self._trial_sums = np.empty_like(self.sums)
        # the start's loss and e: the identity's trial (into the trial buffer, a copy of the sources)
        trial_pass(np.eye(self.n_rows), self.current, self.trial, self.e, self.n_samples, self.sums)

    def loss(self, sums: np.ndarray, log_det: float, signs: np.ndarray) -> float:
        """picard's loss: ``−log|det W| + Σ_i s_i·mean(log cosh y_i) + mean(y_i²)/2`` (the constant dropped)."""
        loss = -log_det
        for i in range(self.n_rows):
            loss += signs[i] * (sums[0, i] / self.n_samples)
            loss += 0.5 * (sums[1, i] / self.n_samples)
        return loss

    def try_step(self, transform: np.ndarray, unmixing: np.ndarray, signs: np.ndarray) -> tuple[float, np.ndarray]:
        """The loss and the unmixing of the sources ``transform·Y`` (kept as the trial)."""
        trial_pass(transform, self.current, self.trial, self.e, self.n_samples, self._trial_sums)
        new_unmixing = transform @ unmixing
        return self.loss(self._trial_sums, np.linalg.slogdet(new_unmixing)[1], signs), new_unmixing

    def keep_trial(self) -> None:
        """Make the last trial the current sources (its ``e`` is already the one kept)."""
        self.current, self.trial = self.trial, self.current
        self.sums, self._trial_sums = self._trial_sums, self.sums

    def statistics(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Means over samples: ``tanh(y)·yᵀ``, ``tanh'(y)·(y²)ᵀ``, ``tanh'(y)`` per row and ``y²`` per row."""
        gradient = np.empty((self.n_rows, self.n_rows))
        hessian = np.empty_like(gradient)
        derivative_sums = np.empty(self.n_rows)
        score_pass(self.current, self.e, self.n_samples, gradient, hessian, derivative_sums)
        return (gradient / self.n_samples, hessian / self.n_samples, derivative_sums / self.n_samples,
                self.sums[1] / self.n_samples)


def core_fused_picard(data: np.ndarray, *, m: int = 7, max_iter: int = 500, tol: float = 1e-7,
                      lambda_min: float = 0.01, ls_tries: int = 10) -> tuple[np.ndarray, dict]:
    """Extended infomax (picard's ``ortho=False, extended=True``, ``tanh`` density) from the identity.

    Parameters
    ----------
    data : ndarray, shape (n_components, n_samples)
        Centred (and, as MNE passes it, whitened and rotated) data.
    m, max_iter, tol, lambda_min, ls_tries
        picard's L-BFGS memory, iteration limit, gradient tolerance, Hessian floor and line-search tries.

    Returns
    -------
    unmixing : ndarray, shape (n_components, n_components)
    infos : dict
        ``converged``, ``gradient_norm``, ``n_iterations`` (picard's count) and ``signs``.
    """
    n_rows = data.shape[0]
    sources = _Sources(data)
    covariance = data @ data.T / data.shape[1]
    C = covariance.copy()
    unmixing = np.eye(n_rows)
    signs = np.ones(n_rows)
    current_loss = sources.loss(sources.sums, 0.0, signs)
    memory: list[tuple[np.ndarray, np.ndarray, float]] = []
    old_signs = old_gradient = direction = None
    gradient_norm, converged = 1.0, False
    for n in range(max_iter):
        G, h, derivative_mean, square_mean = sources.statistics()
        signs = np.sign(derivative_mean * np.diag(C) - np.diag(G))
        sign_change = old_signs is not None and bool(np.any(signs != old_signs))
        old_signs = signs
        G = G * signs[:, None] + C
        h = _regularized_hessian(h * signs[:, None] + square_mean[None, :], lambda_min)
        G -= np.eye(n_rows)
        gradient_norm = float(np.max(np.abs(G)))
        if gradient_norm < tol:
            converged = True
            break
        if n > 0:
            change = G - old_gradient
            memory = [*memory, (direction, change, 1.0 / np.sum(direction * change))][-m:]
        old_gradient = G
        if sign_change:  # the loss changes with the signs, and so does what the memory learnt
            memory = []
            current_loss = sources.loss(sources.sums, np.linalg.slogdet(unmixing)[1], signs)
        direction = _lbfgs_direction(G, h, memory)
        accepted, unmixing_new, new_loss, direction = _line_search(sources, unmixing, direction, signs,
                                                                   current_loss, ls_tries)
        if not accepted:  # picard's fallback: the gradient, from a fresh memory; its last trial is kept regardless
            memory = []
            accepted, unmixing_new, new_loss, direction = _line_search(sources, unmixing, -G, signs, current_loss, 10)
            if not accepted:
                sources.keep_trial()
        unmixing, current_loss = unmixing_new, new_loss
        C = unmixing @ covariance @ unmixing.T
    return unmixing, {"converged": converged, "gradient_norm": gradient_norm, "n_iterations": n, "signs": signs}


def _line_search(sources: _Sources, unmixing: np.ndarray, direction: np.ndarray, signs: np.ndarray,
                 current_loss: float, tries: int) -> tuple[bool, np.ndarray, float, np.ndarray]:
    """Backtracking from step 1, halving: the first trial below the current loss becomes the sources (on
    failure the sources stay, and the last trial is the buffer's)."""
    identity = np.eye(unmixing.shape[0])
    alpha = 1.0
    for _ in range(tries):
        with np.errstate(over="ignore", invalid="ignore"):
            new_loss, new_unmixing = sources.try_step(identity + alpha * direction, unmixing, signs)
        if np.isfinite(new_loss) and new_loss < current_loss:
            sources.keep_trial()
            return True, new_unmixing, new_loss, alpha * direction
        alpha /= 2.0
    return False, new_unmixing, new_loss, alpha * direction  # picard's: the direction halved once more


def _symmetric_decorrelation(w: np.ndarray) -> np.ndarray:
    """``(w·wᵀ)^(-1/2)·w``: the rotation nearest to ``w``."""
    eigenvalues, eigenvectors = np.linalg.eigh(w @ w.T)
    return (eigenvectors * (1.0 / np.sqrt(eigenvalues))) @ eigenvectors.T @ w


def fused_picard(X: np.ndarray, *, whiten: bool, return_n_iter: bool, random_state: int | None, ortho: bool,
                 extended: bool, max_iter: int, tol: float = 1e-7, m: int = 7, lambda_min: float = 0.01,
                 ls_tries: int = 10) -> tuple[None, np.ndarray, None, int]:
    """``picard.picard`` as MNE's ICA calls it (``whiten=False, ortho=False, extended=True``), on this solver.

    The same start as picard's: the data centred, then rotated by the symmetric decorrelation of a
    ``RandomState(random_state)`` normal matrix. Returns ``(None, W, None, n_iter)`` as picard's
    ``(K, W, Y, n_iter)`` with ``return_n_iter=True`` (MNE keeps ``W`` and ``n_iter``).
    """
    if whiten or ortho or not extended or not return_n_iter:
        raise ValueError("the fused solver fits extended infomax (ortho=False, extended=True) on whitened data")
    centred = X - X.mean(axis=-1)[:, None]
    rng = np.random.RandomState(random_state)
    w_init = _symmetric_decorrelation(rng.normal(size=(X.shape[0], X.shape[0])))
    unmixing, infos = core_fused_picard(w_init @ centred, m=m, max_iter=max_iter, tol=tol, lambda_min=lambda_min,
                                        ls_tries=ls_tries)
    if not infos["converged"]:
        warnings.warn(f"Picard did not converge. Final gradient norm : {infos['gradient_norm']:.4g}. "
                      f"Requested tolerance : {tol:.4g}.")
    return None, unmixing @ w_init, None, infos["n_iterations"]
