"""TabularMDP / from_arrays: storage, immutability and every validation error."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from actorrl.envs import TabularMDP, from_arrays


def valid_arrays(s: int = 3, a: int = 2, seed: int = 0):
    rng = np.random.default_rng(seed)
    p = rng.random((s, a, s))
    p /= p.sum(axis=2, keepdims=True)
    return p, rng.random((s, a))


def test_defaults_and_properties():
    p, r = valid_arrays()
    mdp = from_arrays(p, r)
    assert mdp.n_states == 3 and mdp.n_actions == 2
    np.testing.assert_array_equal(mdp.transitions, p)
    np.testing.assert_array_equal(mdp.rewards, r)
    np.testing.assert_array_equal(mdp.initial, np.full(3, 1 / 3))
    assert mdp.deterministic_rewards is False
    assert mdp.name == "custom"
    assert mdp.state_names == ("s0", "s1", "s2")
    assert mdp.action_names == ("a0", "a1")
    assert repr(mdp) == "TabularMDP(name='custom', n_states=3, n_actions=2)"


def test_positional_constructor_matches_from_arrays():
    p, r = valid_arrays()
    q = np.array([0.5, 0.5, 0.0])
    a = TabularMDP(p, r, q, True, "x", ("u", "v", "w"), ("l", "r"))
    b = from_arrays(
        p,
        r,
        q,
        deterministic_rewards=True,
        name="x",
        state_names=["u", "v", "w"],
        action_names=["l", "r"],
    )
    assert a == b and hash(a) == hash(b)
    assert a.deterministic_rewards is True
    assert a.state_names == ("u", "v", "w")


def test_arrays_are_float64_c_contiguous_read_only_copies():
    p, r = valid_arrays()
    p_f = np.asfortranarray(p.astype(np.float32).astype(np.float64))
    p_f /= p_f.sum(axis=2, keepdims=True)
    q = np.array([1, 0, 0])  # integers are fine
    mdp = from_arrays(p_f, r[:, ::1], q)
    for array in (mdp.transitions, mdp.rewards, mdp.initial):
        assert array.dtype == np.float64
        assert array.flags.c_contiguous
        assert not array.flags.writeable
    assert not np.shares_memory(mdp.transitions, p_f)
    assert not np.shares_memory(mdp.rewards, r)
    with pytest.raises(ValueError, match="read-only"):
        mdp.transitions[0, 0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        mdp.name = "other"  # type: ignore[misc]


def test_inputs_are_never_mutated():
    p, r = valid_arrays()
    p[0, 0] = [0.5 + 4e-10, 0.25, 0.25]  # within tolerance: accepted as is
    q = np.array([0.2, 0.3, 0.5])
    copies = (p.copy(), r.copy(), q.copy())
    mdp = from_arrays(p, r, q)
    for original, copy in zip((p, r, q), copies, strict=True):
        np.testing.assert_array_equal(original, copy)
        assert original.flags.writeable
    assert mdp.transitions[0, 0, 0] == p[0, 0, 0]  # stored exactly, not renormalised
    # Invalid inputs are not touched either.
    bad = p.copy()
    bad[1, 1, 1] += 0.1
    before = bad.copy()
    with pytest.raises(ValueError):
        from_arrays(bad, r)
    np.testing.assert_array_equal(bad, before)


def test_nested_lists():
    mdp = from_arrays([[[1.0, 0.0]], [[0.5, 0.5]]], [[0.0], [1.0]], [1, 0])
    assert mdp.transitions.shape == (2, 1, 2)
    assert mdp.initial.tolist() == [1.0, 0.0]


@pytest.mark.parametrize(
    ("transitions", "match"),
    [
        (np.ones((2, 2)) / 2, r"3-D array of shape \(S, A, S\).*got 2-D shape \(2, 2\)"),
        (np.ones((1, 1, 1, 1)), "3-D array"),
        (np.zeros((0, 1, 0)), "at least one state and one action"),
        (np.zeros((2, 0, 2)), "at least one state and one action"),
        (np.full((2, 1, 3), 1 / 3), r"first and last axes .* got 2 and 3"),
        ([[[1.0, 0.0]], [[0.5]]], "could not be converted to a float array"),
        ([[["a", "b"]], [["c", "d"]]], "could not be converted to a float array"),
        (np.array([[[1 + 1j, 0]], [[0, 1]]]), "could not be converted"),
    ],
)
def test_transition_shape_errors(transitions, match):
    with pytest.raises(ValueError, match=match):
        from_arrays(transitions, np.zeros((2, 1)))


def test_transition_value_errors():
    p, r = valid_arrays()
    bad = p.copy()
    bad[1, 0, 2] = np.nan
    with pytest.raises(ValueError, match=r"transitions\[1, 0, 2\] is nan.*finite"):
        from_arrays(bad, r)
    bad = p.copy()
    bad[2, 1, 0] = np.inf
    with pytest.raises(ValueError, match=r"transitions\[2, 1, 0\] is inf"):
        from_arrays(bad, r)
    bad = p.copy()
    bad[0, 1] = [1.1, -0.1, 0.0]
    with pytest.raises(ValueError, match=r"transitions\[0, 1, 1\] = -0.1 is negative.*>= 0"):
        from_arrays(bad, r)
    bad = p.copy()
    bad[2, 1] = [0.5, 0.27, 0.2]
    with pytest.raises(
        ValueError,
        match=r"transitions\[2, 1, :\] sums to 0.97, not 1 \(tolerance 1e-9\): "
        r"normalise each row P\[s, a, :\] to sum to 1",
    ):
        from_arrays(bad, r)
    bad = p.copy()
    bad[0, 0, 0] += 2e-9
    bad[1, 0, 0] += 2e-9
    with pytest.raises(ValueError, match=r"transitions\[0, 0, :\] .*\(and 1 more rows\)"):
        from_arrays(bad, r)


def test_reward_errors():
    p, r = valid_arrays()
    with pytest.raises(ValueError, match=r"rewards must have shape \(S, A\) = \(3, 2\).*\(3,\)"):
        from_arrays(p, r[:, 0])
    with pytest.raises(ValueError, match=r"shape \(S, A\) = \(3, 2\).*\(2, 3\)"):
        from_arrays(p, r.T)
    bad = r.copy()
    bad[2, 1] = 1.5
    with pytest.raises(ValueError, match=r"rewards\[2, 1\] = 1.5 is outside \[0, 1\].*rescale"):
        from_arrays(p, bad)
    bad = r.copy()
    bad[0, 0] = -1e-12
    with pytest.raises(ValueError, match=r"rewards\[0, 0\] = -1e-12 is outside"):
        from_arrays(p, bad)
    bad = r.copy()
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match=r"rewards\[1, 0\] is nan"):
        from_arrays(p, bad)
    with pytest.raises(ValueError, match="rewards could not be converted"):
        from_arrays(p, "high")
    # The edges are allowed.
    from_arrays(p, np.where(r > 0.5, 1.0, 0.0))


def test_initial_errors():
    p, r = valid_arrays()
    with pytest.raises(ValueError, match=r"initial must be a distribution over the S = 3 states"):
        from_arrays(p, r, [0.5, 0.5])
    with pytest.raises(ValueError, match=r"initial\[1\] = -0.5 is negative"):
        from_arrays(p, r, [1.0, -0.5, 0.5])
    with pytest.raises(ValueError, match=r"initial sums to 0.9, not 1 \(tolerance 1e-9\)"):
        from_arrays(p, r, [0.3, 0.3, 0.3])
    with pytest.raises(ValueError, match=r"initial\[2\] is nan"):
        from_arrays(p, r, [0.5, 0.5, np.nan])


def test_name_and_flag_errors():
    p, r = valid_arrays()
    with pytest.raises(ValueError, match="state_names must name all 3"):
        from_arrays(p, r, state_names=("a", "b"))
    with pytest.raises(ValueError, match="distinct, 'a' appears more than once"):
        from_arrays(p, r, state_names=("a", "b", "a"))
    with pytest.raises(ValueError, match=r"action_names\[1\] = 3 is not a string"):
        from_arrays(p, r, action_names=("x", 3))
    with pytest.raises(ValueError, match="not a single string"):
        from_arrays(p, r, action_names="xy")
    with pytest.raises(ValueError, match="deterministic_rewards must be a bool"):
        from_arrays(p, r, deterministic_rewards="yes")
    with pytest.raises(ValueError, match="name must be a string"):
        from_arrays(p, r, name=3)
    assert from_arrays(p, r, deterministic_rewards=np.bool_(True)).deterministic_rewards is True


def test_replace_revalidates():
    p, r = valid_arrays()
    mdp = from_arrays(p, r)
    assert dataclasses.replace(mdp, name="renamed").name == "renamed"
    with pytest.raises(ValueError, match="outside"):
        dataclasses.replace(mdp, rewards=r + 1.0)


def test_equality_hash_pickle_and_dict_roundtrip():
    p, r = valid_arrays()
    mdp = from_arrays(p, r, name="m")
    assert mdp == from_arrays(p.tolist(), r.tolist(), name="m")
    assert mdp != from_arrays(p, r, name="n")
    assert mdp != from_arrays(p, r * 0.5, name="m")
    assert mdp != "m"
    assert len({mdp, from_arrays(p, r, name="m")}) == 1
    back = pickle.loads(pickle.dumps(mdp))
    assert back == mdp
    assert not back.transitions.flags.writeable
    assert not back.initial.flags.writeable
    again = TabularMDP.from_dict(mdp.to_dict())
    assert again == mdp


def test_render_summary():
    p, r = valid_arrays()
    mdp = from_arrays(p, r, name="toy", action_names=("l", "r"))
    text = mdp.render()
    assert "toy" in text and "3 states" in text and "2 actions (l, r)" in text
    assert "Bernoulli" in text
    with_policy = mdp.render(policy=[1, 0, 1])
    assert with_policy.splitlines()[1:] == ["  s0: r", "  s1: l", "  s2: r"]
    with pytest.raises(ValueError, match="policy"):
        mdp.render(policy=[0, 2, 0])
    with pytest.raises(ValueError, match="policy"):
        mdp.render(policy=[0, 1])


@st.composite
def random_arrays(draw):
    s = draw(st.integers(1, 5))
    a = draw(st.integers(1, 3))
    weights = draw(
        hnp.arrays(np.float64, (s, a, s), elements=st.floats(0.0, 1.0, allow_subnormal=False))
    )
    weights[..., 0] += 1e-3  # keep every row positive
    p = weights / weights.sum(axis=2, keepdims=True)
    r = draw(hnp.arrays(np.float64, (s, a), elements=st.floats(0.0, 1.0)))
    return p, r


@settings(max_examples=50, deadline=None)
@given(random_arrays())
def test_valid_arrays_are_stored_exactly(arrays):
    p, r = arrays
    mdp = from_arrays(p, r)
    np.testing.assert_array_equal(mdp.transitions, p)
    np.testing.assert_array_equal(mdp.rewards, r)


@settings(max_examples=50, deadline=None)
@given(random_arrays(), st.data())
def test_perturbed_rows_are_rejected(arrays, data):
    p, r = arrays
    s, a, _ = p.shape
    i = data.draw(st.integers(0, s - 1))
    j = data.draw(st.integers(0, a - 1))
    bump = data.draw(st.floats(1e-8, 0.5))
    bad = p.copy()
    bad[i, j, 0] += bump
    with pytest.raises(ValueError, match=rf"transitions\[{i}, {j}, :\] sums to"):
        from_arrays(bad, r)
