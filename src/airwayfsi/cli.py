"""Command-line interface: a thin shell over the public API.

``airwayfsi run``, ``sweep``, ``fluid``, ``study``, ``pcrit``, ``surgery``, ``reproduce``,
``init``, ``compile``. Exit status: 0 done;
2 bad input, or an output path that may not be written (nothing is written); 3 a failed solve,
or a sweep/study in which no point converged; 4 a sweep/study in which some points failed (all
results written). Every result directory is checked before any computation and written
atomically (:mod:`airwayfsi.io.safe`).
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any, Literal

import typer
from pydantic import ValidationError
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.text import Text

from ._version import __version__
from .config import (
    Config,
    FluidConfig,
    config_from_dict,
    example_toml,
    load_config,
    with_overrides,
)
from .errors import PARTIAL_EXIT_CODE, AirwayFSIError, CouplingError, InputError

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Quasi-static airflow / soft-tissue interaction (hypopnea) simulations.")
# markup off: file names and messages are printed as they are ("[...]" included)
err_console = Console(stderr=True, soft_wrap=True, markup=False, highlight=False)
console = Console(soft_wrap=True, markup=False, highlight=False)


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(__version__)
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[bool, typer.Option(
        "--version", callback=_version_callback, is_eager=True,
        help="Print the package version and exit.")] = False,
) -> None:
    """Quasi-static airflow / soft-tissue interaction (hypopnea) simulations.

    Exit status: 0 done (every point converged); 2 bad input or an output path that may not be
    written (nothing written); 3 a solve that failed, or a sweep/study in which no point
    converged; 4 a sweep/study in which some points failed (all results written).
    """


def _fail(message: str, code: int = 2) -> None:
    err_console.print(Text("error: ", style="bold red") + Text(message))
    raise typer.Exit(code)


@contextmanager
def _guard() -> Iterator[None]:
    """Errors airwayfsi raises on purpose become their exit status and a message."""
    try:
        yield
    except AirwayFSIError as err:
        prefix = f"{err.outcome}: " if isinstance(err, CouplingError) else ""
        _fail(prefix + str(err), code=err.exit_code)
    except MemoryError:
        _fail("out of memory: the mesh is too fine for this machine (coarsen mesh.size_min_m / "
              "mesh.size_max_m)", code=3)


def _parse_sets(sets: list[str] | None) -> dict[str, Any]:
    import tomllib

    out: dict[str, Any] = {}
    for item in sets or []:
        key, sep, raw = item.partition("=")
        if not sep or "." not in key:
            _fail(f"--set expects section.key=value, got {item!r}")
        try:
            out[key.strip()] = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = raw
    return out


def _load(config: Path, sets: list[str] | None, extra: dict[str, Any] | None = None) -> Config:
    with _guard():
        cfg = load_config(config)
        overrides = {**_parse_sets(sets), **(extra or {})}
        return with_overrides(cfg, overrides) if overrides else cfg
    raise AssertionError  # unreachable: _guard exits


def _check_out(out: Path, inputs: list[Path], force: bool) -> None:
    """Refuse (exit 2) an output path that may not be written, before any computation."""
    from .io import check_output_directory

    with _guard():
        check_output_directory(out, inputs, force)


def _warn(report: dict[str, Any]) -> None:
    for message in report.get("warnings", []):
        err_console.print(Text("warning: ", style="bold yellow") + Text(str(message)))


def _partial_exit(ok: int, total: int) -> None:
    """Exit 4 when some points failed, 3 when none converged (results are written)."""
    if ok == 0 and total > 0:
        raise typer.Exit(3)
    if ok < total:
        raise typer.Exit(PARTIAL_EXIT_CODE)


SetOption = Annotated[list[str] | None, typer.Option(
    "--set", help="Override a parameter, e.g. --set material.youngs_modulus_Pa=5e4 (repeatable).")]
OutOption = Annotated[Path, typer.Option(
    "--out", "-o", help="Result directory: new, empty, or an earlier airwayfsi result (replaced).")]
ForceOption = Annotated[bool, typer.Option(
    "--force", help="Replace OUT even if airwayfsi did not write it (never an input's "
    "directory).")]


@app.command()
def run(
    config: Annotated[Path, typer.Argument(help="Case file (TOML).")],
    out: OutOption = Path("results/run"),
    set_: SetOption = None,
    dp: Annotated[float | None, typer.Option("--dp", help="Pressure drop Δp (Pa).")] = None,
    force: ForceOption = False,
) -> None:
    """One coupled steady state: summary.json, profile.csv, solid.vtu and figures in OUT."""
    from .cases import build_case
    from .io import write_run

    cfg = _load(config, set_, {"fluid.pressure_drop_Pa": dp} if dp is not None else None)
    _check_out(out, [config], force)
    with _guard():
        with console.status("meshing, assembling and factorising the solid"):
            case = build_case(cfg)
        t0 = time.perf_counter()
        sol = case.solve()
        t_solve = time.perf_counter() - t0
        state = case.solid_state(sol)
        report = case.run_summary(sol, state)
        write_run(out, sol, cfg, case.solid, state, {
            "timing_s": {**case.setup_seconds, "coupled_solve": t_solve},
            "mesh": {"vertices": int(case.mesh.nvertices), "elements": int(case.mesh.nelements),
                     "dofs": int(case.solid.ndofs)}, **report},
            files=case.files(sol, state), inputs=[config], force=force,
            station_points_m=case.station_points_m())
    _warn(report)
    console.print(
        f"Δp = {sol.pressure_drop_Pa:g} Pa: converged in {sol.iterations} iterations; "
        f"h_c {sol.constriction_height_rest_m * 1e3:.4f} → {sol.constriction_height_m * 1e3:.6f} "
        f"mm (ratio {sol.constriction_height_m / sol.constriction_height_rest_m:.6f}); "
        f"φ = {sol.fluid.flow_rate_m3_s * 1e3:.5g} L/s (rigid "
        f"{sol.rigid.flow_rate_m3_s * 1e3:.5g} L/s)")
    if sol.closed and sol.contact is not None:
        n = int(sol.contact.active.sum())
        console.print(f"closed: the wall touches the opposite wall at {n} station"
                      f"{'' if n == 1 else 's'} over {sol.contact.contact_length_m * 1e3:.4g} "
                      "mm; no flow")
    console.print(f"results written to {out}")


@app.command()
def sweep(
    config: Annotated[Path, typer.Argument(help="Case file (TOML).")],
    out: OutOption = Path("results/sweep"),
    set_: SetOption = None,
    dp_min: Annotated[float | None, typer.Option(help="First Δp (Pa).")] = None,
    dp_max: Annotated[float | None, typer.Option(help="Last Δp (Pa).")] = None,
    points: Annotated[int | None, typer.Option(help="Number of Δp values.")] = None,
    continuation: Annotated[int, typer.Option(
        help="Then follow the branch from the last converged point for this many "
        "pseudo-arclength steps (through folds): branch.csv and the folds in summary.json.")]
    = 0,
    force: ForceOption = False,
) -> None:
    """The case over a range of Δp (the config's study section), rigid and deformable walls.

    Exits with 4 if some points failed, 3 if none converged (the results are written).
    """
    from .cases import build_case
    from .coupling import pressure_range
    from .io import write_sweep

    extra: dict[str, Any] = {}
    if dp_min is not None:
        extra["study.pressure_drop_min_Pa"] = dp_min
    if dp_max is not None:
        extra["study.pressure_drop_max_Pa"] = dp_max
    if points is not None:
        extra["study.points"] = points
    cfg = _load(config, set_, extra)
    if continuation > 0 and cfg.material.model != "linear":
        _fail(f"--continuation needs the wall's Jacobian, which material.model = "
              f"{cfg.material.model!r} does not give; the sweep starts each point from the "
              "last (use material.model = 'linear' for continuation)")
    _check_out(out, [config], force)
    st = cfg.study
    dps = pressure_range(st.pressure_drop_min_Pa, st.pressure_drop_max_Pa, st.points)
    with _guard(), console.status("meshing, assembling and factorising the solid"):
        case = build_case(cfg)
        case.prepare_sweep(len(dps))
    t0 = time.perf_counter()
    with _guard(), Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                            TextColumn("{task.description}", markup=False),
                            TimeElapsedColumn(), TimeRemainingColumn(),
                            console=err_console) as progress:
        task = progress.add_task("", total=len(dps))

        def tick(pt: Any) -> None:
            progress.update(task, advance=1,
                            description=f"Δp = {pt.pressure_drop_Pa:g} Pa: {pt.outcome}")

        result = case.sweep(dps, progress=tick)
    t_sweep = time.perf_counter() - t0
    report = case.sweep_summary(result)
    converged = [p.solution for p in result.points if p.solution is not None]
    branch = None
    with _guard():
        if continuation > 0 and converged:
            with console.status("pseudo-arclength continuation"):
                branch = case.trace(converged[-1], steps=continuation)
            for f in branch.folds:
                console.print(f"fold at Δp = {f.pressure_drop_Pa:.6g} Pa (h_c = "
                              f"{f.constriction_height_m:.6g} m)")
        write_sweep(out, result, cfg, {"timing_s": {**case.setup_seconds, "sweep": t_sweep},
                                       **report},
                    files=case.sweep_files(result), branch=branch, inputs=[config], force=force)
    _warn(report)
    ok = sum(p.converged for p in result.points)
    console.print(f"{ok}/{len(result.points)} points converged in {t_sweep:.2f} s")
    for p in result.points:
        if not p.converged:
            console.print(f"  Δp = {p.pressure_drop_Pa:g} Pa: {p.outcome}: {p.message}")
    console.print(f"results written to {out}")
    _partial_exit(ok, len(result.points))


def _check_width(width: float) -> None:
    if not (math.isfinite(width) and 0 < width <= 1.0):
        _fail(f"invalid option: --width (geometry.width_m) must be in (0, 1] m, got {width!r}")


def _read_profile(profile: Path) -> Any:
    """The channel table, or exit 2 naming the line and column."""
    from .io import read_channel_profile

    with _guard():
        return read_channel_profile(profile)
    raise AssertionError  # unreachable: _guard exits


@app.command()
def fluid(
    profile: Annotated[Path, typer.Argument(
        help="Channel table, CSV with header x_m,h_m (the gap) or x_m,y_lower_m,y_upper_m "
        "(both walls).")],
    model: Annotated[Literal["bernoulli", "rnsp", "navier-stokes"], typer.Option(
        help="Fluid model; navier-stokes is a (slow) steady 2D reference for rigid "
        "channels.")] = "bernoulli",
    dp: Annotated[float | None, typer.Option(
        "--dp", help="Pressure drop Δp = p0 − ps (Pa); 600 unless --flow-rate is given.")] = None,
    flow_rate: Annotated[float | None, typer.Option(
        "--flow-rate", help="Imposed flow rate Q (m³/s), instead of --dp.")] = None,
    width: Annotated[float, typer.Option("--width", help="Span width w (m).")] = 0.025,
    c: Annotated[float, typer.Option("--c", help="Separation coefficient c ≥ 1.")] = 1.05,
    rho: Annotated[float, typer.Option("--rho", help="Density (kg/m³).")] = 1.2,
    mu: Annotated[float, typer.Option("--mu", help="Dynamic viscosity (Pa·s).")] = 1.8e-5,
    viscous_loss: Annotated[bool, typer.Option(
        "--viscous-loss/--no-viscous-loss", help="Add the Poiseuille loss.")] = False,
    outlet_pressure: Annotated[float, typer.Option(help="ps (Pa, gauge).")] = 0.0,
    start_ratio: Annotated[float, typer.Option(
        "--start-ratio", help="RNS/P: domain start where h = k·hc upstream of the throat.")] = 5.0,
    downstream: Annotated[Literal["jet", "recovery"], typer.Option(
        help="RNS/P downstream of separation: jet (p = ps) or recovery (march on).")] = "jet",
    inlet: Annotated[Literal["flat", "poiseuille"], typer.Option(
        help="RNS/P velocity profile at the domain start.")] = "flat",
    n_eta: Annotated[int, typer.Option("--n-eta", help="RNS/P cross-channel intervals.")] = 100,
    eta_clustering: Annotated[float, typer.Option(
        "--eta-clustering", help="RNS/P wall clustering of the cross-channel grid.")] = 1.5,
    n_x: Annotated[int, typer.Option("--n-x", help="RNS/P marching intervals.")] = 400,
    backend: Annotated[Literal["numba", "numpy"], typer.Option(
        help="RNS/P march kernel.")] = "numba",
    out: OutOption = Path("results/fluid"),
    force: ForceOption = False,
) -> None:
    """The fluid model alone on a rigid channel (A0 = w·h of the first row).

    Give the pressure drop (--dp, default 600 Pa) or the flow rate (--flow-rate), not both.
    """
    from .cases import make_fluid
    from .fluid import RNSP, Channel, FluidModel, NavierStokes
    from .fluid.rnsp import RNSPResult
    from .io import write_fluid

    if dp is not None and flow_rate is not None:
        _fail("invalid options: give either --dp or --flow-rate, not both")
    if flow_rate is not None and not (math.isfinite(flow_rate) and flow_rate > 0):
        _fail(f"invalid option: --flow-rate must be a finite number > 0 (m³/s), got {flow_rate!r}")
    _check_width(width)
    fm: FluidModel
    extra: dict[str, Any] = {"width_m": width}
    if model == "navier-stokes":
        for name, value in (("--rho", rho), ("--mu", mu)):
            if not (math.isfinite(value) and value > 0):
                _fail(f"invalid option: {name} must be a finite number > 0, got {value!r}")
        if dp is not None and not (math.isfinite(dp) and dp > 0):
            _fail(f"invalid option: --dp must be > 0 (Pa) for navier-stokes, got {dp!r}")
        fm = NavierStokes(density_kg_m3=rho, viscosity_Pa_s=mu)
        extra.update(density_kg_m3=rho, viscosity_Pa_s=mu)
        status = "solving the Navier–Stokes reference (Reynolds continuation)"
    else:
        fc = _fluid_config(model, dp, c, rho, mu, viscous_loss, outlet_pressure, start_ratio,
                           downstream, inlet, n_eta, eta_clustering, n_x, backend)
        fm = make_fluid(fc)
        extra["fluid"] = fc.model_dump()
        status = f"solving the {model} model"
    _check_out(out, [profile], force)
    prof = _read_profile(profile)
    channel = Channel.from_profile(prof.x_m, prof.h_m, width, lower_wall_m=prof.y_lower_m)
    if model != "navier-stokes":
        extra["inlet_area_m2"] = channel.inlet_area_m2
    pressure_drop = 600.0 if dp is None else dp
    march: RNSPResult | None = None
    try:
        with console.status(status):
            if isinstance(fm, RNSP):  # keeps the march, for the velocity profiles
                sol, march = (fm.solve_flow_rate_detailed(channel, flow_rate, outlet_pressure)
                              if flow_rate is not None
                              else fm.solve_detailed(channel, pressure_drop, outlet_pressure))
            elif flow_rate is not None:
                sol = fm.solve_flow_rate(channel, flow_rate, outlet_pressure)
            else:
                sol = fm.solve(channel, pressure_drop, outlet_pressure)
    except AirwayFSIError as err:
        what = {"rnsp": "the RNS/P solve failed: ",
                "navier-stokes": "the Navier–Stokes solve failed: "}.get(model, "")
        _fail(f"{what if err.exit_code == 3 else ''}{err}", code=err.exit_code)
        raise
    except ValueError as err:
        _fail(str(err))
        raise
    with _guard():
        write_fluid(out, sol, prof.h_m, {**extra, "profile": str(profile),
                                         "imposed": "pressure_drop" if flow_rate is None
                                         else "flow_rate"},
                    march=march, walls_m=prof.walls_m, inputs=[profile], force=force)
    sep = "none" if sol.separation_x_m is None else f"{sol.separation_x_m:.6g} m"
    console.print(f"{sol.model}: Δp = {sol.pressure_drop_Pa:.6g} Pa, φ = "
                  f"{sol.flow_rate_m3_s:.6g} m³/s, constriction h = "
                  f"{sol.constriction_height_m:.6g} m at x = {sol.constriction_x_m:.6g} m, "
                  f"separation at {sep}")
    if "reynolds_number" in sol.extras:
        console.print(f"Re = {sol.extras['reynolds_number']:.5g}, peak wall shear "
                      f"{sol.extras.get('wall_shear_max_Pa', float('nan')):.5g} Pa"
                      + (f", RNS/P domain start x = {sol.extras['rnsp_start_x_m']:.6g} m"
                         if "rnsp_start_x_m" in sol.extras else ""))
    console.print(f"results written to {out}")


def _fluid_config(model: str, dp: float | None, c: float, rho: float, mu: float,
                  viscous_loss: bool, outlet_pressure: float, start_ratio: float,
                  downstream: str, inlet: str, n_eta: int, eta_clustering: float, n_x: int,
                  backend: str) -> FluidConfig:
    """The ``[fluid]`` section of the ``fluid`` command's options; exit 2 naming the option."""
    names = {"pressure_drop_Pa": "--dp", "separation_coefficient": "--c",
             "density_kg_m3": "--rho", "viscosity_Pa_s": "--mu",
             "outlet_pressure_Pa": "--outlet-pressure", "rnsp_start_ratio": "--start-ratio",
             "rnsp_n_eta": "--n-eta", "rnsp_eta_clustering": "--eta-clustering",
             "rnsp_n_x": "--n-x"}
    try:
        return FluidConfig.model_validate(dict(
            model=model, pressure_drop_Pa=600.0 if dp is None else dp,
            separation_coefficient=c, density_kg_m3=rho, viscosity_Pa_s=mu,
            viscous_loss=viscous_loss, outlet_pressure_Pa=outlet_pressure,
            rnsp_start_ratio=start_ratio, rnsp_downstream=downstream, rnsp_inlet=inlet,
            rnsp_n_eta=n_eta, rnsp_eta_clustering=eta_clustering, rnsp_n_x=n_x,
            rnsp_backend=backend))
    except ValidationError as err:
        msgs = [f"{names.get(str(e['loc'][0]), e['loc'][0])} (fluid.{e['loc'][0]}): {e['msg']} "
                f"(got {e.get('input')!r})" for e in err.errors()]
        _fail("invalid option: " + "; ".join(msgs))
        raise


@app.command()
def init(
    case: Annotated[str, typer.Argument(
        help="What to write: a case file (invitro, invitro-shell, palate) or an example channel "
        "profile for `airwayfsi fluid` (channel: x_m,h_m; walls: x_m,y_lower_m,y_upper_m)."
    )] = "invitro",
    out: Annotated[Path | None, typer.Option("--out", "-o", help="File to write "
                                             "(default CASE.toml or CASE.csv; '-' prints).")]
    = None,
    force: Annotated[bool, typer.Option(
        help="Overwrite an existing file that airwayfsi init wrote.")] = False,
) -> None:
    """Write a commented example case file, or an example channel profile.

    An existing file is replaced only with --force, and only if airwayfsi init wrote it.
    """
    from .io import write_case_file
    from .io.inputs import EXAMPLE_PROFILES, example_profile

    with _guard():
        if case in EXAMPLE_PROFILES:
            text, suffix = example_profile(case), ".csv"
        else:
            text, suffix = example_toml(case), ".toml"
            config_from_dict(__import__("tomllib").loads(text))  # the example must validate
    if out is not None and str(out) == "-":
        typer.echo(text, nl=False)
        return
    path = out or Path(f"{case}{suffix}")
    with _guard():
        write_case_file(path, text, force)
    console.print(f"wrote {path}")


@app.command()
def study(
    config: Annotated[Path, typer.Argument(help="Case file (TOML).")],
    vary: Annotated[list[str], typer.Option(
        "--vary", help="A parameter and its values, e.g. --vary "
        "material.youngs_modulus_Pa=2e4,5e4,8e5 (repeatable: every combination is run).")],
    out: OutOption = Path("results/study"),
    set_: SetOption = None,
    workers: Annotated[int, typer.Option(
        help="Dask worker processes (1: run in this process).", min=1, max=256)] = 1,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="Run on an existing Dask cluster: its scheduler address, e.g. "
        "tcp://HOST:8786 (start it with `dask scheduler` and `dask worker ADDRESS`).")] = None,
    resume: Annotated[bool, typer.Option(
        "--resume", help="Continue a study that was interrupted: its finished points are read "
        "from OUT.journal.jsonl and not run again.")] = False,
    sample: Annotated[str | None, typer.Option(
        "--sample", help="Sample instead of a grid: 'lhs' (Latin hypercube) or 'sobol'; each "
        "--vary is then a distribution, e.g. material.youngs_modulus_Pa=loguniform(2e4,8e5) "
        "(uniform(a,b), loguniform(a,b), normal(mean,sd)).")] = None,
    samples: Annotated[int, typer.Option(
        "--samples", min=1, max=100000, help="Points drawn with --sample; with --sensitivity "
        "sobol the base sample N (a power of 2), of which N·(2D+2) points are run for D "
        "parameters.")] = 16,
    seed: Annotated[int, typer.Option("--seed", help="Seed of --sample or --sensitivity.")]
    = 0,
    sensitivity: Annotated[str | None, typer.Option(
        "--sensitivity", help="'sobol': run Saltelli's design over the --vary distributions "
        "and write the Sobol indices (S1, ST, S2 with 95 % confidence intervals, SALib) of "
        "each --sensitivity-output: sensitivity.json, sensitivity.csv, sensitivity.png.")]
    = None,
    sensitivity_output: Annotated[list[str] | None, typer.Option(
        "--sensitivity-output", help="A study result whose Sobol indices are computed "
        "(repeatable; default constriction_height_ratio, i.e. the narrowing, and "
        "flow_rate_m3_s).")] = None,
    force: ForceOption = False,
) -> None:
    """The coupled steady state over a grid of parameters: study.csv, summary.json.

    With --sensitivity sobol, also the Sobol indices of the results over the distributions:
    sensitivity.json, sensitivity.csv and sensitivity.png. Every point of the design is needed:
    if some failed, the study is written and the indices are not (the message says how many).

    Points of one geometry share one case (the fluid and, for a linear solid, Young's
    modulus change without a rebuild). Every finished point is stored in OUT.journal.jsonl:
    serially as it completes, on Dask as its batch (at most 250 points) completes; a killed
    study is continued with --resume. Exits with 4 if some points failed, 3 if none converged (the
    results are written).
    """
    import tomllib

    from .io import write_directory
    from .io.journal import StudyJournal, journal_path
    from .studies import (
        Distribution,
        StudyPoint,
        dataset,
        grid_points,
        parameter_study,
        result_keys,
        saltelli_points,
    )
    from .studies import sample_points as draw

    if sample is not None and sample not in ("lhs", "sobol"):
        _fail(f"--sample must be 'lhs' or 'sobol', got {sample!r}")
    if sensitivity is not None and sensitivity != "sobol":
        _fail(f"--sensitivity must be 'sobol', got {sensitivity!r}")
    if sensitivity is not None and sample is not None:
        _fail("--sensitivity sobol draws its own design (Saltelli's, from the --vary "
              f"distributions): drop --sample {sample}")
    if sensitivity_output and sensitivity is None:
        _fail("--sensitivity-output needs --sensitivity sobol")
    outputs = list(dict.fromkeys(sensitivity_output or ["constriction_height_ratio",
                                                         "flow_rate_m3_s"]))
    sampled = sample is not None or sensitivity is not None
    cfg = _load(config, set_)
    keys = result_keys(cfg)
    for name in outputs:
        if name not in keys:
            _fail(f"--sensitivity-output {name!r} is not a scalar result of a study point; "
                  f"choose from {', '.join(keys)} (study.outputs adds pcrit_Pa, "
                  "starling_pcrit_Pa, passive_pcrit_Pa, flow_limitation_onset_Pa, "
                  "flow_limitation_plateau_Pa)")
    grid: dict[str, list[Any]] = {}
    dists: dict[str, Distribution] = {}
    for item in vary:
        key, sep, raw = item.partition("=")
        key, raw = key.strip(), raw.strip()
        if not sep or "." not in key or not raw:
            _fail(f"--vary expects section.key=v1,v2,... (or, with --sample or --sensitivity, "
                  f"section.key=uniform(a,b)), got {item!r}")
        if key in grid or key in dists:
            _fail(f"--vary {key} is given twice; give all its values in one --vary "
                  f"(e.g. {key}=v1,v2,v3)")
        m = re.fullmatch(r"(\w+)\(\s*([^,()]+)\s*,\s*([^,()]+)\s*\)", raw)
        if sampled:
            if m is None:
                _fail(f"--vary {key}: with --sample or --sensitivity give a distribution "
                      f"such as uniform(a,b), loguniform(a,b) or normal(mean,sd), got {raw!r}")
                raise AssertionError
            try:
                dists[key] = Distribution(m.group(1), float(m.group(2)), float(m.group(3)))
            except ValueError as err:
                _fail(f"--vary {key}: {err}")
            continue
        if m is not None:
            _fail(f"--vary {key}={raw} is a distribution: add --sample lhs (or sobol)")
        values = []
        for tok in raw.split(","):
            try:
                values.append(tomllib.loads(f"v = {tok.strip()}")["v"])
            except tomllib.TOMLDecodeError:
                values.append(tok.strip())
        grid[key] = values
    design: dict[str, Any]
    try:
        if sensitivity is not None:
            combos = saltelli_points(dists, samples, seed)
            design = {"method": "saltelli", "sensitivity": sensitivity, "samples": samples,
                      "seed": seed, "second_order": True, "runs": len(combos),
                      "distributions": {k: d.describe() for k, d in dists.items()},
                      "outputs": outputs}
        elif sample is not None:
            combos = draw(dists, samples, sample, seed)
            design = {"method": sample, "samples": samples, "seed": seed,
                      "distributions": {k: d.describe() for k, d in dists.items()}}
        else:
            combos = grid_points(grid)
            design = grid
        for params in combos:  # validate every combination before running anything
            with_overrides(cfg, params)
    except (ValueError, InputError) as err:
        _fail(str(err))
        raise
    if scheduler is not None and not scheduler.strip():
        _fail("--scheduler needs an address such as tcp://HOST:8786")
    _check_out(out, [config], force)
    if scheduler is not None:
        _check_scheduler(scheduler)
    with _guard():
        journal = StudyJournal(journal_path(out), design, cfg.model_dump(), resume)
        done = [StudyPoint.from_dict(d) for d in journal.points]

    def finished(pt: StudyPoint) -> None:
        journal.append(pt.to_dict())
        progress.update(task, advance=1, description=f"point {pt.index}: {pt.outcome}")

    with _guard(), Progress(TextColumn("study"), BarColumn(), MofNCompleteColumn(),
                            TextColumn("{task.description}", markup=False),
                            TimeElapsedColumn(), TimeRemainingColumn(),
                            console=err_console) as progress:
        task = progress.add_task("", total=len(combos), completed=len(done))
        result = parameter_study(cfg, None, workers=workers, progress=finished,
                                 scheduler=scheduler, done=done, combinations=combos)
    from .io import source_commit

    commit = source_commit() or "unknown (not a git checkout)"
    tables: dict[str, dict[str, Any]] = {"study.csv": result.columns()}
    documents: dict[str, dict[str, Any]] = {"config.json": cfg.model_dump()}
    figures: dict[str, Any] = {}
    extra: dict[str, Any] = {}
    if sensitivity is not None:
        sens, tables_s, figures = _sobol(result, list(dists), outputs, design, commit)
        extra["sensitivity"] = {"file": "sensitivity.json" if sens["outputs"] else None,
                                "outputs": list(sens["outputs"]),
                                "not_computed": sens.get("not_computed", {})}
        if sens["outputs"]:
            documents["sensitivity.json"] = sens
            tables.update(tables_s)
    documents["summary.json"] = {**result.summary(design, cfg, sampled),
                                 "resumed_points": len(done), "commit": commit, **extra}
    with _guard():
        write_directory(out, tables, documents, inputs=[config], force=force,
                        datasets={"study.nc": dataset(result, cfg, design,
                                                      {"commit": commit})},
                        figures=figures)
        journal.remove()
    if done:
        console.print(f"resumed: {len(done)} points from the journal, "
                      f"{len(result.points) - len(done)} run now")
    ok = sum(p.outcome == "converged" for p in result.points)
    console.print(f"{ok}/{len(result.points)} points converged in {result.seconds:.1f} s "
                  f"({result.scheduler})")
    for p in result.points:
        if p.outcome != "converged":
            console.print(f"  point {p.index} {p.parameters}: {p.outcome}: {p.message}")
    if sensitivity is not None:
        _print_sobol(extra["sensitivity"], documents.get("sensitivity.json"))
    console.print(f"results written to {out}")
    _partial_exit(ok, len(result.points))


