"""Reproduce the paper's section 3: every case, figure and claim, with a report a reader checks.

``reproduce(out, settings)`` runs

* the in-vitro case at Table 1 with Bernoulli: the rest and deformed cylinder (figs 6–7), the
  normalised constriction height vs Δp (fig. 8), flow rate vs Δp for rigid and deformable
  walls (fig. 9); with RNS/P too when that model is available (fig. 8, second curve);
* the soft palate at Table 1 (fig. 10 and its flow-limitation curve) when that case is
  available;
* a sensitivity panel at Table 1's Δp: E, hc and c varied one at a time;
* the paper's linear solid against a large-deformation (neo-Hookean) solid: every Bernoulli
  case's sweep with both, the in-vitro case over E with both, and where they part by 1 %;
* beyond the paper, the collapse regime: passive and clinical Pcrit (with the Starling fit),
  the closing pressure drop, and the palate's closed branch with contact and its reopening;
* beyond the paper, the in-vitro tube as built (:mod:`.setup`): the solid cylinder against the
  latex shell around its water core and the 3D tube, the effective modulus that matches them;
* on request (``settings.recovery``), the fig. 8 question (:mod:`.recovery`): Bernoulli against
  RNS/P with the jet and with pressure recovery through the whole separated region;

checks each qualitative claim of the paper's sections 3–4 from the computed numbers, and writes
``report.md``, a self-contained ``report.html``, the figures (PNG) and the data behind every
figure (CSV), plus ``numbers.json`` (the key numbers, for regression tests). Everything is
deterministic for a given state of the operator cache (a cached compliance operator and a
direct solve agree to round-off). With ``settings.parallel`` (and two or more CPUs) the
setup-as-built section and the in-vitro scan over E with both solids run in a second process
from the start, both processes' BLAS on one thread (a reduction order of its own: the
numbers of one process to round-off, measured 1.8e-14, except where a branch ends at a fold:
the velum's clinical Pcrit on the exact wall, −176.93 or −176.85 Pa with an operator
computed on one BLAS thread or two). Progress is reported through a callback.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from .. import plotting
from ..config import config_from_dict
from ..errors import AirwayFSIError
from ..io.results import curve_columns, write_csv, write_files, write_json
from ..io.safe import atomic_directory, check_output_directory
from .claims import Claim, check_claims
from .recovery import RecoveryRow, recovery_comparison
from .report import (
    MATERIAL_NAMES,
    apnea_numbers,
    key_numbers,
    markdown,
    setup_numbers,
    to_html,
    versions,
)
from .runs import (
    QUICK,
    ApneaRun,
    CaseRun,
    ModuliJob,
    ReproduceSettings,
    SolidModelComparison,
    apnea,
    moduli_job,
    run_case,
    sensitivity,
    solid_model_comparison,
)
from .setup import SetupAsBuilt, VariantsJob, setup_job, setup_summary, variants_job

__all__ = ["QUICK", "CaseRun", "Claim", "ReproduceSettings", "SolidModelComparison",
           "reproduce"]

#: The label of the paper's in-vitro case with Bernoulli flow.
IN_VITRO = "in-vitro, Bernoulli"


def reproduce(out: str | Path, settings: ReproduceSettings | None = None,
              progress: Callable[[str], None] | None = None,
              force: bool = False) -> dict[str, Any]:
    """Run everything and write the report into ``out`` (atomically); returns the key numbers.

    ``out`` must be new, empty or an earlier result (``force``: any directory);
    :class:`~airwayfsi.errors.OutputError` otherwise, before anything runs.
    A case whose solve fails (an :class:`~airwayfsi.errors.AirwayFSIError`: no convergence, a
    fluid-model failure) is listed under "Not run" with the reason; the rest goes on.
    """
    settings = settings or ReproduceSettings()
    check_output_directory(out, force=force)  # before the computation
    say = progress or (lambda _msg: None)
    t_start = time.perf_counter()
    base = {"mesh": dict(settings.mesh)} if settings.mesh else {}
    # the setup-as-built section and the in-vitro scan over E with both solids (together
    # about half of the computation) in a second process, from the start
    job_args = (base, settings.setup_pressure_drops_Pa, settings.setup_3d,
                settings.large_deformation, settings.setup_shell3d)
    scan_args = ((IN_VITRO, base, settings)
                 if settings.large_deformation and settings.large_deformation_moduli_Pa
                 else None)
    pending = (_start(_second_section, (job_args if settings.setup_as_built else None,
                                        scan_args), parts=True)
               if settings.parallel and (settings.setup_as_built or scan_args) else None)
    runs: dict[str, CaseRun] = {}
    skipped: list[str] = []
    solids: list[SolidModelComparison] = []
    apnea_runs: list[ApneaRun] = []
    setup: SetupAsBuilt | None = None
    # with the second process running, this one's BLAS on one thread too: the two sections
    # then share the cores instead of four threads competing for two (RESULTS §12)
    limits = threadpool_limits(limits=1) if pending is not None else None
    try:
        cfg_b = config_from_dict(base)
        runs[IN_VITRO] = run_case(IN_VITRO, cfg_b, settings, say)
        optional = []
        if settings.rnsp:
            optional.append(("in-vitro, RNS/P", {**base, "fluid": {"model": "rnsp"}}))
        if settings.palate:
            optional.append(("soft palate, Bernoulli", {"case": "palate"}))
        for label, data in optional:
            try:
                runs[label] = run_case(label, config_from_dict(data), settings, say)
            except AirwayFSIError as err:  # reported in the report, not hidden
                skipped.append(f"{label}: failed ({type(err).__name__}: {err})")
        base_run = runs.get(IN_VITRO)
        sens = sensitivity(cfg_b, settings, say, built=base_run.case if base_run else None)
        if settings.large_deformation:
            try:
                solids = solid_model_comparison(runs, settings, say, moduli=pending is None)
            except AirwayFSIError as err:
                skipped.append(f"linear against {settings.large_deformation_model} solid: failed "
                               f"({type(err).__name__}: {err})")
        if settings.apnea:
            try:
                apnea_runs = apnea(runs, settings, say)
            except AirwayFSIError as err:
                skipped.append(f"closure and Pcrit: failed ({type(err).__name__}: {err})")
        with atomic_directory(out, force=force) as tmp:
            cases_figs: list[tuple[str, str]] | None = None
            apnea_figs: list[tuple[str, str]] = []
            setup_figs: list[tuple[str, str]] | None = None
            if pending is not None:  # while the second process computes
                say("figures of the paper's cases and of the collapse regime")
                cases_figs = _figures(runs, sens, tmp)
                apnea_figs = _apnea_figures(apnea_runs, tmp)
                if settings.setup_as_built:
                    say("setup as built: waiting for the second process")
                    found: VariantsJob = pending.part()
                    for at, msg in found.messages:
                        say(f"{msg} (second process, from {at:.1f} s)")
                    if found.result is None:
                        skipped.append(f"the in-vitro setup as built: failed ({found.error})")
                    else:
                        try:
                            setup = setup_summary(runs[IN_VITRO].case, found.result,
                                                  progress=say)
                        except AirwayFSIError as err:
                            skipped.append("the in-vitro setup as built: failed "
                                           f"({type(err).__name__}: {err})")
                    setup_figs = _setup_figures(setup, runs[IN_VITRO], tmp)
                say("waiting for the second process")
                scan, began = pending.result()
                pending = None
                if scan is not None:
                    say(f"{IN_VITRO}: both solids over E at Table 1 (second process, from "
                        f"{began:.1f} s)")
                    _insert_moduli(solids, scan, skipped, settings)
            elif settings.setup_as_built:
                job = setup_job(*job_args, progress=say, solid=runs[IN_VITRO].case)
                setup = job.result
                if job.error:
                    skipped.append(f"the in-vitro setup as built: failed ({job.error})")
            if limits is not None:
                limits.restore_original_limits()
                limits = None
            recovery_rows: list[RecoveryRow] = []
            if settings.recovery:
                recovery_rows = recovery_comparison(base, settings.recovery_pressure_drops_Pa,
                                                    say)
            claims = check_claims(runs)
            numbers = key_numbers(runs, sens, solids)
            numbers["apnea"] = apnea_numbers(apnea_runs)
            numbers["setup_as_built"] = setup_numbers(setup)
            numbers["recovery"] = [r.__dict__ for r in recovery_rows]
            say("writing the report")
            if cases_figs is None:
                cases_figs = _figures(runs, sens, tmp)
                apnea_figs = _apnea_figures(apnea_runs, tmp)
            if setup_figs is None:
                setup_figs = _setup_figures(setup, runs[IN_VITRO], tmp)
            figs = cases_figs + _solid_figures(solids, tmp) + apnea_figs + setup_figs
            elapsed = time.perf_counter() - t_start
            meta = {"run_time_s": elapsed, "versions": versions(), "skipped": skipped}
            write_json(tmp / "numbers.json",
                       {**numbers, "claims": [c.__dict__ for c in claims]})
            md = markdown(runs, claims, sens, figs, meta, solids, apnea_runs,
                          settings.apnea_downstream_Pa, setup, recovery_rows)
            (tmp / "report.md").write_text(md, encoding="utf-8")
            (tmp / "report.html").write_text(to_html(md, tmp, figs), encoding="utf-8")
    except BaseException:  # the second process ends with this one
        if pending is not None:
            pending.stop()
        raise
    finally:
        if limits is not None:
            limits.restore_original_limits()
    return {**numbers, "claims": claims, "skipped": skipped}


def _second_section(setup_args: tuple[Any, ...] | None,
                    scan_args: tuple[str, dict[str, Any], ReproduceSettings] | None,
                    emit: Callable[[Any], None]) -> tuple[ModuliJob | None, float]:
    """The second process's share: the setup section's variants
    (:func:`~.setup.variants_job` of ``setup_args``), handed to ``emit`` as soon as they
    are done (the first process computes the rest of that section), then the scan over E
    (:func:`~.runs.moduli_job` of ``scan_args``); returns the scan's job (None if not asked
    for) and the time (s) from this section's start at which it began."""
    t0 = time.perf_counter()
    if setup_args is not None:
        emit(variants_job(*setup_args))
    began = time.perf_counter() - t0
    return (moduli_job(*scan_args) if scan_args is not None else None), began


