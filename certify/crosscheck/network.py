"""The linear protocol under the failure schedules of a ``[network]`` (random, burst,
adversarial; Theorem N)."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

from certify.certificate import Status
from certify.crosscheck.common import INPUT_TOLERANCE, LYAPUNOV_TOLERANCE, dense_laplacian
from certify.results import Contradiction, RunResult
from certify.trusted.core import ids


def linear_crosscheck(s: Any, data: Any, x0: np.ndarray, passed: Any, contradictions: list[Contradiction]) -> dict[str, Any]:
    """The linear protocol from x0 and from x0's disagreement scaled onto ∂Ω."""
    from protocols.dmpc import simulate_linear_dmpc

    S2 = np.array([[float(v) for v in r] for r in s.S2])
    ops = data.graph
    xv = x0.reshape(-1)
    V0 = ops.lyapunov(x0.reshape(s.agents, s.n), S2)
    starts = {"x0": xv}
    if V0 > 0:
        starts["boundary_of_omega"] = xv * (float(s.beta_s) / np.sqrt(V0)) * (1 - 1e-9)
    linear: dict[str, Any] = {}
    for name, start in starts.items():
        lin = simulate_linear_dmpc(data, start, steps=s.steps)
        V = lin["lyapunov"]
        # V is evaluated in floats on states whose agreement part does not decay, so its
        # rounding error is about eps·‖L⊗S2‖·‖x‖², not a fraction of V: below that floor
        # a "rise" is noise, not a contradiction
        floor = 1e-12 * ops.norm_bound() * float(np.linalg.norm(S2, 2)) * float(start @ start)
        rises = [t for t in range(1, len(V)) if V[t] > V[t - 1] * (1 + LYAPUNOV_TOLERANCE) + floor + 1e-300]
        lin["V_increases"] = rises
        linear[name] = {k_: lin[k_] for k_ in ("steps", "lyapunov", "max_abs_u_per_step", "V_increases")}
        linear[name]["min_input_slack"] = float(min(lin["input_slack"]))
        if passed(ids.DMPC_MODE_DECREASE) and rises:
            contradictions.append(Contradiction(f"linear from {name}", rises[0], ids.DMPC_MODE_DECREASE, "V increased"))
        scale = float(np.abs(data.g).max())
        if (
            name == "boundary_of_omega"
            and passed(ids.DMPC_MODE_DECREASE)
            and passed(ids.DMPC_TERMINAL_ADMISSIBLE)
            and min(lin["input_slack"]) < -INPUT_TOLERANCE * scale
        ):
            t_bad = int(np.argmin(lin["input_slack"]))
            contradictions.append(
                Contradiction(
                    "linear from ∂Ω",
                    t_bad,
                    ids.DMPC_TERMINAL_ADMISSIBLE,
                    f"a linear input leaves U by {-min(lin['input_slack']):.3g} inside Ω",
                )
            )
    return linear


SWITCH_PROBABILITY = 0.2


"""The chance that a link is down (failures), or that a listed topology is met
(topologies), at a step of a random schedule."""


BURST_LENGTH = 8


"""The mean number of steps a member lasts in a schedule of bursts."""


SCHEDULES = ("random", "burst", "adversarial")


"""The failure schedules of the crosscheck: a member drawn afresh at each step
(memoryless), a member kept for a geometric number of steps of mean BURST_LENGTH (links
that stay down, then recover), and the member that maximises the next disagreement."""


class MemberSchedule:
    """A schedule of the family's members, drawn lazily: ``at(k)`` is the member's label at
    step k (``mode`` "random" or "burst")."""

    def __init__(self, fam: Any, g: Any, rng: np.random.Generator, mode: str) -> None:
        self.fam, self.g, self.rng, self.mode = fam, g, rng, mode
        self.labels: list[tuple[int, ...]] = []

    def at(self, k: int) -> tuple[int, ...]:
        while len(self.labels) <= k:
            keep = self.mode == "burst" and self.labels and self.rng.random() >= 1 / BURST_LENGTH
            self.labels.append(self.labels[-1] if keep else self.fam.draw(self.g, self.rng, SWITCH_PROBABILITY))
        return self.labels[k]

    def names(self) -> list[Any]:
        return [self.fam.name(self.g, lab) for lab in self.labels]