def _sobol(result: Any, names: list[str], outputs: list[str], design: dict[str, Any],
           commit: str) -> tuple[dict[str, Any], dict[str, dict[str, Any]], dict[str, Any]]:
    """The Sobol indices of a finished Saltelli study: ``sensitivity.json`` (``outputs``
    empty, ``not_computed`` saying why, when no output could be analysed), the
    ``sensitivity.csv`` table and the ``sensitivity.png`` figure."""
    from importlib.metadata import version as dist_version

    from . import plotting
    from .errors import SensitivityError
    from .studies import sobol_indices

    seed = int(design["seed"])
    doc: dict[str, Any] = {
        "method": "Sobol indices: Saltelli's design on a scrambled Sobol sequence; S1 and ST "
                  "by Saltelli et al. (2010), S2 by Saltelli (2002); confidence half-widths "
                  "from 100 bootstrap resamples (SALib)",
        "salib_version": dist_version("SALib"), "samples": design["samples"],
        "runs": design["runs"], "seed": seed, "conf_level": 0.95,
        "distributions": design["distributions"], "outputs": {}, "commit": commit}
    failed = [p for p in result.points if p.outcome != "converged"]
    not_computed: dict[str, str] = {}
    if failed:
        reason = (f"{len(failed)} of {len(result.points)} points failed; Sobol indices need "
                  "every point of the Saltelli design (dropping one biases every index of its "
                  "block), so none were computed (the failed points are in summary.json)")
        not_computed = dict.fromkeys(outputs, reason)
    else:
        cols = result.columns()
        for name in outputs:
            try:
                doc["outputs"][name] = sobol_indices(names, cols[name], name,
                                                     seed=seed).to_dict()
            except SensitivityError as err:
                not_computed[name] = str(err)
    if not_computed:
        doc["not_computed"] = not_computed
    if not doc["outputs"]:
        return doc, {}, {}
    rows = [{"output": o, "parameter": p, "S1": d["S1"][i], "S1_conf": d["S1_conf"][i],
             "ST": d["ST"][i], "ST_conf": d["ST_conf"][i]}
            for o, d in doc["outputs"].items() for i, p in enumerate(d["parameters"])]
    table = {k: [r[k] for r in rows] for k in rows[0]}
    fig = plotting.sobol_figure(
        doc["outputs"], title=f"Sobol indices, N = {design['samples']} ({design['runs']} runs)")
    return doc, {"sensitivity.csv": table}, {"sensitivity.png": fig}


