"""True agent models for the simulations of Theorem H (docs/theory.md §15), seeded.

The schemes plan with the nominal (A, B); the plant runs each agent's own model. A fleet
is a function ``(k, X, U) ↦ Δ`` giving every agent's model error ΔA_i(k)x_i + ΔB_i(k)u_i
(M × n), which the simulators add to the nominal step:

* ``random_fleet`` — each agent its own (A + ΔA_i, B + ΔB_i), drawn once, uniform in the
  entrywise bounds (or the heterogeneous fleet's own models);
* ``switching_fleet`` — at every step every agent's error at the vertex that pushes hardest:
  ΔA_cj = σ_c·sign(x_j)·(A_abs)_cj and ΔB_cj = σ_c·sign(u_j)·(B_abs)_cj with σ_c the sign of
  the agent's state c (outward), so |Δ_c| = (A_abs|x|)_c + (B_abs|u|)_c, the largest.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["Fleet", "random_fleet", "switching_fleet", "model_fleet"]

Fleet = Callable[[int, np.ndarray, np.ndarray], np.ndarray]
"""(step k, states X (M × n), inputs U (M × m)) ↦ the model errors (M × n)."""


def random_fleet(A_abs: np.ndarray, B_abs: np.ndarray, agents: int, seed: int) -> Fleet:
    """Fixed per-agent errors, uniform in [−A_abs, A_abs] × [−B_abs, B_abs] entrywise."""
    rng = np.random.default_rng([seed, 7])
    dA = rng.uniform(-1.0, 1.0, size=(agents, *A_abs.shape)) * A_abs
    dB = rng.uniform(-1.0, 1.0, size=(agents, *B_abs.shape)) * B_abs

    def step(k: int, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        return np.einsum("iab,ib->ia", dA, X) + np.einsum("iab,ib->ia", dB, U)

    return step


def switching_fleet(A_abs: np.ndarray, B_abs: np.ndarray) -> Fleet:
    """The error at the pushing vertex at every step (see the module's docstring)."""

    def step(k: int, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        sigma = np.where(X >= 0, 1.0, -1.0)
        return sigma * (np.abs(X) @ A_abs.T + np.abs(U) @ B_abs.T)

    return step


def model_fleet(A: np.ndarray, B: np.ndarray, models: Sequence[tuple[np.ndarray, np.ndarray]]) -> Fleet:
    """A heterogeneous fleet's own models: Δ_i = (A_i − A)x_i + (B_i − B)u_i."""
    dA = np.array([Ai - A for Ai, _ in models])
    dB = np.array([Bi - B for _, Bi in models])

    def step(k: int, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        return np.einsum("iab,ib->ia", dA, X) + np.einsum("iab,ib->ia", dB, U)

    return step
