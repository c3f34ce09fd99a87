"""``trailtrack design``: a body's sensor placement off a sweep's map
(:func:`analysis.design.design`), or the fish's controller design
(:func:`analysis.fish_design.fish_design`)."""

from __future__ import annotations

import time
from pathlib import Path

import click

from trailtrack.cli.options import (
    _floats,
    _names,
    agent_option,
    belongs_to,
    compose,
    exclusive,
    field_option,
    json_option,
    needs,
    out_option,
    plot_option,
    progress_option,
    quantity_option,
    ray_option,
    restart_option,
    rules,
    seed_option,
    strategy_option,
    time_limit_option,
    together,
    workers_option,
)
from trailtrack.swimmer.controllers import RULES

_OPTIONS_OF = {
    "unicycle": ("length", "speed", "turn_radius", "delay", "sensor_offset", "target",
                 "sweep_path", "show_organisms", "json_path", "plot_path"),
    "fish": ("field", "quantity", "gains", "amplitudes", "frequencies", "offsets", "trials",
             "time_limit", "model", "sensor_site", "joints", "seed", "workers", "ray", "out",
             "restart"),
}
"""The options of each agent's design; the other agent's are refused."""

_options = compose(
    agent_option("unicycle: place the sensor of a body (length, speed, turning radius) off a "
                 "sweep's map; fish: sweep the articulated swimmer's controller (turning gain, "
                 "gait amplitude and frequency, sensor offset) and recommend the best."),
    click.option("--length", type=float, default=None, help="Body length L (any length unit)."),
    click.option("--speed", type=float, default=None,
                 help="Swimming speed V (the same length unit per second)."),
    click.option("--turn-radius", type=float, default=None,
                 help="Minimum turning radius (the same length unit)."),
    click.option("--delay", type=float, default=None,
                 help="Sense-to-response delay tau, in seconds: a sensor at l = -V tau."),
    click.option("--sensor-offset", type=float, default=None,
                 help="Or the sensor's position from the body's centre (ahead positive), in "
                      "the length unit. [default: the centre, no delay]"),
    strategy_option(RULES,
                    help="The rule whose figures come first (unicycle), or the rule designed "
                         "(fish)."),
    click.option("--target", type=click.FloatRange(0, 1), default=0.95,
                 help="Success rate the recommended offsets must reach."),
    click.option("--sweep", "sweep_path",
                 type=click.Path(dir_okay=False, exists=True, path_type=Path), default=None,
                 help="A sweep.json of 'trailtrack sweep' to read the map from. [default: the "
                      "shipped sweep of the training wake]"),
    click.option("--organisms", "show_organisms", is_flag=True,
                 help="Print the prediction for every animal and robot of docs/science.md "
                      "section 3.6."),
    json_option("Write the recommendation here as JSON."),
    plot_option("Draw the success map with every organism and robot (PNG)."),
    field_option(default="traveling-wave",
                 help="Fish: field to design in, as for 'trailtrack evaluate --field' (a wake "
                      "such as 'default' too)."),
    quantity_option(help="Fish: sensed quantity (transverse reading). [default: speed; odor in "
                         "the plumes]"),
    click.option("--gains", default="0.4,0.8,1.2", callback=_floats,
                 help="Fish: turning gains K, the joints' bias in rad (list, or "
                      "start:stop:count)."),
    click.option("--amplitudes", default="0.3,0.5", callback=_floats,
                 help="Fish: gait amplitudes, in rad."),
    click.option("--frequencies", default="1,2", callback=_floats,
                 help="Fish: gait frequencies, in beats per time unit L/U."),
    click.option("--offsets", default="-0.25,0,0.25", callback=_floats,
                 help="Fish: sensor offsets l from the body's centre (negative: behind), in L."),
    click.option("--trials", type=click.IntRange(1), default=200,
                 help="Fish: protocol trials per cell, drawn at random (seeded by --seed)."),
    time_limit_option(default=100.0, help="Fish: time limit per trial, in periods T."),
    click.option("--model", type=click.Path(dir_okay=False, exists=True, path_type=Path),
                 default=None,
                 help="Fish: your own MJCF model of a multi-link swimmer (see "
                      "models/four_link_swimmer.xml for what it must provide). [default: the "
                      "three-link fish]"),
    click.option("--sensor-site", default=None, help="Fish, with --model: the sensor's site."),
    click.option("--joints", default=None, callback=_names,
                 help="Fish, with --model: the joints the gait drives, head to tail, "
                      "comma-separated."),
    seed_option(help="Fish: seed of the trial subset."),
    workers_option(),
    ray_option("fish's cells"),
    out_option("Fish: folder for fish-design.json (resumed from) and fish-design.png.",
               required=False),
    restart_option("fish-design.json"),
    progress_option(),
)


@_options
@rules(belongs_to("agent", _OPTIONS_OF), together("length", "speed", "turn_radius"),
       exclusive("delay", "sensor_offset"),
       needs("agent", "fish", "out", "the folder for fish-design.json and fish-design.png"))