def _insert_moduli(solids: list[SolidModelComparison], job: ModuliJob, skipped: list[str],
                   settings: ReproduceSettings) -> None:
    """The scan over E where the one-process run puts it: after the in-vitro case's sweep."""
    if job.result is None:
        skipped.append(f"linear against {settings.large_deformation_model} solid over E: "
                       f"failed ({job.error})")
        return
    at = next((i + 1 for i, c in enumerate(solids) if c.label == job.result.label), 0)
    solids.insert(at, job.result)


class _SecondProcess:
    """``fn(*args)`` in a second process (:func:`_start`); with ``parts``, ``fn`` also gets
    ``emit``, which sends a partial result that ``part()`` receives here, in order, while
    ``fn`` goes on. ``result()`` waits for ``fn``'s return value (after the parts not
    received); both re-raise what ``fn`` raised. ``stop()`` ends it early."""

    def __init__(self, context: Any, fn: Callable[..., Any], args: tuple[Any, ...],
                 parts: bool = False) -> None:
        self._conn, child = context.Pipe(duplex=False)
        self._proc = context.Process(target=_run_second, args=(child, fn, args, parts),
                                     daemon=True)
        self._proc.start()
        child.close()
        self._done: tuple[Any] | None = None

    def _receive(self) -> tuple[str, Any]:
        try:
            kind, payload = self._conn.recv()
        except EOFError:
            self._conn.close()
            self._proc.join()
            raise RuntimeError("the second process ended without a result (exit code "
                               f"{self._proc.exitcode})") from None
        if kind == "raised":
            self._conn.close()
            self._proc.join()
            raise payload
        return kind, payload

    def part(self) -> Any:
        """The next partial result (``None`` if ``fn`` returned without one)."""
        if self._done is not None:
            return None
        kind, payload = self._receive()
        if kind == "done":
            self._done = (payload,)
            return None
        return payload

    def result(self) -> Any:
        while self._done is None:
            kind, payload = self._receive()
            if kind == "done":
                self._done = (payload,)
        self._conn.close()
        self._proc.join()
        return self._done[0]

    def stop(self) -> None:
        if self._proc.is_alive():
            self._proc.terminate()
        self._proc.join()
        self._conn.close()