def _print_sobol(summary: dict[str, Any], doc: dict[str, Any] | None) -> None:
    for name, d in (doc or {}).get("outputs", {}).items():
        console.print(f"Sobol indices of {name} (95 % confidence):")
        for i, p in enumerate(d["parameters"]):
            console.print(f"  {p}: S1 = {d['S1'][i]:.3f} ± {d['S1_conf'][i]:.3f}, "
                          f"ST = {d['ST'][i]:.3f} ± {d['ST_conf'][i]:.3f}")
    reasons = summary.get("not_computed", {})
    for reason in dict.fromkeys(reasons.values()):
        names = [k for k, v in reasons.items() if v == reason]
        err_console.print(Text("warning: ", style="bold yellow")
                          + Text(f"no Sobol indices of {', '.join(names)}: {reason}"))


def _check_scheduler(address: str, timeout_s: float = 10.0) -> None:
    """Exit 2, before anything is written, when no Dask scheduler answers at ``address``."""
    from distributed import Client

    try:
        with Client(address, timeout=f"{timeout_s:g}s"):
            pass
    except (OSError, TimeoutError, ValueError) as err:
        _fail(f"invalid option: --scheduler {address}: no Dask scheduler answers there within "
              f"{timeout_s:g} s ({type(err).__name__}: {err}); start one with `dask scheduler` "
              "and give its address")


