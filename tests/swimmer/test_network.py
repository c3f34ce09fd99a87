"""The compiled actor (swimmer/network.py) against torch: its tanh to a few float32 units in the
last place, its mean actions to float rounding, an agent's action independent of the others
computed beside it, and its compiled form's parameters read back exactly."""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest
import torch

from trailtrack.core.validation import ParameterError
from trailtrack.swimmer.network import (
    BLOCK,
    HOLD,
    MAX_INPUTS,
    MAX_WIDTH,
    actor_means,
    compilable,
    pack,
    policy_params,
    policy_parts,
    tanh32,
)


@nb.njit(cache=True)
def _tanh_all(x):
    out = np.empty_like(x)
    for i in range(x.size):
        out[i] = tanh32(x[i])
    return out


def test_the_rational_tanh_is_within_eight_float32_units_in_the_last_place():
    x = np.linspace(-12.0, 12.0, 400_001).astype(np.float32)
    exact = np.tanh(x.astype(np.float64))
    error = np.abs(_tanh_all(x) - exact)
    assert (error / np.spacing(np.abs(exact).astype(np.float32))).max() < 8
    assert _tanh_all(np.array([0.0, 1e-5, 50.0, -50.0], np.float32)).tolist() == [
        0.0, np.float32(1e-5), 1.0, -1.0]


def test_the_actors_squashing_tanh_is_as_accurate_as_the_rational_tanh():
    """``tanh`` after a unit weight, as the actor's layers compute it, stays within eight
    float32 units of the exact value."""
    x = np.linspace(-9.0, 9.0, 200_001).astype(np.float32)
    flat, sizes = pack([(np.ones((1, 1), np.float32), np.zeros(1, np.float32))])
    exact = np.tanh(x.astype(np.float64))
    error = np.abs(actor_means(x[:, None], flat, sizes, 0.0, True) - exact)
    assert (error / np.spacing(np.abs(exact).astype(np.float32))).max() < 8


def _actor(seed: int, squash: bool) -> torch.nn.Sequential:
    torch.manual_seed(seed)
    layers = [torch.nn.Linear(2, 64), torch.nn.Tanh(), torch.nn.Linear(64, 32), torch.nn.Tanh(),
              torch.nn.Linear(32, 1)]
    return torch.nn.Sequential(*layers, *([torch.nn.Tanh()] if squash else []))


def _packed(actor: torch.nn.Sequential):
    linears = [m for m in actor if isinstance(m, torch.nn.Linear)]
    return pack([(m.weight.detach().numpy().T, m.bias.detach().numpy()) for m in linears])


def test_the_mean_actions_are_torchs_to_float_rounding_on_raw_and_compressed_readings():
    readings = np.random.default_rng(1).normal(scale=3.0, size=(1001, 2)).astype(np.float32)
    for squash in (False, True):
        actor = _actor(7, squash)
        flat, sizes = _packed(actor)
        for scale in (0.0, 0.5):
            inputs = np.arcsinh(readings / scale) if scale else readings
            with torch.no_grad():
                expected = actor(torch.from_numpy(inputs.astype(np.float32)))[:, 0].numpy()
            got = actor_means(readings, flat, sizes, scale, squash)
            np.testing.assert_allclose(got, expected, rtol=0, atol=2e-6)


def test_an_agents_action_does_not_depend_on_the_agents_beside_it():
    flat, sizes = _packed(_actor(3, True))
    readings = np.random.default_rng(2).normal(size=(3 * BLOCK + 5, 2)).astype(np.float32)
    whole = actor_means(readings, flat, sizes, 0.0, True)
    for lo, hi in ((0, 1), (BLOCK - 1, BLOCK + 2), (5, 3 * BLOCK + 5)):
        np.testing.assert_array_equal(actor_means(readings[lo:hi], flat, sizes, 0.0, True),
                                      whole[lo:hi])


def test_a_compiled_forms_parameters_give_back_the_network_exactly():
    flat, sizes = _packed(_actor(5, True))
    params = policy_params(3.0, flat, sizes, 0.25, True)
    omega, hold, scale, squash, got_sizes, got_flat = policy_parts(params)
    assert (omega, hold, scale, squash) == (3.0, False, 0.25, True)
    np.testing.assert_array_equal(got_sizes, sizes)
    np.testing.assert_array_equal(got_flat, flat)
    params[HOLD] = 1.0
    assert policy_parts(params)[1]


def test_networks_the_compiled_actor_cannot_hold_are_refused():
    assert compilable(np.array([2, 64, 32, 1]))
    for sizes in ([2, MAX_WIDTH + 1, 1], [MAX_INPUTS + 1, 8, 1], [2, 8, 2]):
        assert not compilable(np.array(sizes))
    wide = pack([(np.zeros((2, MAX_WIDTH + 1), np.float32), np.zeros(MAX_WIDTH + 1, np.float32)),
                 (np.zeros((MAX_WIDTH + 1, 1), np.float32), np.zeros(1, np.float32))])
    with pytest.raises(ParameterError, match="layers of at most"):
        policy_params(3.0, *wide, 0.0, True)
    with pytest.raises(ValueError, match="MAX_WIDTH"):
        actor_means(np.zeros((3, 2), np.float32), *wide, 0.0, True)