def _run_second(conn: Any, fn: Callable[..., Any], args: tuple[Any, ...], parts: bool) -> None:
    try:
        with threadpool_limits(limits=1):  # each of the two processes on one core
            extra = {"emit": lambda part: conn.send(("part", part))} if parts else {}
            job = fn(*args, **extra)
        conn.send(("done", job))
    except BaseException as err:  # sent back to be raised in the caller
        conn.send(("raised", err))
    finally:
        conn.close()


def _start(fn: Callable[..., Any], args: tuple[Any, ...],
           parts: bool = False) -> _SecondProcess | None:
    """``fn(*args)`` started in a second process, or None where that cannot help or cannot
    be done (one CPU; a daemonic process, e.g. a Dask worker; a process that cannot be
    started). Forked where the platform can (no re-import of the caller's script), before
    this process computes anything."""
    if (os.cpu_count() or 1) < 2 or multiprocessing.current_process().daemon:
        return None
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    try:
        return _SecondProcess(context, fn, args, parts)
    except (OSError, RuntimeError):
        return None


def _start_setup(args: tuple[Any, ...]) -> _SecondProcess | None:
    """:func:`~.setup.setup_job` started in a second process (:func:`_start`)."""
    return _start(setup_job, args)


def _setup_figures(setup: SetupAsBuilt | None, bern: CaseRun,
                   tmp: Path) -> list[tuple[str, str]]:
    """The narrowing of each model of the tube against Δp, and its CSV."""
    if setup is None:
        return []
    cols: dict[str, Any] = {"pressure_drop_Pa": setup.variants[0].pressure_drops_Pa}
    for i, v in enumerate(setup.variants):
        cols[f"narrowing_{i}"] = v.narrowing
    write_csv(tmp / "setup_as_built.csv", cols)
    plotting.save(plotting.setup_variants_figure(
        [v.label for v in setup.variants], [v.pressure_drops_Pa for v in setup.variants],
        [v.narrowing for v in setup.variants], bern.config.fluid.pressure_drop_Pa),
        tmp / "setup_as_built.png")
    names = "; ".join(f"narrowing_{i}: {v.label}" for i, v in enumerate(setup.variants))
    return [("setup_as_built.png", f"The in-vitro tube as built: narrowing against Δp of "
             f"the solid cylinder, the latex shells and the 3D tube (CSV columns: {names})")]