@app.command()
def pcrit(
    config: Annotated[Path, typer.Argument(help="Case file (TOML).")],
    out: OutOption = Path("results/pcrit"),
    set_: SetOption = None,
    kind: Annotated[str, typer.Option(
        "--kind", help="passive (uniform intraluminal pressure, no flow), clinical (the "
        "upstream pressure at which the flow ceases, the downstream pressure held) or both."
    )] = "both",
    downstream: Annotated[float | None, typer.Option(
        "--downstream", help="Downstream pressure held for the clinical Pcrit (Pa, gauge); "
        "default pcrit.downstream_pressure_Pa.")] = None,
    lowest: Annotated[float | None, typer.Option(
        "--lowest", help="Lowest intraluminal pressure of the passive search (Pa, gauge, < 0); "
        "default pcrit.passive_lowest_Pa.")] = None,
    points: Annotated[int, typer.Option(
        "--points", min=3, max=1000, help="Points of the passive gap-pressure curve.")] = 21,
    sensitivity: Annotated[bool, typer.Option(
        "--sensitivity", help="Also the clinical Pcrit with E halved and doubled, the "
        "constriction height changed, c ± 0.1 and the tissue pressure ± 50 Pa "
        "(pcrit_sensitivity.csv, .png); one case built per variation.")] = False,
    force: ForceOption = False,
) -> None:
    """Critical closing pressures: the passive Pcrit (the uniform intraluminal pressure, no
    flow, at which the lumen closes) and the clinical Pcrit (the upstream pressure at which
    the flow ceases, the downstream pressure held, with the Starling-resistor fit
    φmax = (P_us − Pcrit)/R_us over the flow-limited branch). summary.json, passive_curve.csv,
    passive_pcrit.png, flow_curve.csv and clinical_pcrit.png in OUT. Exit 3, nothing written,
    when no kind asked for closes in its range (the message names it); exit 4 when one of
    two does not (the other is written, the failure in summary.json)."""
    import numpy as np

    from .cases import build_case
    from .coupling import PcritError, passive_closing_curve
    from .io import PassiveCurve, clinical_pcrit_summary, write_pcrit

    if kind not in ("passive", "clinical", "both"):
        _fail(f"invalid option: --kind must be passive, clinical or both, got {kind!r}")
    if sensitivity and kind == "passive":
        _fail("invalid option: --sensitivity is of the clinical Pcrit: use --kind clinical or "
              "both")
    if lowest is not None and not lowest < 0:
        _fail(f"invalid option: --lowest must be < 0 Pa, got {lowest:g}")
    overrides = list(set_ or [])
    if lowest is not None:
        overrides.append(f"pcrit.passive_lowest_Pa={lowest!r}")
    if downstream is not None:
        overrides.append(f"pcrit.downstream_pressure_Pa={downstream!r}")
    cfg = _load(config, overrides)
    _check_out(out, [config], force)
    failures: dict[str, str] = {}
    passive = clinical = None
    timing: dict[str, float] = {}
    with _guard():
        with console.status("meshing, assembling and factorising the solid"):
            case = build_case(cfg)
        if kind in ("passive", "both"):
            t0 = time.perf_counter()
            try:
                result = case.passive_pcrit(cfg.pcrit.passive_lowest_Pa)
            except PcritError as err:
                failures["passive"] = str(err)
            else:
                pressures = np.linspace(0.0, result.pressure_Pa, points)
                gaps, closed = passive_closing_curve(case.wall, pressures)
                passive = PassiveCurve(result, pressures, gaps, closed)
            timing["passive_pcrit"] = time.perf_counter() - t0
        if kind in ("clinical", "both"):
            t0 = time.perf_counter()
            try:
                with console.status("clinical Pcrit: lowering the upstream pressure"):
                    clinical = case.pcrit()
            except PcritError as err:
                failures["clinical"] = str(err)
            timing["clinical_pcrit"] = time.perf_counter() - t0
        sens = None
        if sensitivity and clinical is not None:
            from .studies.pcrit_sensitivity import pcrit_sensitivity

            t0 = time.perf_counter()
            with console.status("Pcrit sensitivity") as status:
                sens = pcrit_sensitivity(cfg, lambda m: status.update(f"Pcrit sensitivity: {m}"),
                                         base=clinical, built=case)
            timing["pcrit_sensitivity"] = time.perf_counter() - t0
        for name, message in failures.items():
            console.print(f"[red]{name} Pcrit not found:[/red] {message}")
        if passive is None and clinical is None:
            raise typer.Exit(3)
        write_pcrit(out, cfg, passive, clinical, failures,
                    {"timing_s": {**case.setup_seconds, **timing}}, inputs=[config],
                    force=force, sensitivity=sens)
    if passive is not None:
        r = passive.pcrit
        console.print(
            f"passive Pcrit = {r.pressure_Pa:.6g} Pa (uniform intraluminal pressure, no "
            f"flow): the lumen closes at x = {r.closure_x_m * 1e3:.4g} mm; smallest gap "
            f"{r.gap_unloaded_m * 1e3:.4g} mm at 0 Pa")
    if clinical is not None:
        fit = clinical.starling
        console.print(
            f"clinical Pcrit = {clinical.pressure_Pa:.6g} Pa (upstream pressure at which the "
            f"flow ceases, downstream held at {clinical.downstream_pressure_Pa:.6g} Pa); "
            + (f"Starling fit: Pcrit = {fit.pcrit_Pa:.6g} Pa, R_us = "
               f"{fit.resistance_Pa_s_m3:.4g} Pa·s/m³ (r² = {fit.r_squared:.4f})"
               if fit is not None else f"no Starling fit: {clinical.starling_note}"))
        warning = clinical_pcrit_summary(clinical)["warning"]
        if warning:
            console.print(f"[yellow]warning:[/yellow] {warning}")
        ro, hyst = clinical.reopening, clinical.hysteresis_Pa
        if ro is not None and hyst is not None:
            console.print(
                f"reopening at {ro.pressure_Pa:.6g} Pa (the closed branch ends as the upstream "
                f"pressure rises): " + (f"hysteresis {hyst:.4g} Pa (open and closed states "
                                        "both exist between)" if hyst > 0 else
                                        f"no steady state over {-hyst:.4g} Pa between the "
                                        "two branches"))
    console.print(f"results written to {out}")
    if failures:
        raise typer.Exit(PARTIAL_EXIT_CODE)


