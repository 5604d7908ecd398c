"""What two runs that the semantics say are equal must share."""

from __future__ import annotations

import numpy as np


def assert_same_trajectory(ref, act) -> None:
    """The same syncs, policies, requests, steps and messages, and the same regret up to
    float residues (the expected-reward totals are sums less the steps undone)."""
    np.testing.assert_array_equal(act.sync_times, ref.sync_times)
    np.testing.assert_array_equal(act.sync_samples, ref.sync_samples)
    np.testing.assert_array_equal(act.policies, ref.policies)
    np.testing.assert_array_equal(act.triggers, ref.triggers)
    np.testing.assert_array_equal(act.steps, ref.steps)
    np.testing.assert_array_equal(act.checkpoints, ref.checkpoints)
    np.testing.assert_allclose(act.regret, ref.regret, rtol=0, atol=1e-9)
    np.testing.assert_allclose(act.pseudo_regret, ref.pseudo_regret, rtol=0, atol=1e-9)
    assert act.messages == ref.messages
