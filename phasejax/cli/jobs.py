"""`phasejax run`, `validate` and `plot`: batch jobs from YAML files and their figures."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import click

from ._app import CliError, OutputPath, app, writable_dir, writable_file
from ._progress import Bar, quiet_option


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "-"
    minutes, secs = divmod(int(round(seconds)), 60)
    return f"{minutes} min {secs:02d} s" if minutes else f"{secs} s"


def _where(job_file: str, line: str) -> str:
    """`line` of a job file's error, prefixed with the file once (read errors already name it)."""
    return line if line.startswith(f"{Path(job_file)}:") else f"{job_file}: {line}"


def _load(job_file: str):
    from ..config import ConfigError, load_job  # pydantic and yaml: only for the commands that read job files

    try:
        return load_job(job_file)
    except ConfigError as err:
        lines = str(err).splitlines()
        more = f" (and {len(lines) - 1} more: run phasejax validate)" if len(lines) > 1 else ""
        raise CliError(f"{_where(job_file, lines[0])}{more}") from None


@app.command()
@click.argument("job_file", type=click.Path(dir_okay=False))
@click.option("--json", "json_output", is_flag=True, help="Print the resolved job as one JSON object.")
def validate(job_file, json_output):
    """Check a YAML job file without running it; list every mistake."""
    from ..config import ConfigError, load_job

    try:
        job = load_job(job_file)
    except ConfigError as err:
        for line in str(err).splitlines():
            print(f"phasejax: error: {_where(job_file, line)}", file=sys.stderr)
        sys.exit(2)
    if json_output:
        print(json.dumps(job.model_dump(mode="json")))
    else:
        from ..sweeps.cost import describe, estimate

        cost = estimate(job)
        print(f"{job_file}: valid {job.kind} job {job.name!r} ({job.model}); {cost['trajectories']:,} trajectories, "
              f"up to {describe(cost['seconds'])} on a 2-core machine")


@app.command()
@click.argument("job_file", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", type=OutputPath(file_okay=False), default=None,
              help="Output folder (default: the job's output.directory, else results/<name>).")
@click.option("--netcdf", is_flag=True, help="Also export the dataset as NetCDF beside the zarr store.")
@click.option("--no-figures", is_flag=True, help="Do not write the job's figures.")
@click.option("--json", "json_output", is_flag=True, help="Print the run summary as one JSON object.")
@click.option("--yes", is_flag=True, help="Run even a job estimated to take longer than 30 min.")
@click.option("--restart", is_flag=True, help="Remove the job's store if there is one and compute it afresh (a resume "
                                              "is refused when the phasejax version or the model's source changed).")
@quiet_option
def run(job_file, out_dir, netcdf, no_figures, json_output, yes, restart, quiet):
    """Run (or resume) a YAML job: phase diagram or basin map, stored as zarr tile by tile."""
    from ..config import ConfigError

    job = _load(job_file)
    from ..plotting.sweeps import plot_dataset
    from ..sweeps import export_netcdf, run_job
    from ..sweeps.cost import LIMIT_S, describe, estimate

    cost = estimate(job)
    if cost["seconds"] > LIMIT_S and not yes:
        raise CliError(f"{job_file}: this job is estimated to take up to {describe(cost['seconds'])} on a 2-core "
                       f"machine ({cost['trajectories']:,} trajectories x up to {job.mapping.max_time:g} s each; "
                       f"more than {describe(LIMIT_S)}): rerun with --yes to run it anyway, or make the grid, "
                       "initial_conditions.count or mapping.max_time smaller")
    directory = out_dir or Path(job.output.directory or Path("results") / job.name)
    # before any work: a job must not fail after an hour because its folder cannot be written
    writable_dir("--out" if out_dir else "output.directory", directory)
    unit = "cells" if job.kind == "phase_diagram" else "pixels"
    with Bar(f"{job.name}: {unit}", None, quiet=quiet) as bar:
        def progress(done, total, rate, eta):
            info = "" if math.isnan(rate) else f"{rate:,.0f} trajectories/s, ETA {_duration(eta)}"
            bar.update(done, info, total=total)

        try:
            ds, summary = run_job(job, directory, log=bar.log, progress=progress if bar.enabled else None,
                                  restart=restart)
        except ConfigError as err:
            raise CliError(str(err)) from None
    files = []
    if job.output.figures and not no_figures:
        files += [str(p) for p in plot_dataset(ds, directory, stem=job.name)]
    if netcdf or job.output.netcdf:
        files.append(str(export_netcdf(ds, directory / f"{job.name}.nc")))
    summary["files"] = files
    for name in files:
        print(f"wrote {name}", file=sys.stderr)
    if json_output:
        print(json.dumps(summary, default=str))
        return
    rate = summary.get("trajectories_per_s")
    print(f"{job.name}: {summary['dataset']} complete; {summary['tiles_computed_now']} of {summary['tiles']} tiles "
          f"computed now in {summary['wall_s']:.1f} s" + (f" ({rate:,.0f} trajectories/s)" if rate else "")
          + (f", of it the borders {summary['borders_s']:.1f} s" if summary.get("borders_s") is not None else ""))
    if "n_r_cells" in summary:
        print("cells by n_r: " + ", ".join(f"n_r = {k}: {v}" for k, v in summary["n_r_cells"].items())
              + f"; near a boundary: {summary['near_boundary_cells']}")
    if "border_agreement" in summary:
        agreement = summary["border_agreement"]
        print(f"borders: the n_r predicted from the border curves agrees with the certified n_r in "
              f"{agreement['agree']} of {agreement['cells_compared']} cells not near a boundary "
              f"({100 * agreement['fraction']:.1f} %; {100 * agreement['fraction_all_cells']:.1f} % of all cells)")
    if "certified" in summary:
        print("certified attractor slots: " + ", ".join(f"{k} {v}" for k, v in summary["certified"].items())
              + f"; cells whose n_r certification changed: {summary['cells_n_r_changed_by_certification']}")
    if "basin_entropy" in summary:
        print(basin_uncertainty(summary["basin_entropy"], summary["uncertainty_exponent"]))
    print("classes: " + group_classes(summary["classes"]))