def _apnea_figures(runs: list[ApneaRun], tmp: Path) -> list[tuple[str, str]]:
    """The clinical Pcrit figure and flow curve of each case that has one, and the wall in
    contact of a closed state; returns ``(file, caption)``."""
    figs: list[tuple[str, str]] = []
    for r in runs:
        slug = ("apnea_" + r.label.replace(", ", "_").replace(" ", "-").replace("/", "")
                .replace("=", "").lower())
        c = r.clinical
        if c is not None:
            pts = c.branch
            p = np.array([q.upstream_pressure_Pa for q in pts])
            phi = np.array([q.flow_rate_m3_s for q in pts])
            slope = np.array([q.downstream_slope for q in pts])
            limited = np.isfinite(slope) & (slope < 0.5)
            write_csv(tmp / f"{slug}_flow_curve.csv", {
                "upstream_pressure_Pa": p, "flow_rate_m3_s": phi,
                "constriction_height_m": [q.constriction_height_m for q in pts],
                "downstream_slope": slope})
            fit = c.starling
            plotting.save(plotting.clinical_pcrit_figure(
                p, phi, limited, c.pressure_Pa, c.downstream_pressure_Pa,
                None if fit is None else (fit.pcrit_Pa, fit.resistance_Pa_s_m3),
                title=f"Clinical Pcrit: {r.label}"), tmp / f"{slug}_pcrit.png")
            figs.append((f"{slug}_pcrit.png", f"{r.label}: flow against the upstream pressure, "
                         f"the downstream held at {c.downstream_pressure_Pa:g} Pa; Pcrit and "
                         "the Starling fit"))
        contact = None if r.closed is None else r.closed.contact
        if r.closed is not None and contact is not None:
            sol = r.closed
            p_us = float(sol.fluid.pressure_Pa[0])  # upstream of the closure: p0
            write_csv(tmp / f"{slug}_closed.csv", {
                "x_m": sol.x_m, "h_rest_m": sol.h_rest_m, "h_m": sol.gap_m,
                "p_Pa": sol.fluid.pressure_Pa, "contact_pressure_Pa": contact.load})
            plotting.save(plotting.closed_state_figure(
                sol.x_m, sol.h_rest_m, sol.gap_m, sol.fluid.pressure_Pa, contact.load,
                title=f"{r.label}: closed at P_us = {p_us:.4g} Pa"), tmp / f"{slug}_closed.png")
            figs.append((f"{slug}_closed.png", f"{r.label}: the closed state at an upstream "
                         f"pressure of {p_us:.4g} Pa: gap and contact pressure along the "
                         f"channel (contact length {contact.contact_length_m * 1e3:.3g} mm;"
                         " the first-order wall's gap, measured along its fixed directions)"))
    return figs


