"""``trailtrack render``: an episode of a suite task, rendered offscreen
(:func:`train.policy.render_episode`)."""

from __future__ import annotations

import click

from trailtrack.cli.options import (
    agent_option,
    compose,
    field_option,
    ignored_with,
    offset_option,
    offset_units_option,
    only_with,
    out_option,
    policy_option,
    progress_option,
    quantity_option,
    reading_option,
    rules,
    seed_option,
    sensor_offset,
    strategy_option,
)
from trailtrack.core.constants import RENDER_FORMATS
from trailtrack.flows import QUANTITIES
from trailtrack.swimmer.controllers import RULES

_options = compose(
    agent_option("Body.", old_names=("--domain",)),
    field_option(default="default", old_names=("--task", "--flow"),
                 help="Field (the suite's task): traveling-wave, laminar-plume, "
                      "turbulent-plume, default (the shipped wake), or a catalogued wake such as "
                      "cylinder-re200; the suite's spelling too (traveling_wave, wake, "
                      "cylinder_re200)."),
    strategy_option(RULES, old_names=("--controller",),
                    help="Braitenberg rule driving the body."),
    policy_option("A training instance folder ('trailtrack train'), or a policy in one "
                  "(INSTANCE/best.npz): play it (with the sensors it was trained with) "
                  "instead of a rule."),
    quantity_option(),
    reading_option(help="Sensor reading. [default: transverse; raw in the turbulent plume]"),
    offset_option(help="Sensor offset l, in --offset-units."),
    offset_units_option(),
    click.option("--show", type=click.Choice(QUANTITIES), default="vorticity",
                 help="Quantity painted on the floor (signed vorticity where there is a flow)."),
    click.option("--camera", type=click.Choice(["tracking", "overview"]), default="tracking",
                 help="Camera: following the swimmer, or the whole domain."),
    click.option("--seconds", type=float, default=20.0,
                 help="Simulated time to render, in time units L/U (not periods T)."),
    seed_option(help="Seed of the episode's start."),
    out_option("Output: .mp4, .gif, or .png (the final frame).", folder=False,
               suffixes=RENDER_FORMATS),
    progress_option(),
)

_STATUS = {-1: "still swimming", 0: "reached the source", 1: "left the domain"}


@_options
@rules(ignored_with("policy", ("strategy", "quantity", "reading", "offset", "offset_units"),
                    "which senses and acts as it was trained"),
       only_with("policy", ("trust_pickle",)))
def render(agent, field, strategy, policy, trust_pickle, quantity, reading, offset,
           offset_units, show, camera, seconds, seed, out, progress) -> None:
    """Render a rollout of a Braitenberg swimmer (or a trained policy) in a suite task
    offscreen (MuJoCo, EGL)."""
    from trailtrack.train.policy import render_episode

    offset, offset_units = sensor_offset(offset, offset_units)
    figures = render_episode(agent, field, out, strategy=strategy, policy=policy,
                             quantity=quantity, reading=reading, offset=offset,
                             offset_units=offset_units, show=show, camera=camera,
                             seconds=seconds, seed=seed, progress=progress,
                             trust_pickle=trust_pickle)
    click.echo(f"wrote {out}: {figures['frames']} frames, {figures['render_ms_per_frame']:.0f} "
               f"ms per frame; the swimmer {_STATUS.get(figures['status'], '?')}")
