"""The study's PPO on stacked weights (train/population.py) against what it must be: the
returns of its training script, the gradient of its loss written with torch's own layers and
distributions, and instances that learn together exactly as each would alone."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from trailtrack.train.population import (
    Batch,
    Population,
    log_prob,
    normalised_returns,
    update,
)
from trailtrack.train.settings import STUDY_PPO

GAMMA, VALUE_WEIGHT, ENTROPY_WEIGHT = STUDY_PPO.gamma, STUDY_PPO.vf_coef, STUDY_PPO.ent_coef

CAPACITY = 48


def _batch(population: Population, lengths: list[int], seed: int, std: torch.Tensor) -> Batch:
    """A hand-made batch: random readings, actions drawn about each actor's mean, rewards, and
    episode ends every few samples (the last sample of each batch ends its episode)."""
    rng = np.random.default_rng(seed)
    n = population.size
    mask = np.arange(CAPACITY)[None, :] < np.array(lengths)[:, None]
    states = torch.tensor(rng.normal(size=(n, CAPACITY, 2)), dtype=torch.float32)
    with torch.no_grad():
        mean = population.actor(states)[..., 0]
        actions = mean + std * torch.tensor(rng.normal(size=(n, CAPACITY)), dtype=torch.float32)
        old = log_prob(mean, actions, std)
    ends = rng.random((n, CAPACITY)) < 0.15
    ends[np.arange(n), np.array(lengths) - 1] = True
    return Batch(states, actions, old, rng.normal(size=(n, CAPACITY)), ends & mask, mask)


def test_returns_restart_at_each_episodes_end_and_are_normalised_over_the_batch():
    rewards = np.array([[1.0, 0.0, 2.0, 3.0, 0.0, 9.0]])
    ends = np.array([[False, True, False, False, True, False]])
    mask = np.array([[True, True, True, True, True, False]])  # the last place is empty
    returns = np.array([1.0, 0.0, 2.0 + GAMMA * 3.0, 3.0, 0.0])  # never past an episode's end
    expected = (returns - returns.mean()) / (returns.std(ddof=1) + 1e-5)
    got = normalised_returns(rewards, ends, mask)
    np.testing.assert_allclose(got[0, :5].numpy(), expected, rtol=1e-6)
    assert got[0, 5] == 0.0


def _study_network(population: Population, i: int, name: str) -> torch.nn.Sequential:
    """Instance ``i``'s actor or critic as torch layers (``nn.Linear`` keeps ``(out, in)``)."""
    stacked = getattr(population, name)
    layers: list[torch.nn.Module] = []
    for k, (w, b) in enumerate(zip(stacked.weights, stacked.biases, strict=True)):
        linear = torch.nn.Linear(w.shape[1], w.shape[2])
        with torch.no_grad():
            linear.weight.copy_(w[i].T)
            linear.bias.copy_(b[i])
        layers.append(linear)
        if k < len(stacked.weights) - 1 or stacked.squash:
            layers.append(torch.nn.Tanh())
    return torch.nn.Sequential(*layers)


def _study_loss(actor, critic, batch: Batch, returns: torch.Tensor, std: torch.Tensor, i: int,
                n: int) -> torch.Tensor:
    """Instance ``i``'s loss on its ``n`` samples as the study writes it: ``MultivariateNormal``
    of the actor's mean, ``-min(ratio A, clip(ratio, 0.8, 1.2) A) + 0.5 MSE(V, R) - 0.01 H``,
    averaged, ``A = R - V`` (V detached)."""
    states, actions = batch.states[i, :n], batch.actions[i, :n, None]
    normal = torch.distributions.MultivariateNormal(actor(states), torch.diag(std[i] ** 2))
    r = torch.exp(normal.log_prob(actions) - batch.log_probs[i, :n])
    v = critic(states)[:, 0]
    a = returns[i, :n] - v.detach()
    loss = (-torch.min(r * a, torch.clamp(r, 0.8, 1.2) * a)
            + 0.5 * torch.nn.MSELoss()(v, returns[i, :n]) - 0.01 * normal.entropy())
    return loss.mean()