@app.command()
def surgery(
    config: Annotated[Path, typer.Argument(help="Palate case file (TOML) with [[surgery]] "
                                           "tables.")],
    out: OutOption = Path("results/surgery"),
    set_: SetOption = None,
    points: Annotated[int | None, typer.Option(
        help="Δp values of each run's sweep (default study.points).")] = None,
    pcrit_: Annotated[bool, typer.Option(
        "--pcrit/--no-pcrit", help="Compute each run's clinical Pcrit ([pcrit]).")] = True,
    force: ForceOption = False,
) -> None:
    """Virtual surgery compared: the palate before surgery, after each [[surgery]] operation
    alone and after all combined; per run the steady state at fluid.pressure_drop_Pa, a sweep
    over the [study] range (flow-limitation onset) and the clinical Pcrit. report.html,
    surgery.csv, curves.csv, deformed_shapes.png, flow_pressure.png, summary.json and
    config.json in OUT. A surgery that cannot be done (a resection reaching the root, a
    reduction cutting the velum through) exits 2 naming the field, nothing written."""
    from .studies import comparison_steps, surgery_comparison, surgery_plan, write_surgery

    cfg = _load(config, set_, {"study.points": points} if points is not None else None)
    with _guard():
        plan = surgery_plan(cfg)
    _check_out(out, [config], force)
    t0 = time.perf_counter()
    with _guard(), Progress(TextColumn("surgery"), BarColumn(), MofNCompleteColumn(),
                            TextColumn("{task.description}", markup=False),
                            TimeElapsedColumn(), TimeRemainingColumn(),
                            console=err_console) as progress:
        task = progress.add_task("", total=comparison_steps(cfg, pcrit_))
        comparison = surgery_comparison(
            cfg, pcrit_, lambda msg: progress.update(task, advance=1, description=msg))
    with _guard():
        write_surgery(out, comparison, inputs=[config], force=force)
    for run in comparison.runs:
        r = run.row()
        console.print(
            f"{r['operation']}: rest gap {r['rest_gap_m'] * 1e3:.4g} mm, narrowing "
            f"{r['narrowing_m'] * 1e3:.4g} mm at {r['pressure_drop_Pa']:g} Pa, onset "
            f"{r['flow_limitation_onset_Pa']:.4g} Pa, Pcrit {r['pcrit_Pa']:.4g} Pa")
    console.print(f"{len(plan)} runs in {time.perf_counter() - t0:.1f} s; results written to "
                  f"{out}")


