"""A plain-Python, per-step transcription of dist-UCRL / mod-UCRL2 / periodic in lock-step.

It shares nothing with the compiled engine but the counter-based draws
(:func:`actorrl.kernels.rng.uniforms`): the confidence bounds and EVI are written here
again, literally after Algorithms 2 and 3 (with Jaksch et al.'s inner loop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from actorrl.kernels.rng import NEXT_STATE, REWARD, uniforms


def textbook_evi(p_hat, d, r_tilde, eps, max_iter=100_000):
    n_states, n_actions = r_tilde.shape
    u = np.zeros(n_states)
    policy = np.zeros(n_states, dtype=int)
    for it in range(1, max_iter + 1):
        order = sorted(range(n_states), key=lambda s: (-u[s], s))
        new_u = np.empty(n_states)
        for s in range(n_states):
            best_q, best_a = -math.inf, 0
            for a in range(n_actions):
                p = [float(x) for x in p_hat[s, a]]
                p[order[0]] = min(1.0, p_hat[s, a, order[0]] + d[s, a] / 2)
                lo = n_states - 1
                while sum(p) > 1.0 and lo > 0:
                    j = order[lo]
                    p[j] = max(0.0, 1.0 - (sum(p) - p[j]))
                    lo -= 1
                q = r_tilde[s, a] + sum(p[j] * u[j] for j in range(n_states))
                if a == 0 or q > best_q + 1e-12 * (1.0 + abs(best_q)):  # ties: lowest index
                    best_q, best_a = q, a
            new_u[s] = best_q
            policy[s] = best_a
        diff = new_u - u
        u = new_u - new_u.min()
        if diff.max() - diff.min() < eps:
            return policy, it
    return policy, -max_iter


def textbook_synchronize(counts, reward_sums, agents, total):
    n_states, n_actions, _ = counts.shape
    t = max(1.0, total / agents)
    visits = np.maximum(1, counts.sum(axis=2))
    p_hat = counts / visits[:, :, None]
    r_tilde = reward_sums / visits + np.sqrt(
        7 * math.log(2 * agents * n_states * n_actions * t) / (2 * visits)
    )
    d = np.sqrt(14 * n_states * math.log(2 * agents * n_actions * t) / visits)
    return textbook_evi(p_hat, d, r_tilde, 1 / math.sqrt(agents * t))[0]


def _sample(probabilities, u):
    cumulative = 0.0
    last = max(j for j, p in enumerate(probabilities) if p > 0)
    for j, p in enumerate(probabilities):
        cumulative += p
        if j == last or (p > 0 and u < cumulative):
            return j
    raise AssertionError("unreachable")


@dataclass
class OracleRun:
    sync_times: list[int] = field(default_factory=list)
    policies: list[list[int]] = field(default_factory=list)
    triggers: list[int] = field(default_factory=list)
    realized: list[list[float]] = field(default_factory=list)  # per step t, per agent


def run(mdp, algorithm, agents, horizon, seed, period=0) -> OracleRun:
    """Per-step lock-step simulation with the semantics of docs/concepts.md."""
    n_states, n_actions = mdp.n_states, mdp.n_actions
    counts = np.zeros((n_states, n_actions, n_states), dtype=np.int64)
    reward_sums = np.zeros((n_states, n_actions))
    epoch_start = np.zeros((n_states, n_actions), dtype=np.int64)
    agent_epoch = np.zeros((agents, n_states, n_actions), dtype=np.int64)
    epoch = np.zeros((n_states, n_actions), dtype=np.int64)
    states = [_sample(mdp.initial, uniforms(seed, i, 0, NEXT_STATE)) for i in range(agents)]
    out = OracleRun(triggers=[0] * agents)
    totals = [0.0] * agents

    def sync(t, total):
        nonlocal policy
        policy = textbook_synchronize(counts, reward_sums, agents, total)
        out.sync_times.append(t)
        out.policies.append(list(policy))

    policy = None
    sync(0, 0)
    total = 0
    for t in range(1, horizon + 1):
        requested = False
        for i in range(agents):
            s = states[i]
            a = int(policy[s])
            s2 = _sample(mdp.transitions[s, a], uniforms(seed, i, t, NEXT_STATE))
            r = float(mdp.rewards[s, a])
            if not mdp.deterministic_rewards:
                r = 1.0 if uniforms(seed, i, t, REWARD) < r else 0.0
            counts[s, a, s2] += 1
            reward_sums[s, a] += r
            totals[i] += r
            states[i] = s2
            total += 1
            if algorithm == "mod-ucrl2":
                epoch[s, a] += 1
                if epoch[s, a] >= max(1, epoch_start[s, a]) and total < agents * horizon:
                    out.triggers[i] += 1
                    sync(t, total)
                    epoch_start = counts.sum(axis=2)
                    epoch[:] = 0
            elif algorithm in ("dist-ucrl", "ucrl2"):
                agent_epoch[i, s, a] += 1
                if t < horizon and agent_epoch[i, s, a] >= max(1, epoch_start[s, a]) / agents:
                    out.triggers[i] += 1
                    requested = True
        out.realized.append(list(totals))
        if requested or (algorithm == "periodic" and t < horizon and t % period == 0):
            sync(t, total)
            epoch_start = counts.sum(axis=2)
            agent_epoch[:] = 0
    return out
