"""``trailtrack wake``: list, generate, remove, pack, inspect, draw, validate and import
gridded, time-periodic wakes, and recompute their odor (:mod:`flows.catalogue`,
:mod:`flows.gridded`, :mod:`flows.importers`, :mod:`flows.cfd.scalar`,
:mod:`flows.cfd.validate`)."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import click

from trailtrack.cli.options import _floats, compose, output_path
from trailtrack.core.compiled import cache_root
from trailtrack.core.validation import ParameterError
from trailtrack.flows.catalogue import (
    CATALOGUE,
    DEFAULT_WAKE,
    SHIPPED,
    cache_dir,
    cache_entries,
    cached_path,
    generate_wake,
    is_available,
    open_wake,
    remove_wake,
)
from trailtrack.flows.cfd.options import SOLVERS
from trailtrack.flows.gridded import GriddedWake
from trailtrack.flows.volume import GriddedVolume


def wake() -> None:
    """Vortical wakes: list, generate, inspect, draw and import gridded, time-periodic wakes."""


def wake_list() -> None:
    """The named wakes, whether each is shipped or generated already, and every entry of the
    cache with its size, age and the command that made it."""
    click.echo(f"{'default':26s} shipped   {DEFAULT_WAKE}")
    for name, recipe in CATALOGUE.items():
        path = cached_path(name)
        state = "cached  " if path.exists() else "shipped " if name in SHIPPED else "not yet "
        click.echo(f"{name:26s} {state}  {recipe.description}"
                   + ("" if path.exists() or name in SHIPPED else
                      f" (about {recipe.minutes} min of CFD)"))
    entries = cache_entries()
    click.echo(f"\nwakes in the cache: {cache_dir()}" + ("" if entries else " (none yet)"))
    for entry in entries:
        click.echo(f"{entry.path.stem:40s} {entry.size_bytes / 1e6:7.1f} MB  "
                   f"{entry.age_days:6.1f} days  {entry.command}")
    kernels = [p for p in (cache_root() / "kernels").rglob("*") if p.is_file()]
    click.echo(f"compiled kernels: {len(kernels)} files, "
               f"{sum(p.stat().st_size for p in kernels) / 1e6:.1f} MB in "
               f"{cache_root() / 'kernels'} (made on first use; safe to delete)")


def _box(ctx, param, value: str | None) -> tuple[float, ...] | None:
    """``--box X0,X1,Y0,Y1``: four numbers, or a one-line error saying so."""
    if value is None:
        return None
    box = _floats(ctx, param, value)
    if len(box) != 4:
        raise click.BadParameter(f"needs four numbers X0,X1,Y0,Y1 (got {value!r}); write "
                                 "--box=-24,8,-8,8 when it starts with a minus")
    return box


@compose(
    click.argument("name", type=click.Choice(list(CATALOGUE))),
    click.option("--out", type=click.Path(),
                 callback=output_path((".npz",)), default=None,
                 help="Write the wake here. [default: its cache entry, where NAME (with the "
                      "same options) then loads from]"),
    click.option("--cells-per-length", type=click.IntRange(4), default=None,
                 help="Lattice cells per body length L. [default: the recipe's: 20 for the "
                      "cylinder, 50 for the foil; another value gets its own cache entry]"),
    click.option("--processes", type=click.IntRange(1), default=1, show_default=True,
                 help="MPI processes to run the lattice on: pylbm splits it among them "
                      "(mpiexec of the [cfd] extra's MPICH); the same frames to rounding."),
    click.option("--solver", type=click.Choice(SOLVERS), default="pylbm", show_default=True,
                 help="The lattice-Boltzmann solver: pylbm (the recipes'), or XLB, the second, "
                      "independent one (the [xlb] extra; the cylinder; no odor; its own cache "
                      "entry)."),
    click.option("--box", callback=_box, default=None, metavar="X0,X1,Y0,Y1",
                 help="The stored region, in L (the stream runs toward -x; the lattice adds "
                      "its sponges around it). [default: the recipe's, -24,8,-8,8; another "
                      "gets its own cache entry]"),
    click.option("--mach", type=click.FloatRange(0.0, 0.3, min_open=True), default=None,
                 help="The lattice Mach number (a weakly compressible lattice: at most 0.3). "
                      "[default: the recipe's, 0.05]"),
    click.option("--transient", type=click.FloatRange(0.0, min_open=True), default=None,
                 help="L/U simulated before the frames. [default: the recipe's]"),
    click.option("--frames-per-period", type=click.IntRange(1), default=None,
                 help="Frames stored per period. [default: the recipe's, 40]"),
)
def wake_generate(name: str, out: Path | None, cells_per_length: int | None,
                  processes: int, solver: str, box: tuple[float, ...] | None,
                  mach: float | None, transient: float | None,
                  frames_per_period: int | None) -> None:
    """Compute the named wake with a lattice-Boltzmann solver (pylbm, or XLB) and store it."""
    given = {"cells_per_length": cells_per_length, "box": box, "mach": mach,
             "transient": transient, "frames_per_period": frames_per_period}
    overrides = {k: v for k, v in given.items() if v is not None}
    if solver != "pylbm":
        if processes > 1:
            raise ParameterError(f"--processes {processes} runs pylbm under MPI; the {solver} "
                                 "solver runs on one process (leave --processes out)")
        overrides["solver"] = solver
    start = time.perf_counter()
    if out is None:
        target = cached_path(name, **overrides)
        if target.exists():
            raise ParameterError(f"{target} holds this wake already; `trailtrack wake remove "
                                 f"{target.stem}` first to generate it again")
        path = generate_wake(name, processes=processes, **overrides)
        three_d = CATALOGUE[name].dimensions == 3
        result = GriddedVolume.load(path) if three_d else GriddedWake.load(path)
    else:
        target = out
        result = CATALOGUE[name].generate(processes=processes, **overrides)
        result.save(target)
    meta = result.metadata
    if CATALOGUE[name].dimensions == 3:
        check = meta["validation"]
        click.echo(f"wrote {target} in {time.perf_counter() - start:.0f} s: St = "
                   f"{meta['strouhal']:.3f} (the wake's {check['wake_strouhal']:.3f}), "
                   f"wavelength {result.wavelength:.3f} L, mean thrust coefficient "
                   f"{check['forces']['thrust_coefficient_mean']:+.4f} (docs/validation.md)")
        return
    forces = meta.get("forces") or {}
    drag = forces.get("drag_coefficient_mean")
    click.echo(f"wrote {target} in {time.perf_counter() - start:.0f} s: St = "
               f"{meta.get('strouhal', float('nan')):.3f}, wavelength {result.wavelength:.3f} L"
               + ("" if drag is None else f", mean C_D {drag:.3f}, C_L amplitude "
                  f"{forces['lift_coefficient_amplitude']:.3f}")
               + f" (`trailtrack wake validate {target}` sets it beside published values)")


@compose(click.argument("entry"))
def wake_remove(entry: str) -> None:
    """Delete the cache entry ENTRY (as `trailtrack wake list` names it)."""
    path = remove_wake(entry)
    click.echo(f"removed {path}")


@compose(
    click.argument("name"),
    click.option("--out", type=click.Path(),
                 callback=output_path((".npz",)), required=True,
                 help="Wake file (.npz) to write."),
    click.option("--box", type=float, nargs=4, default=None,
                 help="Keep the grid inside xmin xmax ymin ymax, in L. [default: all of it]"),
    click.option("--stride", type=click.IntRange(1), default=1,
                 help="Keep every STRIDE-th grid point along x and y."),
    click.option("--precision", type=click.Choice(["float32", "int16"]), default="float32",
                 help="Storage of the fields: float32, or int16 spanning each field's range."),
)
def wake_pack(name: str, out: Path, box, stride: int, precision: str) -> None:
    """Crop, thin and compress the wake NAME into a smaller file (as the shipped default)."""
    source = open_wake(name)
    packed = source.cropped(box or source.bounds.as_tuple(), stride)
    box_text = " ".join(f"{v:g}" for v in box) if box else ""
    packed.metadata["pack_command"] = (
        f"trailtrack wake pack {name} --out {out.name} --stride {stride} --precision {precision}"
        + (f" --box {box_text}" if box else ""))
    packed.save(out, precision=precision)
    click.echo(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB): {packed.x.size} x "
               f"{packed.y.size} x {packed.t.size}, {precision}")


@compose(
    click.argument("name"),
    click.option("--peclet", type=click.FloatRange(0.0, min_open=True), required=True,
                 help="Peclet number U L / D of the odor (the study's code loads 100, its "
                      "text says 1e4)."),
    click.option("--out", type=click.Path(),
                 callback=output_path((".npz",)), required=True,
                 help="Wake file (.npz) to write: NAME's frames with the new odor."),
    click.option("--refine", type=click.IntRange(1), default=1,
                 help="Solve and store on a grid this many times finer (the velocity's "
                      "samples are unchanged; the file grows by its square)."),
    click.option("--spinup", type=click.IntRange(1), default=None,
                 help="Cycles run before the stored one. [default: the free stream crosses "
                      "the grid twice]"),
)
def wake_odor(name: str, peclet: float, out: Path, refine: int, spinup: int | None) -> None:
    """Recompute the odor of the wake NAME at Peclet number PECLET, carried by its stored
    frames with a monotone finite-volume scheme (docs/science.md section 1.5)."""
    from trailtrack.flows.cfd.scalar import carry_odor

    start = time.perf_counter()
    result = carry_odor(open_wake(name), peclet, refine=refine, spinup=spinup)
    result.metadata["odor_command"] = (f"trailtrack wake odor {name} --peclet {peclet:g} "
                                       f"--out {out.name} --refine {refine}"
                                       + (f" --spinup {spinup}" if spinup else ""))
    result.save(out)
    scalar = result.metadata["odor_scalar"]
    click.echo(f"wrote {out} in {time.perf_counter() - start:.0f} s: Pe {peclet:g}, "
               f"{scalar['spinup_cycles']} cycles of spin-up, {scalar['steps_per_frame']} steps "
               f"per frame, cell Peclet number {scalar['cell_peclet']:.3g}, periodicity error "
               f"{scalar['periodicity_error']:.2%}")


@compose(
    click.argument("name"),
    click.option("--json", "as_json", is_flag=True, help="Print the metadata as JSON."),
)
def wake_info(name: str, as_json: bool) -> None:
    """Metadata of the wake NAME (default, a named wake or a file): source, Re, strouhal,
    wavelength, grid, solver and the command that made it; for a named wake not generated
    yet, its recipe (nothing is generated)."""
    if name in CATALOGUE and not is_available(name):
        info = {"generated": False, **CATALOGUE[name].describe()}
    elif name in CATALOGUE and CATALOGUE[name].dimensions == 3:
        info = GriddedVolume.load(cached_path(name)).parameters()
    else:
        info = open_wake(name).parameters()
    info = _json_ready(info)
    if as_json:
        click.echo(json.dumps(info, indent=2, allow_nan=False))
        return
    for key, value in info.items():
        click.echo(f"{key:16s} {json.dumps(_summarised(value), allow_nan=False)}")


def _summarised(value):
    """``value`` with its long time series (the force record's, the probe's) replaced by how
    many samples they hold: ``--json`` prints them whole."""
    if isinstance(value, dict):
        return {k: f"{len(v)} samples (--json prints them)" if isinstance(v, list)
                and len(v) > 50 else _summarised(v) for k, v in value.items()}
    return value


@compose(
    click.argument("names", nargs=-1),
    click.option("--all", "every", is_flag=True,
                 help="Every catalogued wake that loads without generating (generated "
                      "already, or shipped); the others are listed as not generated."),
    click.option("--json", "json_out", type=click.Path(), callback=output_path((".json",)),
                 default=None, help="Write the validation here as JSON (one wake: its "
                                    "record; several: {\"wakes\": [...]})."),
    click.option("--markdown", "markdown_out", type=click.Path(exists=True, dir_okay=False),
                 default=None, help="Write the tables into this markdown file, between its "
                                    "validation-table markers (docs/validation.md)."),
)
def wake_validate(names: tuple[str, ...], every: bool, json_out: Path | None,
                  markdown_out: str | None) -> None:
    """Set the wakes NAMES (named wakes or files) beside the published two-dimensional flow:
    Strouhal number, drag, lift, recirculation length and centreline deficit of a cylinder;
    thrust and wake type of a foil (docs/validation.md)."""
    from trailtrack.flows.cfd.validate import markdown, update_document, validate

    if every == bool(names):
        raise ParameterError("give wake names (or files) or --all, not both and not neither")
    flat = [n for n, recipe in CATALOGUE.items() if recipe.dimensions == 2]
    solid = sorted(set(names) - set(flat) & set(CATALOGUE))
    if solid:
        raise ParameterError(f"{', '.join(solid)} is a 3D wake, validated on its own terms in "
                             "its metadata (`trailtrack wake info NAME`, docs/validation.md)")
    chosen = flat if every else list(names)
    skipped = [n for n in chosen if every and not is_available(n)]
    results = []
    for name in chosen:
        if name in skipped:
            continue
        field = open_wake(name, generate=False)
        # a file by the entry its generation would have in the cache, where it records one
        shown = name if name in CATALOGUE or name in SHIPPED else str(
            field.metadata.get("cache_entry", Path(name).stem))
        recipe = CATALOGUE.get(str(field.metadata.get("name", shown)))
        results.append(validate(field, shown, recipe.description if recipe else None))
    for result in results:
        click.echo(f"{result['wake']}: {result['source']}, Re {result['reynolds']:g}, "
                   f"{result['cells_per_length']} cells per L ({result['solver']})")
        for key, entry in result["quantities"].items():
            value = entry["value"]
            shown = (value if isinstance(value, str) else "-" if value is None
                     else f"{value:.4g}")
            line = f"  {key:28s} {shown!s:>12s}"
            if entry.get("published") is not None:
                verdict = {True: "within", False: "OUTSIDE", None: "-"}[entry["within_tolerance"]]
                line += (f"   published {entry['published']:.4g} ({verdict} "
                         f"{100 * entry['tolerance']:.0f} %): {entry['source']}")
            elif entry.get("note"):
                line += f"   {entry['note']}"
            click.echo(line)
    if skipped:
        click.echo("not generated (trailtrack wake generate NAME): " + ", ".join(skipped))
    if json_out is not None:
        record = results[0] if len(results) == 1 and not every else {
            "wakes": results, "not_generated": skipped}
        json_out.write_text(json.dumps(_json_ready(record), indent=1, allow_nan=False))
        click.echo(f"wrote {json_out}")
    if markdown_out is not None:
        document = Path(markdown_out)
        document.write_text(update_document(document.read_text(), markdown(results)))
        click.echo(f"wrote the tables into {document}")


def _json_ready(value):
    """``value`` with every NaN or infinite number (a generator's unmeasured phase speed, a
    period never found) as null: JSON has no NaN, and ``wake info`` prints JSON."""
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


@compose(
    click.argument("name"),
    click.option("--out", type=click.Path(),
                 callback=output_path((".png",)), required=True,
                 help="PNG to draw to."),
    click.option("--time", "phase", type=float, default=0.0,
                 help="Time of the frame, in periods T."),
)
def wake_show(name: str, out: Path, phase: float) -> None:
    """Draw vorticity, speed, pressure and odor of the wake NAME at one time, each with its
    signal along the line through the source beneath it."""
    from trailtrack.tasks.plots import plot_wake_frame

    field = open_wake(name)
    plot_wake_frame(field, phase * field.period, out, title=f"{name} at t = {phase:g} T")
    click.echo(f"wrote {out}")


_import_options = compose(
    click.argument("files", nargs=-1, required=True,
                   type=click.Path(exists=True, dir_okay=False)),
    click.option("--out", type=click.Path(),
                 callback=output_path((".npz",)), required=True,
                 help="Wake file (.npz) to write."),
    click.option("--cycle", type=float, required=True,
                 help="Time the frames span before they repeat (frames evenly spaced over it), "
                      "in the data's time units scaled to L/U."),
    click.option("--period", type=float, default=None,
                 help="Shedding period T, if the cycle holds several, in the units of --cycle. "
                      "[default: the cycle]"),
    click.option("--spacing", type=float, default=0.1, help="Grid spacing, in L."),
    click.option("--box", type=float, nargs=4, default=None,
                 help="Grid box xmin xmax ymin ymax, in L, in the frame of docs/science.md "
                      "section 1.1 (stream toward -x). [default: the data's bounding box]"),
    click.option("--velocity", default="U:0,U:1",
                 help="Point data of the velocity components, as name or name:component, "
                      "comma-separated."),
    click.option("--pressure", default="p", help="Point data of the pressure ('' if none)."),
    click.option("--vorticity", default="", show_default="computed from the velocity",
                 help="Point data of the vorticity."),
    click.option("--odor", default="", help="Point data of a passive scalar ('' if none)."),
    click.option("--flip-x", is_flag=True,
                 help="Mirror x (the data's stream runs toward +x; the frame's toward -x)."),
    click.option("--trailing-edge", type=float, nargs=2, default=(0.0, 0.0),
                 help="Source trailing edge x y, in L, in that frame (the swimmers' goal)."),
    click.option("--wavelength", type=float, default=None,
                 help="Wake wavelength, in L. [default: measured from v along y = "
                      "trailing-edge y]"),
)


@_import_options
def wake_import(files, out, cycle, period, spacing, box, velocity, pressure, vorticity, odor,
                flip_x, trailing_edge, wavelength) -> None:
    """Import CFD frames (VTK, VTU, XDMF, anything meshio reads; one file per frame, in time
    order) onto a regular grid as a wake file."""
    from trailtrack.flows.importers import import_meshio

    components = tuple(part.strip() for part in velocity.split(","))
    if len(components) != 2 or not all(components):
        raise ParameterError(f"--velocity must be two point-data names, each NAME or "
                             f"NAME:COMPONENT, joined by one comma, such as U:0,U:1 (got "
                             f"{velocity!r})")
    result = import_meshio(list(files), cycle, spacing=spacing, box=box, velocity=components,
                           pressure=pressure or None, vorticity=vorticity or None,
                           odor=odor or None, flip_x=flip_x, period=period,
                           wavelength=wavelength, trailing_edge=trailing_edge)
    result.save(out)
    click.echo(f"wrote {out}: {result.t.size} frames on a {result.x.size} x {result.y.size} grid, "
               f"wavelength {result.wavelength:.3g} L")


COMMANDS = {"list": wake_list, "generate": wake_generate, "remove": wake_remove,
            "pack": wake_pack, "odor": wake_odor, "info": wake_info, "show": wake_show,
            "import": wake_import, "validate": wake_validate}
"""The subcommands of ``trailtrack wake``, by name."""