@app.command()
def inverse(
    config: Annotated[Path, typer.Argument(help="Case file (TOML).")],
    contour: Annotated[Path, typer.Option(
        "--contour", help="Observed points on the deformed wetted surface: CSV x_mm,y_mm (or "
        "JSON x_mm/y_mm), at the configured Δp.")],
    out: OutOption = Path("results/inverse"),
    set_: SetOption = None,
    initial: Annotated[float | None, typer.Option(
        "--initial", help="First guess of E (Pa); default the configured modulus.")] = None,
    force: ForceOption = False,
) -> None:
    """Estimate the Young's modulus from an observed deformed contour (Gauss–Newton, with its
    95 % interval): summary.json, residuals.csv, fitted_surface.csv, modulus_fit.png in OUT."""
    from .io import read_polyline, write_inverse
    from .studies import deformed_surface, estimate_modulus
    from .studies.inverse import contour_distances

    if initial is not None and not initial > 0:
        _fail(f"--initial must be > 0 Pa, got {initial:g}")
    cfg = _load(config, set_)
    _check_out(out, [config, contour], force)
    with _guard():
        observed = read_polyline(contour)
        t0 = time.perf_counter()
        with console.status("fitting the modulus"):
            est = estimate_modulus(cfg, observed, initial)
        fitted, rest, side = deformed_surface(cfg, est.youngs_modulus_Pa)
        write_inverse(out, {
            "youngs_modulus_Pa": est.youngs_modulus_Pa,
            "interval_Pa": list(est.interval_Pa), "confidence": est.confidence,
            "residual_rms_m": est.residual_rms_m, "points": est.points,
            "iterations": est.iterations, "coupled_solves": est.solves,
            "history_Pa": est.history_Pa, "seconds": time.perf_counter() - t0},
            observed, contour_distances(fitted, observed, side), fitted, rest,
            est.youngs_modulus_Pa, cfg, inputs=[config, contour], force=force)
    lo, hi = est.interval_Pa
    console.print(f"E = {est.youngs_modulus_Pa:.6g} Pa ({100 * est.confidence:g} % interval "
                  f"{lo:.6g}–{hi:.6g} Pa) from {est.points} points, rms misfit "
                  f"{est.residual_rms_m * 1e6:.3g} µm, {est.iterations} Gauss–Newton "
                  "iterations")
    console.print(f"results written to {out}")