def test_the_stacked_loss_has_the_gradient_of_the_studys_loss_for_each_instance():
    """The study's loss for one instance, written with ``nn.Linear``, ``MultivariateNormal``
    and ``MSELoss`` on its samples alone: ``-min(ratio A, clip(ratio) A) + 0.5 MSE(V, R) -
    0.01 H``, averaged, with ``A = R - V`` and ``R`` the normalised returns; its gradient is
    the stacked loss's for that instance."""
    population = Population([3, 4])
    std = torch.tensor([[0.4], [0.25]])
    batch = _batch(population, [40, 29], seed=1, std=std)
    returns = normalised_returns(batch.rewards, batch.ends, batch.mask)
    mean = population.actor(batch.states)[..., 0]
    value = population.critic(batch.states)[..., 0]
    ratio = torch.exp(log_prob(mean, batch.actions, std) - batch.log_probs)
    advantage = returns - value.detach()
    mask = torch.as_tensor(batch.mask, dtype=torch.float32)
    per_sample = (-torch.min(ratio * advantage, torch.clamp(ratio, 0.8, 1.2) * advantage)
                  + VALUE_WEIGHT * (value - returns) ** 2
                  - ENTROPY_WEIGHT * 0.5 * torch.log(2 * math.pi * math.e * std**2)) * mask
    (per_sample.sum(dim=1) / mask.sum(dim=1)).sum().backward()
    for i, n in enumerate((40, 29)):
        actor, critic = _study_network(population, i, "actor"), _study_network(
            population, i, "critic")
        _study_loss(actor, critic, batch, returns, std, i, n).backward()
        for name, net in (("actor", actor), ("critic", critic)):
            stacked = getattr(population, name)
            linears = [m for m in net if isinstance(m, torch.nn.Linear)]
            for w, b, linear in zip(stacked.weights, stacked.biases, linears, strict=True):
                np.testing.assert_allclose(w.grad[i].T.numpy(), linear.weight.grad.numpy(),
                                           rtol=2e-4, atol=1e-7)
                np.testing.assert_allclose(b.grad[i].numpy(), linear.bias.grad.numpy(),
                                           rtol=2e-4, atol=1e-7)


def test_instances_trained_together_end_with_the_weights_each_has_trained_alone():
    """Three instances with batches of different lengths, two updates of 80 epochs each: the
    middle one alone (its seed, its batches) ends with the same weights to the last bit."""
    seeds, lengths = [11, 12, 13], [[48, 20, 33], [31, 45, 12]]
    std = torch.tensor([[0.4], [0.3], [0.35]])
    together, alone = Population(seeds), Population(seeds[1:2])
    for round_, rows in enumerate(lengths):
        batch = _batch(together, rows, seed=round_, std=std)
        mine = Batch(batch.states[1:2], batch.actions[1:2], batch.log_probs[1:2],
                     batch.rewards[1:2], batch.ends[1:2], batch.mask[1:2])
        update(together, batch, std)
        update(alone, mine, std[1:2])
    for a, b in zip(together.parameters(), alone.parameters(), strict=True):
        assert torch.equal(a[1:2], b)
    moved = Population(seeds[1:2])
    assert not torch.equal(moved.actor.weights[0], alone.actor.weights[0])


def test_each_instance_starts_from_its_own_seed():
    a, b = Population([5, 6]), Population([6])
    assert torch.equal(a.actor.weights[0][1], b.actor.weights[0][0])
    assert not torch.equal(a.actor.weights[0][0], a.actor.weights[0][1])
    bound = 1 / math.sqrt(2)  # nn.Linear's: U(-1 / sqrt(fan_in), 1 / sqrt(fan_in))
    assert a.actor.weights[0].abs().max() <= bound and a.critic.biases[2].abs().max() <= 1 / 8
    with pytest.raises(RuntimeError):
        a.actor(torch.zeros(3, 4, 2))  # three inputs for two instances


def _env(instances: int, slots: int):
    from trailtrack.flows.traveling_wave import TravelingWave
    from trailtrack.swimmer.sensors import make_sensors
    from trailtrack.train.batched_env import BatchedTrailEnv

    field = TravelingWave()
    sensors = make_sensors(field, "speed", offsets=(0.25, -0.25), noise=0.1)
    return BatchedTrailEnv(field, sensors, instances * slots, omega=5.0, time_limit=6.0)


def _collected(seeds: list[int], slots: int, rounds: int = 2, window: int = 3):
    """``rounds`` batches of 300 samples for instances of ``seeds``, updated in between (one
    epoch), the deviation annealed every ``window`` episodes, from 0.3 (the annealing's start,
    to which a window of negative returns sets it back, is 0.4: the first window moves it)."""
    from trailtrack.train.population import Learner, collect
    from trailtrack.train.settings import AnnealedStd

    anneal = AnnealedStd(threshold=-1e9, threshold_step=0.0, step=0.05, window=window)
    population = Population(seeds)
    learners = [Learner(seed, 0.3, anneal.threshold) for seed in seeds]
    env, batches = _env(len(seeds), slots), []
    for _ in range(rounds):
        round_ = collect(env, population, learners, slots, anneal, update_samples=300)
        batches.append((round_.batch, round_.std))
        update(population, round_.batch, round_.std, replace(STUDY_PPO, n_epochs=1))
    return batches, learners