def network_crosscheck(result: RunResult, *, seed: int = 0) -> tuple[dict[str, Any], list[Contradiction]]:
    """The linear protocol x⁺ = Φ_σ(k)x under failure schedules drawn from the family
    (docs/theory.md §13; :data:`SCHEDULES`; adversarial while the family has at most 200
    members).  Recorded: the schedule, the members met, the largest one-step ratio
    V(x⁺)/V(x) of V(x) = xᵀ((I − 11ᵀ/M)⊗P)x and its member; a ratio ≥ 1 while
    gain.switching is PASS is a contradiction (Theorem N)."""
    s = result.scenario
    net = s.network
    assert net is not None
    fam = net.family
    byid = {c.id: c for c in result.certificates}
    gain = byid.get(ids.GAIN_RICCATI)
    if gain is None or gain.status is not Status.PASS:
        return {"skipped": "gain.riccati is not PASS: no P to measure the disagreement with"}, []
    M, n = s.agents, s.n
    A = np.array([[float(v) for v in r] for r in s.A])
    B = np.array([[float(v) for v in r] for r in s.B])
    K = np.array([[float(Fraction(v)) for v in r] for r in gain.witness["K"]])
    P = np.array([[float(Fraction(v)) for v in r] for r in gain.witness["P"]])
    proj = np.kron(np.eye(M) - np.ones((M, M)) / M, np.eye(n))

    def phi(label: tuple[int, ...]) -> Any:
        return np.kron(np.eye(M), A) + np.kron(dense_laplacian(fam.graph(s.graph, label)), B @ K)

    def V(x: np.ndarray) -> float:
        d = (proj @ x).reshape(M, n)
        return float(np.einsum("ia,ab,ib->", d, P, d))

    rng = np.random.default_rng(seed)
    family = list(fam.labels(s.graph)) if net.count(s.graph) <= 200 else None
    cache: dict[tuple[int, ...], Any] = {}
    out: dict[str, Any] = {}
    contradictions: list[Contradiction] = []
    x0 = proj @ np.array([float(v) for row in s.x0 for v in row])
    if not np.any(x0):
        x0 = proj @ rng.normal(size=M * n)
    for schedule in SCHEDULES:
        if schedule == "adversarial" and family is None:
            out[schedule] = {"skipped": f"{net.count(s.graph)} members: more than 200 to search at every step"}
            continue
        drawn = MemberSchedule(fam, s.graph, rng, schedule)
        x, sched, ratios = x0.copy(), [], []
        for k in range(s.steps):
            if schedule == "adversarial":
                assert family is not None
                label = max(family, key=lambda f: V(cache.setdefault(f, phi(f)) @ x))
            else:
                label = drawn.at(k)
            step = cache.setdefault(label, phi(label))
            v0 = V(x)
            if v0 <= 1e-300:
                break
            x = proj @ (step @ x)
            ratios.append(V(x) / v0)
            sched.append(label)
            x = x / np.sqrt(V(x)) if V(x) > 0 else x  # renormalised: the claim is the ratio
        worst = int(np.argmax(ratios)) if ratios else None
        out[schedule] = {
            "steps": len(ratios),
            "members_met": len(set(sched)),
            "max_ratio": float(max(ratios)) if ratios else None,
            "worst_member": fam.describe(s.graph, sched[worst]) if worst is not None else None,
            "schedule": [fam.name(s.graph, lab) for lab in sched],
            "ratios": [float(r) for r in ratios],
        }
        sw = byid.get(ids.GAIN_SWITCHING)
        if sw is not None and sw.status is Status.PASS and ratios and max(ratios) >= 1 + LYAPUNOV_TOLERANCE:
            assert worst is not None
            contradictions.append(
                Contradiction(
                    f"network, {schedule} switching",
                    worst,
                    ids.GAIN_SWITCHING,
                    f"V grew by a factor {max(ratios):.6g} on {fam.describe(s.graph, sched[worst])}",
                )
            )
    return out, contradictions