def _figures(runs: dict[str, CaseRun], sens: list[dict[str, Any]],
             tmp: Path) -> list[tuple[str, str]]:
    """Write the figures of the paper's cases and of the sensitivity panel, and the CSV
    behind them, into ``tmp``; returns ``(file, caption)``."""
    figs: list[tuple[str, str]] = []
    bern = runs[IN_VITRO]
    state = bern.case.solid_state(bern.table1)
    umax = float(np.max(np.abs(state.displacement)))
    target = 0.1 * bern.config.geometry.radius_m / umax  # largest displacement → 0.1 R
    decade = 10 ** np.floor(np.log10(target))
    mag = float(max(m * decade for m in (1, 2, 5) if m * decade <= target))
    mesh = bern.case.mesh
    vertices = mesh.p[:, : mesh.nvertices]
    u_vertices, _ = bern.case.solid.vertex_fields(state)
    g = bern.config.geometry
    height = 2 * g.radius_m + g.gap_m
    plotting.save(plotting.cylinder_figure(vertices, mesh.t, g.radius_m, height),
                  tmp / "fig6_invitro_rest.png")
    plotting.save(plotting.cylinder_figure(vertices, mesh.t, g.radius_m, height, u_vertices, mag,
                                           bern.table1.pressure_drop_Pa),
                  tmp / "fig7_invitro_deformed.png")
    figs += [("fig6_invitro_rest.png", "In-vitro cylinder at rest (paper fig. 6)"),
             ("fig7_invitro_deformed.png", f"Deformed at Table 1 (fig. 7), displacement "
              f"× {mag:g}")]
    rnsp = runs.get("in-vitro, RNS/P")
    plotting.save(plotting.constriction_comparison_figure(bern.sweep, rnsp.sweep) if rnsp
                  else plotting.constriction_figure(bern.sweep),
                  tmp / "fig8_constriction_height.png")
    figs.append(("fig8_constriction_height.png", "Normalised constriction height vs Δp "
                 "(paper fig. 8)"))
    plotting.save(plotting.flow_rate_figure(bern.sweep, "In-vitro flow rate (paper fig. 9)"),
                  tmp / "fig9_flow_rate.png")
    figs.append(("fig9_flow_rate.png", "Flow rate vs Δp, rigid (dashed) and deformable "
                 "(solid) walls (paper fig. 9)"))
    for label, run in runs.items():
        slug = label.replace(", ", "_").replace(" ", "-").replace("/", "").lower()
        write_csv(tmp / f"curve_{slug}.csv", curve_columns(run.sweep))
        write_csv(tmp / f"profile_{slug}.csv", {
            "x_m": run.table1.x_m, "h_rest_m": run.table1.h_rest_m,
            "h_m": run.table1.gap_m, "p_Pa": run.table1.fluid.pressure_Pa})
    if "soft palate, Bernoulli" in runs:
        pal = runs["soft palate, Bernoulli"]
        plotting.save(plotting.flow_rate_figure(pal.sweep, "Soft palate flow rate"),
                      tmp / "palate_flow_rate.png")
        figs.append(("palate_flow_rate.png", "Soft palate: flow rate vs Δp"))
        sub = tmp / "palate_table1"
        sub.mkdir()
        write_files(sub, pal.case.files(pal.table1, pal.case.solid_state(pal.table1)))
        if (sub / "velum.png").is_file():
            figs.append(("palate_table1/velum.png", "Velum at rest and deformed at Table 1, "
                         "with the posterior pharyngeal wall (paper fig. 10; data: "
                         "palate_table1/contour.csv, channel.csv)"))
    write_csv(tmp / "sensitivity.csv", {k: [r[k] for r in sens] for k in sens[0]})
    plotting.save(plotting.sensitivity_figure(sens), tmp / "sensitivity.png")
    figs.append(("sensitivity.png", "Sensitivity of the in-vitro result to E, hc and c"))
    return figs