def test_an_instances_batches_are_its_own_whatever_runs_beside_it():
    """Whole episodes, each from its own seed: one instance on one agent, the same on three
    agents at once, and beside two other instances collect the same samples, with the same
    deviation annealed between them; every batch ends with an episode's end, past 300
    samples (never cut: a return is never bootstrapped)."""
    alone, learner = _collected([7], slots=1)
    wide, _ = _collected([7], slots=3)
    crowd, learners = _collected([5, 7, 9], slots=2)
    for (a, std_a), (b, std_b), (c, std_c) in zip(alone, wide, crowd, strict=True):
        n = int(a.mask.sum())
        assert n > 300 and a.ends[0, n - 1] and not a.mask[0, n:].any()
        for other, row in ((b, 0), (c, 1)):
            assert int(other.mask[row].sum()) == n
            assert torch.equal(other.states[row, :n], a.states[0, :n])
            assert torch.equal(other.actions[row, :n], a.actions[0, :n])
            np.testing.assert_array_equal(other.rewards[row, :n], a.rewards[0, :n])
            np.testing.assert_array_equal(other.ends[row, :n], a.ends[0, :n])
        assert std_a[0] == std_b[0] == std_c[1]
    assert learner[0].episodes == learners[1].episodes > 3  # more than one window
    assert learner[0].std != 0.3 and learner[0].std == learners[1].std  # annealed alike


def test_an_update_moves_each_instance_as_torchs_adam_moves_the_studys_network():
    """Three epochs of the update against the study's own: its network as ``nn.Linear``
    layers, its loss with ``MultivariateNormal`` and ``MSELoss``, ``torch.optim.Adam``
    (lr 3e-4, betas (0.9, 0.999)), on that instance's samples alone."""
    population = Population([3, 4])
    std = torch.tensor([[0.4], [0.25]])
    batch = _batch(population, [40, 29], seed=2, std=std)
    returns = normalised_returns(batch.rewards, batch.ends, batch.mask)
    studies = []
    for i, n in enumerate((40, 29)):
        actor, critic = _study_network(population, i, "actor"), _study_network(
            population, i, "critic")
        optimizer = torch.optim.Adam([*actor.parameters(), *critic.parameters()], lr=3e-4,
                                     betas=(0.9, 0.999))
        for _ in range(3):
            optimizer.zero_grad()
            _study_loss(actor, critic, batch, returns, std, i, n).backward()
            optimizer.step()
        studies.append((actor, critic))
    update(population, batch, std, replace(STUDY_PPO, n_epochs=3))
    for i, (actor, critic) in enumerate(studies):
        for name, net in (("actor", actor), ("critic", critic)):
            linears = [m for m in net if isinstance(m, torch.nn.Linear)]
            for (w, b), linear in zip(getattr(population, name).layers(i), linears, strict=True):
                np.testing.assert_allclose(w, linear.weight.detach().numpy(), rtol=0, atol=2e-6)
                np.testing.assert_allclose(b, linear.bias.detach().numpy(), rtol=0, atol=2e-6)
    start = Population([3, 4])  # and they moved: three steps of about lr each
    moved = (population.actor.weights[0] - start.actor.weights[0]).abs().max().detach()
    assert 3e-4 < float(moved) <= 3 * 3e-4 * 1.01


def test_an_instance_with_an_empty_batch_keeps_its_weights_and_its_optimisers_state():
    population = Population([3, 4])
    std = torch.tensor([[0.4], [0.25]])
    update(population, _batch(population, [40, 29], seed=3, std=std), std,
           replace(STUDY_PPO, n_epochs=2))
    before = population.instance_state(1)
    update(population, _batch(population, [40, 0], seed=4, std=std), std,
           replace(STUDY_PPO, n_epochs=2))
    after = population.instance_state(1)
    assert all(np.array_equal(before[k], after[k]) for k in before) and after["adam/steps"] == 2
    assert population.instance_state(0)["adam/steps"] == 4


def _padded(batch: Batch, extra: int) -> Batch:
    def pad(a):
        if isinstance(a, torch.Tensor):
            return torch.cat([a, torch.zeros((a.shape[0], extra, *a.shape[2:]), dtype=a.dtype)],
                             dim=1)
        return np.concatenate([a, np.zeros((a.shape[0], extra, *a.shape[2:]), a.dtype)], axis=1)

    return Batch(*(pad(getattr(batch, name)) for name in
                   ("states", "actions", "log_probs", "rewards", "ends", "mask")))


@pytest.mark.parametrize("extra", [1, 256, 2000])
def test_an_update_does_not_depend_on_the_empty_places_after_the_batches(extra):
    """A batch's capacity is the round's longest batch (rounded up): an instance's update must
    be the same to the last bit whatever empty places follow its samples."""
    std = torch.tensor([[0.4], [0.3]])
    short, long_ = Population([21, 22]), Population([21, 22])
    batch = _batch(short, [48, 17], seed=5, std=std)
    update(short, batch, std, replace(STUDY_PPO, n_epochs=3))
    update(long_, _padded(batch, extra), std, replace(STUDY_PPO, n_epochs=3))
    for a, b in zip(short.parameters(), long_.parameters(), strict=True):
        assert torch.equal(a, b)
