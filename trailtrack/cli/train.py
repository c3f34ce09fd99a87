"""``trailtrack train`` (:func:`train.instances.train_run`), ``trailtrack train-report``
(:func:`train.report.report_runs`) and ``trailtrack train-convert``
(:func:`train.policy.convert_instance`)."""

from __future__ import annotations

from pathlib import Path

import click

from trailtrack.cli.options import (
    _ppo_settings,
    agent_option,
    compose,
    field_option,
    json_option,
    omega_option,
    out_option,
    progress_option,
    protocol_option,
    quantity_option,
    ray_option,
    reading_option,
    restart_option,
    seed_option,
    time_limit_option,
    workers_option,
)
from trailtrack.train.ppo import MODELS

_train_options = compose(
    agent_option("Body: the unicycle (batched environment), or the three-link fish (the "
                 "suite's fish task; observations add the joint angles and velocities, actions "
                 "are the joint targets)."),
    field_option(default="traveling-wave", help="Field to train in (as for evaluate)."),
    quantity_option(help="Sensed quantity of both sensors (at +-0.25 L). [default: speed; odor "
                         "in the plumes]"),
    reading_option(help="Sensor reading. [default: transverse; raw in the turbulent plume]"),
    click.option("--instances", type=click.IntRange(1), default=20,
                 help="Independent training instances, each with its own seed."),
    click.option("--episodes", type=click.IntRange(1), default=30_000,
                 help="Episodes per instance."),
    click.option("--agents", "n_envs", type=click.IntRange(1), default=None,
                 help="Agents stepped together in one instance. [default: 256 unicycles (16 "
                      "with --ppo-preset study), 8 fish]"),
    protocol_option(),
    time_limit_option(default=None,
                      help="Episode time limit, in periods T. [default: the protocol's: 100 T "
                           "(text; in the foil wake at Re 5000, T = 0.8, twice the straight "
                           "swim from the farthest start), 95 L/U (study)]"),
    click.option("--observation", type=click.Choice(["asinh", "raw"]), default=None,
                 help="What the networks see: the readings compressed as asinh(s / s0), s0 a "
                      "tenth of the median reading over the start region, or the raw "
                      "readings. [default: asinh; raw with --ppo-preset study]"),
    omega_option(default=None, help="Maximum turn rate Omega trained at, in U/L (policies "
                                    "are evaluated at evaluate's --omega). [default: 3; 5 "
                                    "with --ppo-preset study, as its training script]"),
    click.option("--ppo-preset", type=click.Choice(["trailtrack", "study"]), default="trailtrack",
                 show_default=True,
                 help="PPO settings: trailtrack's (stable-baselines3), or the study's training "
                      "script's on its own trainer (whole episodes, 4,000 samples per update "
                      "for 80 epochs, a fixed action deviation annealed on the returns, raw "
                      "readings, Omega 5; the instances trained as populations of stacked "
                      "networks; docs/notes/training.md). --ppo changes either."),
    click.option("--ppo", "ppo_settings", multiple=True, callback=_ppo_settings,
                 metavar="KEY=VALUE",
                 help="A PPO hyperparameter (repeat for several): trainer (stable-baselines3 "
                      "or study), learning_rate, final_learning_rate (anneal linearly over the "
                      "episodes to it), n_steps, batch_size (the study's trainer: the samples "
                      "an update waits for), n_epochs, gamma, gae_lambda, clip_range, ent_coef, "
                      "vf_coef, max_grad_norm, log_std_init. [defaults: the preset's]"),
    click.option("--device", default="cpu", show_default=True,
                 help="torch's device for the study's trainer: cpu, cuda or cuda:N."),
    seed_option(help="Seed of instance 0 (instance i: seed + i)."),
    workers_option(),
    ray_option("instances (--out then on a file system every worker sees)"),
    out_option("Folder of the run: one instance-NN folder per instance."),
    restart_option("the run.json and instance folders"),
    progress_option(),
)


@_train_options
def train(agent, field, quantity, reading, instances, episodes, n_envs, protocol, time_limit,
          observation, omega, ppo_preset, ppo_settings, device, seed, workers, ray, out,
          restart, progress) -> None:
    """Train PPO policies (actor and critic 64 x 32) on the unicycle or the fish task; a killed run
    resumes from its checkpoints (the unicycle's to the same episodes and policies as an
    uninterrupted run), finished instances are kept."""
    from trailtrack.train.instances import train_run

    states = train_run(out, instances=instances, workers=workers, progress=progress,
                       agent=agent, flow=field, quantity=quantity, reading=reading,
                       n_envs=n_envs, ppo_preset=ppo_preset, ppo=ppo_settings,
                       protocol=protocol, episodes=episodes,
                       time_limit=time_limit, seed=seed, observation=observation,
                       omega=omega, restart=restart, ray=ray, device=device)
    success = [s["recent_success"] for s in states]
    click.echo(f"trained {len(states)} instances into {out}: success over each one's last "
               f"(up to) 1000 episodes {min(success):.0%} to {max(success):.0%}")


_report_options = compose(
    click.argument("runs", nargs=-1, required=True,
                   type=click.Path(file_okay=False, exists=True, path_type=Path)),
    json_option("Write the report (one run: its keys at the top) here."),
    click.option("--converged", type=click.FloatRange(0, 1), default=0.8,
                 help="Success over an instance's last 1000 episodes that counts as "
                      "converged."),
    click.option("--model", type=click.Choice(MODELS), default="final",
                 help="Which policy of each instance to classify: the final one, or the best "
                      "(best: the checkpoint with the highest success over its last 1000 "
                      "episodes)."),
)


@_report_options
def train_report(runs, json_path, converged, model) -> None:
    """Classify the policies of training runs (one run per sensory cue): a table, and per run
    a figure of learning curves and policy maps (RUN/report.png, or RUN/report-best.png)."""
    from trailtrack.train.report import markdown, report_runs, write

    reports = report_runs(runs, converged, model,
                          on_figure=lambda figure: click.echo(f"wrote {figure}"))
    click.echo(markdown(reports))
    if json_path is not None:
        write(reports, json_path)
        click.echo(f"wrote {json_path}")


@click.argument("runs", nargs=-1, required=True,
                type=click.Path(file_okay=False, exists=True, path_type=Path))
def train_convert(runs) -> None:
    """Store the policies of training runs (or of instance folders) as data: write the .npz
    beside each SB3 .zip that has none (runs trained before policies were kept so). Reads only
    the zips' weights (torch's weights_only loader), never their pickles, so it is safe on a
    run from elsewhere."""
    from trailtrack.train.policy import convert_instance

    written = 0
    for run in runs:
        folders = sorted(p for p in run.glob("instance-*") if p.is_dir()) or [run]
        for folder in folders:
            files = convert_instance(folder)
            written += len(files)
            for path in files:
                click.echo(f"wrote {path}")
    click.echo(f"converted {written} policies" if written else
               "nothing to convert: every policy has its .npz")