def _solid_figures(solids: list[SolidModelComparison], tmp: Path) -> list[tuple[str, str]]:
    """The linear against the large-deformation solid: the figure and a CSV per comparison
    in ``tmp``; returns ``(file, caption)``."""
    figs: list[tuple[str, str]] = []
    if solids:
        for c in solids:
            slug = (c.label.replace(", ", "_").replace(" ", "-").replace("/", "").lower()
                    + "_" + c.parameter)
            write_csv(tmp / f"solids_{slug}.csv", {
                c.parameter: c.values, "narrowing_linear": c.narrowing_linear,
                f"narrowing_{c.model}": c.narrowing_large,
                "relative_difference": c.relative_difference,
                "outcome_linear": c.outcome_linear, f"outcome_{c.model}": c.outcome_large})
        plotting.save(plotting.solid_model_figure([
            {"label": f"{c.label}, {c.fixed_text}",
             "parameter": c.parameter, "model": MATERIAL_NAMES.get(c.model, c.model),
             "values": c.values,
             "narrowing_linear": c.narrowing_linear, "narrowing_large": c.narrowing_large,
             "relative_difference": c.relative_difference, "threshold": c.threshold,
             "parting": c.parting} for c in solids]), tmp / "solid_models.png")
        name = MATERIAL_NAMES.get(solids[0].model, solids[0].model)
        figs.append(("solid_models.png", f"The paper's linear solid against the {name} solid: "
                     "narrowing (top) and relative difference (bottom, parting threshold "
                     "dotted)"))
    return figs
