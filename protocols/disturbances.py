"""Disturbance families of docs/theory.md §8, seeded and reproducible.

* ``random`` — uniform in W (boxes) or a random convex combination of W's vertices;
* ``vertex`` — a random vertex of W at every step (bang-bang);
* ``adversarial`` — at every step the vertex of W that most reduces the smallest slack of
  the next step's linear input constraints G(L⊗K)x⁺ ≤ g (a greedy worst case, decided
  exactly over the vertices of each agent's W_i).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["DisturbanceFamily", "make_family", "box_vertices"]

DisturbanceFamily = Callable[[int, np.ndarray], np.ndarray]
"""(step, state x) ↦ w."""


def box_vertices(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Corners of a box, one per row."""
    grids = np.meshgrid(*[[lo, hi] for lo, hi in zip(lower, upper, strict=True)], indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def make_family(
    name: str,
    *,
    agents: int,
    vertices: np.ndarray,
    seed: int,
    next_input_rows: Any = None,
    phi: Any = None,
) -> DisturbanceFamily:
    """A disturbance generator.

    Parameters
    ----------
    name : "random" | "vertex" | "adversarial"
    agents : number of agents M
    vertices : (k, n) array, the vertices of one agent's W_i
    seed : random seed (each family derives its own stream)
    next_input_rows, phi : for "adversarial": the rows G(L⊗K) and Φ, so that the
        disturbance can target the next step's input slack
    """
    rng = np.random.default_rng([seed, {"random": 1, "vertex": 2, "adversarial": 3}[name]])
    k, n = vertices.shape

    if name == "random":

        def random_w(step: int, x: np.ndarray) -> np.ndarray:
            lam = rng.dirichlet(np.ones(k), size=agents)
            return (lam @ vertices).ravel()

        return random_w
    if name == "vertex":

        def vertex_w(step: int, x: np.ndarray) -> np.ndarray:
            return vertices[rng.integers(0, k, size=agents)].ravel()

        return vertex_w
    if name == "adversarial":
        if next_input_rows is None or phi is None:
            raise ValueError("the adversarial family needs the input rows and Φ")
        R = next_input_rows

        def adversarial_w(step: int, x: np.ndarray) -> np.ndarray:
            # the input row closest to its bound after a nominal step is pushed further
            nominal = R @ (phi @ x)
            r = int(np.argmax(nominal))
            row = _dense_row(R, r)
            w = np.empty(agents * n)
            for a in range(agents):
                coef = row[a * n : (a + 1) * n]
                w[a * n : (a + 1) * n] = vertices[int(np.argmax(vertices @ coef))]
            return w

        return adversarial_w
    raise ValueError(f"unknown disturbance family {name!r}")


def _dense_row(R: Any, r: int) -> np.ndarray:
    """Row r of a dense or scipy sparse matrix, as a flat array."""
    if hasattr(R, "toarray"):
        return np.asarray(R[[r]].toarray()).ravel()
    return np.asarray(R[r]).ravel()