def _pm(value, error, digits=3) -> str:
    if value is None:
        return "undefined"
    return f"{value:.{digits}f}" + ("" if error is None else f" ± {error:.{digits}f}")


def basin_uncertainty(entropy: dict, exponent: dict) -> str:
    """A basin map's summary lines for its basin entropy and uncertainty exponent (docs/robustness.md)."""
    size, s_bb, error = entropy["box_size"], entropy["boundary_basin_entropy"], entropy["boundary_basin_entropy_stderr"]
    if s_bb is None:
        verdict = "no box holds two classes"
    elif s_bb - math.log(2) > 2 * (error or 0):
        verdict = "S_bb > log 2: the boundary is fractal"
    elif s_bb > math.log(2):
        verdict = "S_bb > log 2 by less than two standard errors: no conclusion on the boundary"
    else:
        verdict = "S_bb ≤ log 2: no conclusion on the boundary"
    eps = exponent["eps"]
    span = f"ε = {eps[0]}–{eps[-1]} pixels" if len(eps) > 1 else f"ε = {eps[0]} pixel" if eps else "no ε"
    dimension = "" if exponent["alpha"] is None else f"; boundary dimension 2 − α = {2 - exponent['alpha']:.3f}"
    return (f"basin entropy in boxes of {size} × {size} pixels: S_b = "
            f"{_pm(entropy['basin_entropy'], entropy['basin_entropy_stderr'])}, S_bb = "
            f"{_pm(entropy['boundary_basin_entropy'], entropy['boundary_basin_entropy_stderr'])} "
            f"({entropy['n_boundary_boxes']} of {entropy['n_boxes']} boxes on a boundary; {verdict})\n"
            f"uncertainty exponent over {span}: α = {_pm(exponent['alpha'], exponent['alpha_stderr'])}{dimension}")


def figure_beside(dataset: Path) -> Path:
    """The main figure's default path: the dataset's folder, the dataset's name without .zarr or .nc."""
    name = dataset.name
    for suffix in (".zarr", ".nc"):
        if name.endswith(suffix) and len(name) > len(suffix):
            name = name[: -len(suffix)]
            break
    return dataset.parent / f"{name}.png"


def _n_classes(n: int) -> str:
    return f"{n} class" if n == 1 else f"{n} classes"


def group_classes(names, *, max_labels: int = 4) -> str:
    """Class names grouped by kind, in order of first appearance, for one summary line.

    A kind whose classes carry a p:q label lists what follows the kind in each
    name (``1:1``, ``1:1 #2``, ``1:3 +``), at most `max_labels`, then
    ``(+N more)``; quasiperiodic and chaotic classes are counted; a kind with
    no labels is its name alone if it has one class, else counted:
    ``rolling: 1:1, 1:3; chaotic: 12 classes; fixpoint; diverged``.
    """
    from ..sweeps.classes import AttractorClass

    groups: dict[str, list[AttractorClass]] = {}
    for name in names:
        cls = AttractorClass.parse(str(name))
        groups.setdefault(cls.kind, []).append(cls)
    parts = []
    for kind, members in groups.items():
        if kind.is_irregular or not any(c.label for c in members):
            parts.append(kind if len(members) == 1 and not kind.is_irregular
                         else f"{kind}: {_n_classes(len(members))}")
            continue
        shown = ", ".join(c.detail or "(no label)" for c in members[:max_labels])
        more = f" (+{len(members) - max_labels} more)" if len(members) > max_labels else ""
        parts.append(f"{kind}: {shown}{more}")
    return "; ".join(parts) or "none"


@app.command()
@click.argument("dataset", type=click.Path(path_type=Path))
@click.option("--out", type=OutputPath(), default=None,
              help="PNG file for the main figure (others beside it), or a folder "
                   "(default: beside the dataset, named after it).")
def plot(dataset, out):
    """Draw a finished job's figures from its dataset (zarr folder or NetCDF file)."""
    from ..config import ConfigError as _ConfigError
    from ..plotting.sweeps import plot_dataset
    from ..sweeps import open_dataset

    if out is None:
        out = figure_beside(dataset)
    if out.suffix.lower() == ".png":
        writable_file("--out", out)
    elif out.suffix and not out.is_dir():
        raise CliError(f"--out = {str(out)!r} is not allowed: a .png file (the other figures are written beside "
                       "it) or a folder")
    else:
        writable_dir("--out", out)
    try:
        ds = open_dataset(dataset)
    except _ConfigError as err:
        raise CliError(str(err)) from None
    for path in plot_dataset(ds, out):
        print(f"wrote {path}", file=sys.stderr)