def design(agent, length, speed, turn_radius, delay, sensor_offset, strategy, target,
           sweep_path, show_organisms, json_path, plot_path, field, quantity, gains,
           amplitudes, frequencies, offsets, trials, time_limit, model, sensor_site, joints,
           seed, workers, ray, out, restart, progress) -> None:
    """Unicycle: predict a swimmer's success from its length, speed, turning radius and delay
    (or sensor position), and recommend the sensor offsets that reach the target success.
    Fish: success and swimming speed over the articulated swimmer's turning gain, gait and
    sensor offset, a table and heatmaps, and the settings that track best; resumes."""
    if agent == "fish":
        _design_fish(field, quantity, strategy, gains, amplitudes, frequencies, offsets,
                     trials, time_limit, model, sensor_site, joints, seed, workers, ray,
                     out, restart, progress)
        return
    from trailtrack.analysis.design import Body, organisms_markdown
    from trailtrack.analysis.design import design as study
    from trailtrack.core.records import write_json

    body = None if length is None else Body(length, speed, turn_radius, delay=delay,
                                            offset=sensor_offset)
    result = study(body, sweep=sweep_path, strategy=strategy, target=target,
                   table=show_organisms, plot=plot_path)
    if body is not None:
        _print_design(result["advice"], body)
        if json_path is not None:
            write_json(json_path, result["advice"])
            click.echo(f"wrote {json_path}")
    if show_organisms:
        click.echo("\n" + organisms_markdown(result["organisms"]))
    if plot_path is not None:
        click.echo(f"wrote {plot_path}")


def _design_fish(field, quantity, strategy, gains, amplitudes, frequencies, offsets, trials,
                 time_limit, model, sensor_site, joints, seed, workers, ray, out, restart,
                 progress) -> None:
    """``trailtrack design --agent fish``: the controller design study, its table, heatmaps
    and recommendation."""
    from trailtrack.analysis import fish_design as study
    from trailtrack.analysis.cells import study_in_folder
    from trailtrack.swimmer.agent import default_quantity

    quantity = quantity or default_quantity(field)
    start = time.perf_counter()
    record = study_in_folder(study.fish_design, study.plot, out, "fish-design",
                             restart=restart, flow=field,
                             gains=gains, amplitudes=amplitudes, frequencies=frequencies,
                             offsets=offsets, strategy=strategy, quantity=quantity,
                             trials=trials, time_limit=time_limit, model=model,
                             sensor_site=sensor_site, joints=joints, seed=seed,
                             workers=workers, ray=ray, progress=progress)
    wall = time.perf_counter() - start
    p, best = record["parameters"], record["recommended"]
    click.echo(f"\n{p['swimmer']['body']}, {strategy} rule on {p['reading']} {quantity} in "
               f"{field}: {p['trials']} trials per cell, limit {p['time_limit_periods']:g} T\n")
    click.echo(study.markdown(record))
    click.echo(f"\nrecommended: K = {best['gain']:g}, gait amplitude {best['amplitude']:g} rad at "
               f"{best['frequency']:g} beats per time unit, sensor at l = {best['offset_L']:+g} L"
               f": success {100 * best['success_rate']:.1f} %, mean speed "
               f"{best['mean_speed']:.3f} L/U")
    steps = sum(c["agent_steps"] for c in record["cells"])
    click.echo(f"wrote {out / 'fish-design.json'} and {out / 'fish-design.png'}: "
               f"{len(record['cells'])} cells, {steps:,} agent-steps, this run {wall:.0f} s")


def _print_design(advice: dict, body) -> None:
    s = advice["sweep"]
    where = ("its sensor's position" if body.offset is not None else
             f"a delay of {body.delay:g} s" if body.delay else "the centre, no delay")
    click.echo(f"body: r/L = {advice['radius']:.3g}, sensor at l/L = {advice['offset_L']:+.3f} "
               f"({where})")
    click.echo(f"map: {s['quantity']} {s['reading']} in {s['flow']}, {s['trials']} trials per "
               f"cell, V = {s['speed']:g} U; l/L in [{s['offsets_L'][0]:.2f}, "
               f"{s['offsets_L'][1]:.2f}], r/L in [{s['radii'][0]:.3g}, {s['radii'][1]:.3g}]")
    for name, figures in sorted(advice["by_strategy"].items(),
                                key=lambda item: item[0] != advice["strategy"]):
        rate = figures["predicted_success"]
        best = figures["recommended_offset_range"]
        click.echo(f"\n{name}: predicted success "
                   + ("outside the map" if rate is None else f"{100 * rate:.1f} %"))
        if best is None:
            click.echo(f"  no offset reaches {advice['target']:.0%} at this turning radius")
            continue
        lo, hi = best
        click.echo(f"  offsets with >= {advice['target']:.0%} success: l/L in [{lo:+.3f}, "
                   f"{hi:+.3f}] (a sensor {lo * body.length:+.3g} to {hi * body.length:+.3g} "
                   "from the centre, in the length unit of --length)")
        if lo < 0:
            tau = [-x * body.length / body.speed for x in (min(hi, 0.0), lo)]
            click.echo(f"  behind the centre that is a delay of {tau[0]:.3g} to {tau[1]:.3g} s")
        others = [r for r in figures["offset_ranges"] if r != best]
        if others:
            click.echo("  also: " + ", ".join(f"[{a:+.3f}, {b:+.3f}]" for a, b in others))