@app.command()
def reproduce(
    out: OutOption = Path("results/reproduction"),
    quick: Annotated[bool, typer.Option(help="Coarse meshes and few points (a smoke test).")]
    = False,
    recovery: Annotated[bool, typer.Option(
        help="Also answer the fig. 8 question: RNS/P with pressure recovery through the "
             "separated region against the jet and Bernoulli (about a minute per Δp).")]
    = False,
    parallel: Annotated[bool, typer.Option(
        help="Run the setup-as-built section and the scan over E in a second process (with "
             "two or more CPUs).")]
    = True,
    shell3d: Annotated[bool, typer.Option(
        help="Add the 3D latex tube around its water core to the setup-as-built section "
             "(about 12 s more).")] = False,
    force: ForceOption = False,
) -> None:
    """Rebuild every result of the paper's section 3 with a report (report.md, report.html).

    Exits with 4 if a case could not be run (it is listed in the report).
    """
    from dataclasses import replace

    from .reproduce import QUICK, ReproduceSettings
    from .reproduce import reproduce as run_reproduction

    settings = QUICK if quick else ReproduceSettings()
    if recovery:
        settings = replace(settings, recovery=True)
    if not parallel:
        settings = replace(settings, parallel=False)
    if shell3d:
        settings = replace(settings, setup_shell3d=True)
    t0 = time.perf_counter()
    _check_out(out, [], force)
    with _guard(), console.status("reproducing") as status:
        numbers = run_reproduction(out, settings, progress=lambda msg: status.update(msg),
                                   force=force)
    for c in numbers["claims"]:
        mark = "holds" if c.holds else "DOES NOT HOLD"
        console.print(f"  [{mark}] {c.statement}")
    for s in numbers["skipped"]:
        console.print(f"  [not run] {s}")
    console.print(f"report written to {out / 'report.html'} ({time.perf_counter() - t0:.1f} s)")
    if numbers["skipped"]:
        raise typer.Exit(PARTIAL_EXIT_CODE)


@app.command(name="compile")
def compile_() -> None:
    """Compile the numba kernels into numba's on-disk cache (``make install`` does it).

    Every later process then loads them (the RNS/P march, its tangent, the exact walls'
    nearest-segment search) instead of compiling them on first use.
    """
    from .kernels import compile_kernels

    with _guard():
        for k in compile_kernels():
            how = "loaded from the cache" if k.from_cache else "compiled"
            where = (f"cached in {k.cache_path}" if k.cache_path
                     else "not cached: no writable cache location (compiled in every process)")
            console.print(f"{k.name}: {how} in {k.seconds:.2f} s, {where}")


@app.command()
def version() -> None:
    """Print the package version."""
    typer.echo(__version__)
