"""The study's PPO for a population of instances trained at once: every instance's actor and
critic live in stacked weights, so that a forward or backward pass over all of them is one
batched computation (the port's choices, each with the study's script and line:
docs/notes/training.md, "The study's PPO on stacked weights").

What one instance does is the study's ``PPO_continuous.py``: an actor ``2 -> 64 -> 32 -> 1``
with ``tanh`` after every layer (its mean action in ``[-1, 1]``), a critic ``2 -> 64 -> 32 ->
1`` with ``tanh`` between its layers, a fixed action deviation (annealed between updates,
:class:`train.settings.AnnealedStd`), and its update: Monte-Carlo returns over whole episodes
(restarted at every episode's end, never bootstrapped), normalised over the batch, the
advantage the normalised return minus the critic's value, ``n_epochs`` epochs on the whole
batch of the clipped surrogate plus ``vf_coef`` times the value's mean squared error minus
``ent_coef`` times the entropy, Adam with betas (0.9, 0.999), no gradient clipping (the
settings: :data:`train.settings.STUDY_PPO`).

Instances update together, each on its own batch: a batch is stored at a fixed capacity with a
mask of its samples, and Adam keeps a step count per instance, so that what an instance
computes does not depend on how many others train beside it, on their batches' lengths, nor
on whether they are still training.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
import torch

from trailtrack.core.validation import ParameterError
from trailtrack.train.settings import STUDY_PPO, AnnealedStd, PPOSettings

HIDDEN = (64, 32)
"""The hidden layers of the study's actor and of its critic."""

BETAS = (0.9, 0.999)
ADAM_EPSILON = 1e-8
"""Adam's moment decays (the study's ``betas``) and its ``eps`` (torch's default)."""

RETURN_EPSILON = 1e-5
"""Added to the returns' standard deviation when they are normalised."""

CHUNK = 256
"""A batch's capacity is the longest batch rounded up to a multiple of this."""


class StackedMLP(torch.nn.Module):
    """``n`` independent MLPs of the same sizes, their weights stacked: ``(n, B, in)`` inputs
    to ``(n, B, out)`` outputs, ``tanh`` between the layers (and after the last with
    ``squash``)."""

    def __init__(self, sizes: tuple[int, ...], generators: list[torch.Generator],
                 squash: bool):
        super().__init__()
        self.squash = squash
        self.weights = torch.nn.ParameterList()
        self.biases = torch.nn.ParameterList()
        for fan_in, fan_out in itertools.pairwise(sizes):
            bound = 1.0 / math.sqrt(fan_in)  # torch.nn.Linear's default initialisation
            weight = torch.stack([torch.empty(fan_out, fan_in).uniform_(-bound, bound,
                                                                        generator=g).T
                                  for g in generators])
            bias = torch.stack([torch.empty(fan_out).uniform_(-bound, bound, generator=g)
                                for g in generators])
            self.weights.append(torch.nn.Parameter(weight.contiguous()))
            self.biases.append(torch.nn.Parameter(bias))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        last = len(self.weights) - 1
        for k, (weight, bias) in enumerate(zip(self.weights, self.biases, strict=True)):
            if weight.shape[2] == 1:  # one output: batched and lone products round apart
                x = bias[:, None, :] + (x * weight[:, None, :, 0]).sum(-1, keepdim=True)
            else:
                x = torch.baddbmm(bias[:, None, :], x, weight)
            if k < last or self.squash:
                x = torch.tanh(x)
        return x

    def layers(self, i: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Instance ``i``'s layers as ``(weight (out, in), bias)`` arrays, ``nn.Linear``'s
        layout."""
        return [(w[i].detach().cpu().numpy().T.copy(), b[i].detach().cpu().numpy().copy())
                for w, b in zip(self.weights, self.biases, strict=True)]


class StackedAdam:
    """Adam over stacked parameters (instances on the first axis) with a step count per
    instance, so that an instance that does not update (it has finished, or resumed from
    another round) keeps its weights and moments; each instance's arithmetic is that of
    ``torch.optim.Adam``'s single-tensor step."""

    def __init__(self, params: list[torch.nn.Parameter], n: int, lr: float):
        self.params, self.lr = params, float(lr)
        self.steps = torch.zeros(n, dtype=torch.int64)
        self.exp_avg = [torch.zeros_like(p) for p in params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in params]

    def zero_grad(self) -> None:
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self, active: torch.Tensor) -> None:
        """One step of the instances where ``active`` (``(n,)`` bool)."""
        beta1, beta2 = BETAS
        self.steps += active.to(self.steps.dtype)
        steps = self.steps.clamp(min=1).to(torch.float64)
        step_size = (self.lr / (1.0 - beta1 ** steps)).to(torch.float32)
        correction = torch.sqrt(1.0 - beta2 ** steps).to(torch.float32)
        for p, m, v in zip(self.params, self.exp_avg, self.exp_avg_sq, strict=True):
            shape = (-1,) + (1,) * (p.dim() - 1)
            on = active.to(p.device).view(shape)
            grad = p.grad
            new_m = m.lerp(grad, 1.0 - beta1)
            new_v = (v * beta2).addcmul_(grad, grad, value=1.0 - beta2)
            denom = (new_v.sqrt() / correction.to(p.device).view(shape)).add_(ADAM_EPSILON)
            new_p = p + (-step_size.to(p.device).view(shape) * new_m) / denom
            m.copy_(torch.where(on, new_m, m))
            v.copy_(torch.where(on, new_v, v))
            p.copy_(torch.where(on, new_p, p))


class Population(torch.nn.Module):
    """The actors and critics of ``len(seeds)`` instances, each initialised from its own seed
    (the actor's layers, then the critic's, each weight then bias), and their optimiser."""

    def __init__(self, seeds: list[int], n_inputs: int = 2,
                 learning_rate: float = STUDY_PPO.learning_rate, device: str = "cpu"):
        super().__init__()
        generators = [torch.Generator().manual_seed(int(s)) for s in seeds]
        self.actor = StackedMLP((n_inputs, *HIDDEN, 1), generators, squash=True)
        self.critic = StackedMLP((n_inputs, *HIDDEN, 1), generators, squash=False)
        self.to(device)
        self.optimizer = StackedAdam(list(self.parameters()), len(seeds), learning_rate)

    @property
    def size(self) -> int:
        return self.actor.weights[0].shape[0]

    @property
    def device(self) -> torch.device:
        return self.actor.weights[0].device

    def instance_state(self, i: int) -> dict[str, np.ndarray]:
        """Instance ``i``'s weights, Adam moments and step count, as arrays by name."""
        state = {"adam/steps": self.optimizer.steps[i:i + 1].numpy().copy()}
        names = [name for name, _ in self.named_parameters()]
        for name, p, m, v in zip(names, self.optimizer.params, self.optimizer.exp_avg,
                                 self.optimizer.exp_avg_sq, strict=True):
            for prefix, tensor in (("", p), ("adam/exp_avg/", m), ("adam/exp_avg_sq/", v)):
                state[prefix + name] = tensor[i].detach().cpu().numpy().copy()
        return state

    @torch.no_grad()
    def load_instance_state(self, i: int, state: dict[str, np.ndarray]) -> None:
        """Put :meth:`instance_state`'s arrays in instance ``i``'s place."""
        names = [name for name, _ in self.named_parameters()]
        for name, p, m, v in zip(names, self.optimizer.params, self.optimizer.exp_avg,
                                 self.optimizer.exp_avg_sq, strict=True):
            for prefix, tensor in (("", p), ("adam/exp_avg/", m), ("adam/exp_avg_sq/", v)):
                value = state[prefix + name]
                if value.shape != tuple(tensor.shape[1:]):
                    raise ValueError(f"its {prefix + name} has shape {value.shape}, not "
                                     f"{tuple(tensor.shape[1:])}")
                tensor[i] = torch.from_numpy(value).to(tensor.device)
        self.optimizer.steps[i] = int(state["adam/steps"][0])


@dataclass
class Batch:
    """Each instance's samples since its last update, ``(n, capacity)`` (``states`` with a last
    axis of the readings), in the order they were taken; ``mask`` marks the samples (an
    instance's batch fills the first ``mask.sum()`` places; none where it does not update)."""

    states: torch.Tensor
    actions: torch.Tensor
    log_probs: torch.Tensor
    rewards: np.ndarray
    ends: np.ndarray
    """Whether each sample ended its episode (reached the source, left the domain or ran out
    of time): the returns restart there."""
    mask: np.ndarray


def log_prob(mean: torch.Tensor, action: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """The log-density of ``action`` under the Gaussian of ``mean`` and deviation ``std``
    (one per instance, ``(n, 1)``)."""
    var = std * std
    return -0.5 * (action - mean) ** 2 / var - 0.5 * torch.log(2.0 * math.pi * var)


def entropy(std: torch.Tensor) -> torch.Tensor:
    """The Gaussian's entropy, ``(n, 1)``: fixed by the deviation, so it moves no weight."""
    return 0.5 * torch.log(2.0 * math.pi * math.e * std * std)


def normalised_returns(rewards: np.ndarray, ends: np.ndarray, mask: np.ndarray,
                       gamma: float = STUDY_PPO.gamma) -> torch.Tensor:
    """Each instance's discounted returns, summed backward from each episode's end (in double
    precision, as the study sums them in Python), then normalised over its batch in single
    precision: ``(R - mean) / (std + 1e-5)`` with the unbiased deviation; 0 outside the mask."""
    returns = np.zeros(rewards.shape)
    running = np.zeros(rewards.shape[0])
    for t in range(rewards.shape[1] - 1, -1, -1):
        running = np.where(ends[:, t], 0.0, running)
        running = np.where(mask[:, t], rewards[:, t] + gamma * running, 0.0)
        returns[:, t] = running
    out = torch.zeros(rewards.shape, dtype=torch.float32)
    for i in range(rewards.shape[0]):
        if mask[i].any():
            r = torch.tensor(returns[i, mask[i]], dtype=torch.float32)
            out[i, :r.numel()] = (r - r.mean()) / (r.std() + RETURN_EPSILON)
    return out


def update(population: Population, batch: Batch, std: torch.Tensor,
           settings: PPOSettings = STUDY_PPO) -> torch.Tensor:
    """The study's update of every instance on its batch (``std``: each instance's action
    deviation, ``(n, 1)``; an instance with an empty batch is left as it is); returns each
    instance's loss in the last epoch, ``(n,)``."""
    device = population.device
    returns = normalised_returns(batch.rewards, batch.ends, batch.mask,
                                 settings.gamma).to(device)
    mask = torch.as_tensor(batch.mask, dtype=torch.float32, device=device)
    count = mask.sum(dim=1)
    active = count > 0
    std = std.to(device)
    spread = entropy(std)
    states, actions = batch.states.to(device), batch.actions.to(device)
    old = batch.log_probs.detach().to(device)
    clip = settings.clip_range
    loss = torch.zeros(population.size, device=device)
    for _ in range(settings.n_epochs):
        mean = population.actor(states)[..., 0]
        value = population.critic(states)[..., 0]
        ratio = torch.exp(log_prob(mean, actions, std) - old)
        advantage = returns - value.detach()
        surrogate = torch.min(ratio * advantage,
                              torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * advantage)
        per_sample = (-surrogate + settings.vf_coef * (value - returns) ** 2
                      - settings.ent_coef * spread) * mask
        loss = per_sample.sum(dim=1) / count.clamp(min=1.0)
        population.optimizer.zero_grad()
        loss.sum().backward()  # the instances share no weight: each gets its own gradient
        population.optimizer.step(active.cpu())
    return loss.detach().cpu()


def episode_seed(seed: int, episode: int) -> int:
    """The seed of an instance's ``episode``-th episode (from 0): its start and readings' noise
    (:meth:`train.batched_env.BatchedTrailEnv.start`), below 2^30 so that the readings' noise
    keys (``(seed + 1) 2^32 + episode``) fit in 64 bits."""
    return int(np.random.SeedSequence([seed, episode]).generate_state(1)[0] >> 2)


def episode_noise(seed: int, episode: int, steps: int) -> np.ndarray:
    """The standard normal draws of that episode's actions, one per decision (``steps`` at
    most)."""
    return np.random.default_rng([seed, episode, 1]).standard_normal(steps, dtype=np.float32)


@dataclass
class Learner:
    """One instance between updates: its seed, action deviation and the annealing's threshold,
    the episodes it has taken into batches, and the returns of those since the last window."""

    seed: int
    std: float
    threshold: float
    episodes: int = 0
    window: list[float] = field(default_factory=list)


@dataclass(frozen=True)
class Episode:
    """A finished episode of an instance: its index and samples, and how it ended."""

    index: int
    states: np.ndarray
    actions: np.ndarray
    log_probs: np.ndarray
    rewards: np.ndarray
    success: bool

    @property
    def length(self) -> int:
        return len(self.rewards)

    @property
    def total(self) -> float:
        """Its summed reward, the return the annealing and the progress record read."""
        return float(np.sum(self.rewards))


@dataclass
class Round:
    """What :func:`collect` gathered: each instance's batch (empty for one that ran out of
    episodes first), its deviation at the batch's end (the update's), and its episodes, in
    order."""

    batch: Batch
    std: torch.Tensor
    episodes: list[list[Episode]]


def collect(env, population: Population, learners: list[Learner], slots: int | list[int],
            anneal: AnnealedStd, update_samples: int = STUDY_PPO.batch_size,
            budget: int | None = None) -> Round:
    """One batch for every learner from ``env``, as the study's loop would collect it alone:
    episodes in index order, each drawn from its own seed and noise, until their samples pass
    ``update_samples``; the deviation annealed after every ``anneal.window`` episodes, and only
    then episodes of the next window started. Instance ``i`` runs its episodes on ``slots[i]``
    agents at once (an int: the same for all), among its share of ``env``'s agents (instance
    ``i``'s are ``i * w ... (i + 1) * w - 1``, ``w`` the agents over the instances); episodes
    started beyond the batch's last are dropped (the study runs them with the updated policy).
    An instance stops at ``budget`` episodes (the study's ``max_episodes``): a batch still short
    of ``update_samples`` then is no batch."""
    n = population.size
    width, window = env.num_envs // n, anneal.window
    slots = [slots] * n if isinstance(slots, int) else list(slots)
    if env.num_envs != n * width or not all(1 <= s <= width for s in slots):
        raise ParameterError(f"{env.num_envs} agents do not hold {n} instances of {slots} "
                             "agents each: the environment needs as many agents per instance "
                             "as the most any one runs on")
    agents, steps_max = n * width, math.ceil(env.step_limit)
    inputs = env.observation_space.shape[0]
    states = np.zeros((agents, steps_max, inputs), np.float32)
    actions = np.zeros((agents, steps_max), np.float32)
    log_probs = np.zeros((agents, steps_max), np.float32)
    rewards = np.zeros((agents, steps_max))
    noise = np.zeros((agents, steps_max), np.float32)
    t = np.zeros(agents, np.int64)
    running = np.zeros(agents, bool)
    index = np.full(agents, -1, np.int64)
    owner = np.arange(agents) // width
    idle = [[i * width + j for j in range(slots[i])] for i in range(n)]
    finished: list[dict[int, Episode]] = [{} for _ in range(n)]
    next_episode = [learner.episodes for learner in learners]
    kept: list[list[Episode]] = [[] for _ in range(n)]
    stop = math.inf if budget is None else budget
    counts, full = [0] * n, [False] * n
    closed = [learner.episodes >= stop for learner in learners]
    update_std = np.zeros(n)
    observations = np.zeros((agents, inputs), np.float32)
    while not all(closed):
        starting, seeds = [], []
        for i in range(n):
            learner = learners[i]
            while idle[i] and not closed[i] and next_episode[i] < stop and \
                    learner.episodes >= next_episode[i] // window * window:
                agent, k = idle[i].pop(), next_episode[i]
                starting.append(agent)
                seeds.append(episode_seed(learner.seed, k))
                noise[agent] = episode_noise(learner.seed, k, steps_max)
                index[agent], t[agent], running[agent] = k, 0, True
                next_episode[i] += 1
        if starting:
            observations[starting] = env.start(starting, seeds)
        std = torch.tensor([[learner.std] for learner in learners], dtype=torch.float32)
        live = np.flatnonzero(running)
        with torch.no_grad():
            mean = population.actor(torch.from_numpy(observations.reshape(n, width, -1)).to(
                population.device))[..., 0].cpu()
            draws = torch.from_numpy(noise[np.arange(agents), np.minimum(t, steps_max - 1)]
                                     * running).view(n, width)
            action = mean + std * draws
            log_p = log_prob(mean, action, std)
        action, log_p = action.numpy().reshape(-1), log_p.numpy().reshape(-1)
        states[live, t[live]] = observations[live]
        actions[live, t[live]] = action[live]
        log_probs[live, t[live]] = log_p[live]
        observations, _, dones, infos = env.step(action)
        rewards[live, t[live]] = env.rewards[live]
        t[live] += 1
        for agent in live[dones[live]]:
            i, length = owner[agent], t[agent]
            finished[i][index[agent]] = Episode(
                int(index[agent]), states[agent, :length].copy(), actions[agent, :length].copy(),
                log_probs[agent, :length].copy(), rewards[agent, :length].copy(),
                bool(infos[agent]["success"]))
            running[agent] = False
            idle[i].append(agent)
        for i, learner in enumerate(learners):
            while not closed[i] and learner.episodes in finished[i]:
                episode = finished[i].pop(learner.episodes)
                kept[i].append(episode)
                counts[i] += episode.length
                learner.episodes += 1
                learner.window.append(episode.total)
                if counts[i] > update_samples:
                    closed[i] = full[i] = True
                    update_std[i] = learner.std
                elif learner.episodes >= stop:
                    closed[i] = True
                if learner.episodes % window == 0:
                    learner.std, learner.threshold = anneal.next(learner.std, learner.threshold,
                                                                 learner.window)
                    learner.window = []
            if closed[i] and (idle[i] or finished[i] or running[owner == i].any()):
                running[owner == i] = False  # episodes past the batch: dropped
                idle[i], finished[i] = [], {}
    batch = _batch([b if f else [] for b, f in zip(kept, full, strict=True)], inputs)
    return Round(batch, torch.tensor(update_std[:, None], dtype=torch.float32), kept)


def _batch(batches: list[list[Episode]], inputs: int) -> Batch:
    n = len(batches)
    longest = max(sum(e.length for e in episodes) for episodes in batches)
    capacity = -(-max(longest, 1) // CHUNK) * CHUNK
    states = np.zeros((n, capacity, inputs), np.float32)
    actions, log_probs = np.zeros((n, capacity), np.float32), np.zeros((n, capacity), np.float32)
    rewards, ends = np.zeros((n, capacity)), np.zeros((n, capacity), bool)
    mask = np.zeros((n, capacity), bool)
    for i, episodes in enumerate(batches):
        at = 0
        for episode in episodes:
            span = slice(at, at + episode.length)
            states[i, span], actions[i, span] = episode.states, episode.actions
            log_probs[i, span], rewards[i, span] = episode.log_probs, episode.rewards
            at += episode.length
            ends[i, at - 1] = True
        mask[i, :at] = True
    return Batch(torch.from_numpy(states), torch.from_numpy(actions),
                 torch.from_numpy(log_probs), rewards, ends, mask)
