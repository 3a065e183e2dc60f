"""Configuration: one master list of parameters, validated, with units in the names.

A case file is TOML. Every section and key below is optional (defaults are the paper's in-vitro
case, Table 1, and the assumptions of the project's model defaults; with ``case = "palate"`` the
soft palate's Table 1 values, :data:`PALATE_DEFAULTS`; with ``case = "invitro-shell"`` a mesh
that resolves the latex wall, :data:`SHELL_DEFAULTS`); unknown keys are errors;
every number has an allowed range. ``load_config`` returns a frozen :class:`Config`;
``Config.model_dump()`` is the fully resolved set saved next to every result.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .constants import SOUND_SPEED_AIR_M_S
from .errors import ConfigError

#: Largest jet Mach number accepted without ``fluid.allow_high_mach`` (incompressible models).
MAX_MACH = 0.3


def jet_mach(pressure_drop_Pa: float, density_kg_m3: float) -> float:
    """Mach number of the Bernoulli jet ``U = sqrt(2Δp/ρ)`` (its speed when the throat is much
    narrower than the inlet) against the speed of sound in air."""
    return float((2.0 * max(pressure_drop_Pa, 0.0) / density_kg_m3) ** 0.5) / SOUND_SPEED_AIR_M_S


def check_mach(pressure_drop_Pa: float, density_kg_m3: float, allowed: bool, field: str) -> None:
    """Raise ``ValueError`` (a configuration error naming ``field``) when the jet of
    ``pressure_drop_Pa`` (Pa) exceeds :data:`MAX_MACH` and high Mach numbers are not allowed."""
    mach = jet_mach(pressure_drop_Pa, density_kg_m3)
    if mach > MAX_MACH and not allowed:
        raise ValueError(
            f"{field} = {pressure_drop_Pa:g} Pa drives a jet of about "
            f"{mach * SOUND_SPEED_AIR_M_S:.3g} m/s, Mach {mach:.2f} > {MAX_MACH:g}: the "
            "incompressible flow models do not hold there; lower the pressure drop (Mach 0.3 is "
            f"Δp ≈ {0.5 * density_kg_m3 * (MAX_MACH * SOUND_SPEED_AIR_M_S) ** 2:.4g} Pa) or set "
            "fluid.allow_high_mach = true")

__all__ = ["Config", "ConfigError", "SurgeryConfig", "config_from_dict", "example_toml",
           "load_config", "with_overrides"]


class _Section(BaseModel):
    # strict: a value of the wrong type is an error (no "1" → 1.0, no 1 → true); an integer is
    # accepted where a float is expected
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True, strict=True)


class GeometryConfig(_Section):
    """In-vitro geometry (model-defaults §1): a cylinder resting on the lower wall of a pipe."""

    radius_m: float = Field(0.0125, gt=0, le=1.0, description="Cylinder radius R (m).")
    gap_m: float = Field(1.1e-3, gt=0, le=0.1,
                         description="Gap at rest hc between cylinder top and upper wall (m).")
    width_m: float = Field(0.025, gt=0, le=1.0, description="Spanwise channel width w (m).")


class MaterialConfig(_Section):
    """Isotropic, homogeneous, nearly incompressible solid: linear or hyperelastic."""

    model: Literal["linear", "neo-hookean", "mooney-rivlin", "svk"] = Field(
        "linear", description="linear: small-deformation elasticity (the paper's); neo-hookean, "
        "mooney-rivlin: large-deformation, nearly incompressible (mixed u–p), μ = E/(2(1+ν)), "
        "κ = E/(3(1−2ν)); svk: St Venant–Kirchhoff (compressible; for benchmarks).")
    youngs_modulus_Pa: float = Field(8.0e5, gt=0, le=1e12, description="Young's modulus E (Pa): "
                                     "the small-strain modulus of every model.")
    poisson_ratio: float = Field(0.499, gt=-1.0, lt=0.5, description="Poisson's ratio ν (-).")
    element: Literal["taylor-hood", "p2", "p1"] = Field(
        "taylor-hood", description="Finite element: mixed P2/P1 (locking-free), or P2/P1 "
        "displacement-only (these lock as ν → 0.5; kept for comparison).")
    mooney_rivlin_fraction: float = Field(
        0.2, ge=0.0, le=1.0, description="mooney-rivlin: C01/(C10 + C01), with C10 + C01 = μ/2 "
        "(-); 0 is neo-Hookean.")
    load_steps: int = Field(1, ge=1, le=1000, description="Hyperelastic models: load steps of "
                            "the first solve from rest (later solves start from the last state; "
                            "a step that fails is halved up to 6 times).")

    @model_validator(mode="after")
    def _element(self) -> MaterialConfig:
        if self.model != "linear" and self.element == "p1":
            raise ValueError(f"element = 'p1' is for model = 'linear' only; model = "
                             f"{self.model!r} needs 'taylor-hood' or 'p2'")
        if self.model != "linear" and self.element == "p2" and self.poisson_ratio >= 0.49:
            raise ValueError(f"element = 'p2' locks at poisson_ratio = {self.poisson_ratio:g} "
                             "(≥ 0.49): use 'taylor-hood'")
        return self


class FluidConfig(_Section):
    """Reduced fluid model and the imposed pressure drop."""

    model: Literal["bernoulli", "rnsp"] = Field(
        "bernoulli", description="Fluid model: Bernoulli with separation at A = c·Ac, or RNS/P "
        "(Reduced Navier–Stokes / Prandtl) with a Bernoulli inlet region and jet separation.")
    pressure_drop_Pa: float = Field(600.0, ge=0, le=1e5, description="Δp = p0 − ps (Pa).")
    outlet_pressure_Pa: float = Field(0.0, ge=-1e5, le=1e5, description="ps, gauge (Pa).")
    tissue_pressure_Pa: float | None = Field(
        None, ge=-1e5, le=1e5, description="Pressure of the tissue around the airway (Pa, "
        "gauge), so that absolute pressure levels matter: the palate's non-airway faces carry "
        "it (the extraluminal pressure; palate.reference_pressure_Pa is the same and may not "
        "be given with it); the in-vitro cylinder, which has no free non-wetted face, feels it "
        "as the water pressure behind its wetted surface: that surface is loaded by p − p_t. "
        "Default: ps for the palate, 0 in vitro.")
    separation_coefficient: float = Field(1.05, ge=1.0, le=10.0,
                                          description="c: the jet separates where A = c·Ac "
                                          "(-); Bernoulli only (RNS/P finds its own).")
    density_kg_m3: float = Field(1.2, gt=0, le=2000.0, description="Air density ρ (kg/m³).")
    viscosity_Pa_s: float = Field(1.8e-5, gt=0, le=1.0, description="Dynamic viscosity μ (Pa·s).")
    viscous_loss: bool = Field(False, description="Add the Poiseuille loss −12μφ/w ∫h⁻³dx.")
    allow_high_mach: bool = Field(
        False, description=f"Run even if the jet's Mach number sqrt(2Δp/ρ)/c_sound exceeds "
        f"{MAX_MACH:g} (c_sound = {SOUND_SPEED_AIR_M_S:g} m/s), where the incompressible models "
        "no longer hold.")
    apply_wall_shear: bool = Field(False, description="Load the wall with the fluid's wall shear "
                                   "stress as a tangential traction (viscous models, in-vitro "
                                   "case).")
    rnsp_start_ratio: float = Field(
        5.0, ge=1.5, le=100.0, description="RNS/P: the RNS/P domain starts where the gap is "
        "k·hc upstream of the throat (k, -); Bernoulli carries the pressure upstream of it.")
    rnsp_downstream: Literal["jet", "recovery"] = Field(
        "jet", description="RNS/P downstream of separation: a free jet with p = ps from the "
        "separation point (zero wall shear) on, or the RNS/P march to the outlet (see "
        "rnsp_reversed_flow).")
    rnsp_reversed_flow: Literal["flare", "sweeps"] = Field(
        "flare", description="RNS/P in reversed flow: FLARE (the reversed convection dropped, "
        "one march) or repeated sweeps that restore it from the previous sweep until it is "
        "converged, which lets the recovery mode cross the whole separated region behind the "
        "in-vitro cylinder (use rnsp_eta_clustering = 0 there; slower: many marches).")
    rnsp_inlet: Literal["flat", "poiseuille"] = Field(
        "flat", description="RNS/P velocity profile at the domain start.")
    rnsp_n_eta: int = Field(100, ge=8, le=20000,
                            description="RNS/P cross-channel grid intervals (-).")
    rnsp_eta_clustering: float = Field(
        1.5, ge=0.0, le=10.0, description="RNS/P tanh clustering of the cross-channel grid "
        "towards the walls (-, 0 = uniform).")
    rnsp_n_x: int = Field(400, ge=20, le=100000,
                          description="RNS/P marching intervals from the domain start to the "
                          "outlet, spaced in proportion to the local gap (-).")
    rnsp_backend: Literal["numba", "numpy"] = Field(
        "numba", description="RNS/P march kernel: compiled (fast) or plain NumPy.")
    rnsp_pressure_tolerance: float = Field(
        1e-12, ge=1e-14, le=1e-3, description="RNS/P relative tolerance on Δp of the flow-rate "
        "root find (-).")
    rnsp_newton_tolerance: float = Field(
        1e-8, gt=0, le=1e-3, description="RNS/P Newton tolerance per marching station, on the "
        "scaled velocity (-).")

    @model_validator(mode="after")
    def _mach(self) -> FluidConfig:
        check_mach(self.pressure_drop_Pa, self.density_kg_m3, self.allow_high_mach,
                   "fluid.pressure_drop_Pa")
        return self


class MeshConfig(_Section):
    """Finite-element mesh and fluid grid."""

    size_min_m: float = Field(2.0e-4, gt=0, le=0.1,
                              description="Element size at the constriction (m).")
    size_max_m: float = Field(1.5e-3, gt=0, le=0.1, description="Element size elsewhere (m).")
    refine_distance_m: float = Field(3.0e-3, gt=0, le=1.0,
                                     description="Radius around the constriction kept at "
                                     "size_min_m (m).")
    corner_size_m: float = Field(
        2.0e-5, ge=0, le=0.1, description="Finest element size (m) of the grading towards the "
        "points where a clamped boundary meets a loaded one (in vitro: the clamp–wetted "
        "junctions (±R, R); palate: the ends of the attached run), where u ~ r^½; 0: no "
        "grading.")
    corner_grading: float = Field(0.4, ge=0.05, le=1.0,
                                  description="Growth of the element size with the distance r "
                                  "from those points, h = max(corner_size_m, grading·r) (-).")
    fluid_extent: float = Field(0.95, gt=0.1, lt=1.0,
                                description="The fluid grid covers |x| ≤ fluid_extent·R (-).")
    max_elements: int = Field(200_000, ge=100, le=5_000_000,
                              description="Refuse a mesh whose estimated triangle count (from the "
                              "sizes, before meshing) exceeds this (-).")

    @model_validator(mode="after")
    def _sizes(self) -> MeshConfig:
        if self.size_min_m > self.size_max_m:
            raise ValueError(f"size_min_m ({self.size_min_m}) must be <= size_max_m "
                             f"({self.size_max_m})")
        return self


class CouplingConfig(_Section):
    """Fixed-point iteration between fluid and solid."""

    strategy: Literal["aitken", "constant", "iqn-ils", "newton"] = Field(
        "aitken", description="Update strategy: Aitken or constant relaxation, interface "
        "quasi-Newton (IQN-ILS), or Newton with the fluid's pressure Jacobian (needs the "
        "compliance operator).")
    iqn_reuse: int = Field(0, ge=0, le=1000, description="IQN-ILS: previous solves (sweep "
                           "points) whose columns are reused.")
    relaxation: float = Field(0.5, gt=0, le=1.0,
                              description="(Initial) relaxation factor ω (-).")
    tolerance_displacement: float = Field(1e-9, gt=0, le=1e-3,
                                          description="Relative change of the wall displacement.")
    tolerance_flow_rate: float = Field(
        1e-12, gt=0, le=1e-3, description="Relative change of the flow rate; never below the "
        "wall's own accuracy (the large-deformation solid's Newton tolerance, 1e-9).")
    max_iterations: int = Field(200, ge=1, le=100000, description="Iteration limit.")
    gap_keep_fraction: float = Field(
        0.5, gt=0, lt=1, description="Safe steps: an iterate or predictor may narrow the "
        "smallest gap to no less than this fraction of the current one (its step is halved "
        "until it does), so no iterate crosses the opposite wall (-).")
    closure_gap_fraction: float = Field(
        1e-3, gt=0, lt=0.5, description="Closure is reported when the iterations drive the "
        "smallest gap below this fraction of the rest constriction height (-).")
    contact: bool = Field(
        False, description="Frictionless contact with the opposite wall: a gap that closes is "
        "a converged closed state (no flow; p0 upstream and ps downstream of the contact, the "
        "contact pressure alone in the contact zone) instead of a closure outcome. Needs a "
        "strategy other than Newton; a linear solid (its compliance operator; first-order or "
        "exact wall) or a large-deformation one (exact wall; contact solved in its equilibrium).")
    operator: Literal["auto", "compliance", "direct"] = Field(
        "auto", description="Wall operator: a dense compliance matrix built once (one solve per "
        "fluid-grid node), a sparse solve per iteration, or auto (compliance for sweeps).")


    cache: bool = Field(True, description="Keep compliance operators on disk, keyed by a hash "
                        "of mesh, material and boundary conditions, and reuse them.")
    cache_dir: str = Field("", description="Cache directory; empty: $AIRWAYFSI_CACHE_DIR, else "
                           "$XDG_CACHE_HOME/airwayfsi, else ~/.cache/airwayfsi.")

    @model_validator(mode="after")
    def _fractions(self) -> CouplingConfig:
        if self.closure_gap_fraction >= self.gap_keep_fraction:
            raise ValueError(f"closure_gap_fraction ({self.closure_gap_fraction}) must be < "
                             f"gap_keep_fraction ({self.gap_keep_fraction})")
        return self

    @model_validator(mode="after")
    def _contact(self) -> CouplingConfig:
        if self.contact and self.strategy == "newton":
            raise ValueError("contact needs strategy 'aitken', 'constant' or 'iqn-ils' (the "
                             "Newton Jacobian does not include the contact)")
        if self.contact and self.operator == "direct":
            raise ValueError("contact needs the compliance operator: set operator to 'auto' "
                             "or 'compliance'")
        return self



class StudyConfig(_Section):
    """Pressure sweep, and what a parameter study's points compute."""

    pressure_drop_min_Pa: float = Field(0.0, ge=0, le=1e5, description="First Δp (Pa).")
    pressure_drop_max_Pa: float = Field(1200.0, gt=0, le=1e5, description="Last Δp (Pa).")
    points: int = Field(30, ge=2, le=100000, description="Number of Δp values.")
    outputs: list[Literal["pcrit", "passive_pcrit", "flow_limitation"]] = Field(
        default_factory=list, description="What each point of `airwayfsi study` adds to its "
        "steady state: 'pcrit' (the clinical Pcrit and its Starling fit, with [pcrit]), "
        "'passive_pcrit', 'flow_limitation' (onset and plateau of a Δp sweep over this "
        "section's range).")

    @model_validator(mode="after")
    def _range(self) -> StudyConfig:
        if self.pressure_drop_min_Pa >= self.pressure_drop_max_Pa:
            raise ValueError(f"pressure_drop_min_Pa ({self.pressure_drop_min_Pa}) must be < "
                             f"pressure_drop_max_Pa ({self.pressure_drop_max_Pa})")
        return self


class PcritConfig(_Section):
    """Critical closing pressures (``airwayfsi pcrit``): the passive one (uniform
    intraluminal pressure, no flow) and the clinical one (the upstream pressure at which the
    flow ceases, the downstream pressure held; :mod:`airwayfsi.coupling.clinical_pcrit`)."""

    downstream_pressure_Pa: float = Field(
        -600.0, ge=-1e5, le=1e5, description="ps held while the upstream pressure falls (Pa, "
        "gauge): the inspiratory suction downstream of the collapsible segment; default the "
        "paper's pressure drop of 600 Pa as suction (about −6 cmH2O).")
    upstream_start_Pa: float = Field(
        0.0, ge=-1e5, le=1e5, description="Where the upstream (nasal) pressure starts (Pa, "
        "gauge; atmospheric by default); raised towards upstream_max_Pa if the airway is not "
        "open there.")
    upstream_max_Pa: float = Field(2000.0, ge=-1e5, le=1e5, description="Highest upstream "
                                   "pressure tried for an open start (Pa, gauge).")
    steps: int = Field(16, ge=2, le=1000, description="Equal steps of the upstream pressure "
                       "from the open start down to the downstream pressure (-).")
    branch_points: int = Field(12, ge=3, le=1000, description="Open states sampled above "
                               "Pcrit for the Starling fit (-).")
    xtol_Pa: float = Field(1e-3, gt=0, le=100.0, description="Bisection tolerance on the "
                           "upstream pressure at closure (Pa).")
    limited_slope: float = Field(
        0.5, gt=0, le=1.0, description="A state is flow-limited when its normalised downstream "
        "slope (∂φ/∂ps over the rigid airway's) is below this (-): the Starling fit's points.")
    passive_lowest_Pa: float = Field(-1e5, ge=-1e6, lt=0, description="Lowest uniform "
                                     "intraluminal pressure of the passive search (Pa, gauge).")

    @model_validator(mode="after")
    def _order(self) -> PcritConfig:
        if not self.upstream_start_Pa > self.downstream_pressure_Pa:
            raise ValueError(f"upstream_start_Pa ({self.upstream_start_Pa:g} Pa) must be above "
                             f"downstream_pressure_Pa ({self.downstream_pressure_Pa:g} Pa)")
        if self.upstream_max_Pa < self.upstream_start_Pa:
            raise ValueError(f"upstream_max_Pa ({self.upstream_max_Pa:g} Pa) must not be below "
                             f"upstream_start_Pa ({self.upstream_start_Pa:g} Pa)")
        return self


#: Segmentation formats of ``palate.velum_file`` with ``source = "mask"``, by suffix.
MASK_FORMATS: dict[str, tuple[str, ...]] = {
    "png": (".png",), "dicom": (".dcm",), "nifti": (".nii", ".nii.gz"), "nrrd": (".nrrd",)}


def mask_format(path: str) -> str | None:
    """The format (a key of :data:`MASK_FORMATS`) of a file name by its suffix, or None."""
    name = path.lower()
    return next((fmt for fmt, suf in MASK_FORMATS.items() if name.endswith(suf)), None)


class PalateConfig(_Section):
    """Soft-palate geometry (model-defaults §2): the velum facing the posterior pharyngeal wall."""

    source: Literal["default", "polyline", "mask"] = Field(
        "default", description="Velum: the packaged synthetic velum and pharyngeal wall "
        "(default), a labelled closed polyline (velum_file, CSV/JSON in mm) or a midsagittal "
        "segmentation (velum_file: PNG, DICOM .dcm, NIfTI .nii/.nii.gz or NRRD .nrrd).")
    velum_file: str = Field("", description="Velum polyline or mask file (relative to the case "
                            "file); polyline columns x_mm,y_mm,boundary (attached/airway/other).")
    pharynx_file: str = Field("", description="Posterior pharyngeal wall, an open polyline "
                              "x_mm,y_mm (CSV/JSON); empty: the packaged one (source default) "
                              "or, for a mask with pharynx_level, the wall's pixels.")
    pixel_size_mm: float | None = Field(
        None, gt=0, le=10.0, description="Mask pixel size (mm); required for a PNG; DICOM, "
        "NIfTI and NRRD give it in their metadata (if given too, it must agree).")
    slice_index: int | None = Field(
        None, ge=0, le=100_000, description="3D label map (NIfTI, NRRD): the slice along the "
        "left-right axis; default the middle one (midsagittal).")
    velum_level: int = Field(255, ge=0, le=65535, description="Mask grey level (PNG, 0-255) or "
                             "label value of the velum.")
    attachment_level: int | None = Field(
        None, ge=0, le=65535, description="Mask grey level or label of the pixels marking the "
        "hard palate at the root (or give attachment_points_mm).")
    pharynx_level: int | None = Field(
        None, ge=0, le=65535, description="Mask grey level or label of the posterior pharyngeal "
        "wall's pixels: its side facing the velum is the wall (instead of pharynx_file).")
    attachment_points_mm: list[list[float]] | None = Field(
        None, description="Mask: two points [[x, y], [x, y]] (mm) bounding the attached root.")
    airway_points_mm: list[list[float]] | None = Field(
        None, description="Mask: two points (mm) bounding the airway surface; default: the half "
        "of the contour between the root and the tip nearer to the pharyngeal wall.")
    gap_m: float = Field(8.5e-3, gt=0, le=0.1, description="Minimum gap at rest hc between the "
                         "airway surface and the pharyngeal wall (m).")
    place_pharynx: bool = Field(True, description="Translate the pharyngeal wall so the minimum "
                                "gap at rest is gap_m; false: keep the files' positions and report "
                                "the gap.")
    width_m: float = Field(0.03, gt=0, le=1.0, description="Spanwise channel width w (m).")
    inlet_height_m: float | None = Field(
        None, gt=0, le=10.0, description="Upstream channel height H0, A0 = w·H0 (m); default "
        "the gap at rest at the first station (the channel's inlet).")
    reference_pressure_Pa: float | None = Field(
        None, ge=-1e5, le=1e5, description="Pressure on the non-airway faces (Pa); default ps.")
    flow: Literal["inspiration", "expiration"] = Field(
        "inspiration", description="Inspiration: upstream at the root (nasopharynx), downstream "
        "past the tip; expiration: the reverse.")
    smoothing_mm: float | None = Field(
        None, ge=0, le=10.0, description="Gaussian smoothing width along the contour (mm); "
        "default 0 for polylines, one pixel for masks.")
    corner_angle_deg: float = Field(35.0, gt=0, lt=180.0, description="Polyline vertices turning "
                                    "by more than this are kept as corners (deg).")
    @model_validator(mode="after")
    def _inputs(self) -> PalateConfig:
        if self.source != "default" and not self.velum_file:
            raise ValueError(f"velum_file is required for source = {self.source!r}")
        from_image = self.source == "mask" and self.pharynx_level is not None
        if self.source != "default" and not self.pharynx_file and not from_image:
            raise ValueError(f"pharynx_file is required for source = {self.source!r}"
                             + (" (or pharynx_level, the wall's label in the mask)"
                                if self.source == "mask" else ""))
        if from_image and self.pharynx_file:
            raise ValueError("give pharynx_file or pharynx_level (the wall from the mask), not "
                             "both")
        if self.source != "mask":
            for name in ("slice_index", "pharynx_level"):
                if getattr(self, name) is not None:
                    raise ValueError(f"{name} applies to source = 'mask' only")
        if self.source == "mask":
            fmt = mask_format(self.velum_file)
            if fmt is None:
                allowed = ", ".join(s for v in MASK_FORMATS.values() for s in v)
                raise ValueError(f"velum_file {self.velum_file!r}: a mask must be one of "
                                 f"{allowed}")
            if fmt == "png" and self.pixel_size_mm is None:
                raise ValueError("pixel_size_mm is required for a PNG mask (DICOM, NIfTI and "
                                 "NRRD give it in their metadata)")
            if fmt in ("png", "dicom") and self.slice_index is not None:
                raise ValueError(f"slice_index applies to 3D label maps (NIfTI, NRRD), not to "
                                 f"a {fmt.upper()} image")
            if fmt == "png":
                for name in ("velum_level", "attachment_level", "pharynx_level"):
                    v = getattr(self, name)
                    if v is not None and v > 255:
                        raise ValueError(f"{name} = {v}: a PNG's grey levels are 0 to 255")
            if self.attachment_level is None and self.attachment_points_mm is None:
                raise ValueError("a mask needs attachment_level or attachment_points_mm")
        for name in ("attachment_points_mm", "airway_points_mm"):
            v = getattr(self, name)
            if v is not None and (len(v) != 2 or any(len(pt) != 2 for pt in v)):
                raise ValueError(f"{name} must be two points [[x, y], [x, y]] (mm)")
        return self


#: The parameters each kind of virtual surgery takes (``[[surgery]]``), required and only these.
SURGERY_PARAMETERS: dict[str, tuple[str, ...]] = {
    "uppp": ("length_mm",),
    "reduction": ("thickness_mm",),
    "stiffening": ("factor", "band_start_mm", "band_end_mm"),
    "advancement": ("distance_mm",),
}


class SurgeryConfig(_Section):
    """One virtual surgery (``[[surgery]]``, in the order given; case = "palate")."""

    kind: Literal["uppp", "reduction", "stiffening", "advancement"] = Field(
        description="uppp: uvulopalatopharyngoplasty, resect the velum by length_mm along its "
        "midline from the tip; reduction: thin it by thickness_mm on its airway side; "
        "stiffening: Young's modulus times factor in the band band_start_mm..band_end_mm of "
        "midline arclength from the root (pillar implants); advancement: maxillomandibular "
        "advancement, the pharyngeal wall moved away from the velum by distance_mm.")
    name: str | None = Field(None, max_length=60, description="Label in the report; default "
                             "from the kind and its parameters.")
    length_mm: float | None = Field(None, gt=0, le=100.0, description="uppp: resection length "
                                    "along the midline from the tip (mm).")
    thickness_mm: float | None = Field(None, gt=0, le=50.0, description="reduction: tissue "
                                       "removed on the airway side (mm).")
    factor: float | None = Field(None, gt=0, le=1e4, description="stiffening: factor on "
                                 "Young's modulus in the band (-).")
    band_start_mm: float | None = Field(None, ge=0, le=1000.0, description="stiffening: band "
                                        "start, midline arclength from the root (mm).")
    band_end_mm: float | None = Field(None, gt=0, le=1000.0, description="stiffening: band "
                                      "end, midline arclength from the root (mm).")
    distance_mm: float | None = Field(None, gt=0, le=50.0, description="advancement: how far "
                                      "the pharyngeal wall moves away from the velum (mm).")

    @model_validator(mode="after")
    def _parameters(self) -> SurgeryConfig:
        wanted = SURGERY_PARAMETERS[self.kind]
        for key in wanted:
            if getattr(self, key) is None:
                raise ValueError(f"{key} is required for kind = {self.kind!r} (it takes "
                                 f"{', '.join(wanted)})")
        for key in {k for ks in SURGERY_PARAMETERS.values() for k in ks} - set(wanted):
            if getattr(self, key) is not None:
                raise ValueError(f"{key} does not apply to kind = {self.kind!r} (it takes "
                                 f"{', '.join(wanted)})")
        if self.kind == "stiffening":
            assert self.band_start_mm is not None and self.band_end_mm is not None
            if not self.band_end_mm > self.band_start_mm:
                raise ValueError(f"band_end_mm ({self.band_end_mm:g}) must be > band_start_mm "
                                 f"({self.band_start_mm:g})")
        return self

    @property
    def label(self) -> str:
        """The name, or the kind and its parameters (e.g. ``"uppp 10 mm"``)."""
        if self.name:
            return self.name
        if self.kind == "uppp":
            return f"uppp {self.length_mm:g} mm"
        if self.kind == "reduction":
            return f"reduction {self.thickness_mm:g} mm"
        if self.kind == "advancement":
            return f"advancement {self.distance_mm:g} mm"
        return f"stiffening ×{self.factor:g} ({self.band_start_mm:g}–{self.band_end_mm:g} mm)"
class ShellConfig(_Section):
    """In-vitro shell case: the latex ring around its water core (case = "invitro-shell")."""

    thickness_m: float = Field(
        3.0e-4, gt=0, le=0.1, description="Latex wall thickness t (m); unsourced assumption: "
        "the paper does not give it, 0.3 mm is of the order of the thin latex tubes of "
        "collapsible-tube experiments. Must be below geometry.radius_m.")
    pre_pressure_Pa: float = Field(
        0.0, ge=-1e5, le=1e5, description="Water pressure when the core is sealed (Pa, gauge); "
        "the core's area is then conserved and the water pressure rises or falls from it. Must "
        "be above −p_cr = −3D/R³ (D = E t³/(12(1−ν²)), R the mid-surface radius): a lower one "
        "collapses the ring.")
    mesh: Literal["graded", "gmsh"] = Field(
        "gmsh", description="graded: a structured polar grid, ceil(t / mesh.size_max_m) (at "
        "least 2) cells through the wall, cells along the ring of mesh.size_min_m at the "
        "constriction growing (from mesh.refine_distance_m to four times it) to "
        "shell.cell_aspect times the radial cell size; gmsh: isotropic triangles of at most "
        "t/2 everywhere.")
    cell_aspect: float = Field(
        8.0, ge=1.0, le=50.0, description="graded mesh: the length along the ring of the cells "
        "far from the constriction over their size through the wall (-); capped where a "
        "cell's curved diagonal would bow by more than 0.2 of its radial size.")


def ring_buckling_pressure_Pa(youngs_modulus_Pa: float, poisson_ratio: float,
                              thickness_m: float, mid_radius_m: float) -> float:
    """External pressure (Pa) at which a free thin ring buckles, ``p_cr = 3D/R³`` with the
    plane-strain bending stiffness ``D = E t³/(12(1−ν²))`` (N·m) and the mid-surface radius R
    (m)."""
    d = youngs_modulus_Pa * thickness_m**3 / (12.0 * (1.0 - poisson_ratio**2))
    return 3.0 * d / mid_radius_m**3


class Tube3DConfig(_Section):
    """The 3D in-vitro tube (case = "invitro-3d"): the cylinder spanning the pipe's width
    (geometry.width_m), clamped on its lower half and its two end faces, the fluid as spanwise
    strips of the 1D model at the same Δp."""

    n_strips: int = Field(8, ge=1, le=64, description="Spanwise strips of the fluid, each a 1D "
                          "channel of width geometry.width_m / n_strips along its centre line "
                          "(-).")
    layers_per_strip: int = Field(2, ge=2, le=16, description="Layers of tetrahedra across "
                                  "each strip (even: the strip's centre line is a mesh level) "
                                  "(-).")
    body: Literal["solid", "shell"] = Field(
        "solid", description="solid: the cylinder as one nearly incompressible solid (the "
        "paper's model); shell: the latex tube of [shell] (thickness, pre-pressure, mesh) "
        "around its water core, whose volume is conserved (the core closed at both ends by "
        "the pipe's side walls).")

    @model_validator(mode="after")
    def _even(self) -> Tube3DConfig:
        if self.layers_per_strip % 2:
            raise ValueError(f"layers_per_strip must be even (the strip's centre line is a mesh "
                             f"level), got {self.layers_per_strip}")
        return self


class WallConfig(_Section):
    """How the fluid sees the deformed wall."""

    geometry: Literal["exact", "linearised"] = Field(
        "exact", description="exact: the fluid sees the deformed wetted surface (the moved P2 "
        "nodes), the constriction is the minimum of the continuous deformed surface and the "
        "pressure follows the surface; linearised: the paper's small-deformation setting, the "
        "first-order gap change d = u_y − y′u_x (in vitro) or u·e (palate) at fixed stations "
        "and the load on the surface at rest.")


class ValidityConfig(_Section):
    """Checks of the small-deformation (linear) model on every solution, with warnings."""

    max_displacement_over_thickness: float = Field(
        0.3, gt=0, le=10.0, description="Warn above this largest |u| / local thickness of the "
        "body (-).")
    max_displacement_over_gap: float = Field(
        0.2, gt=0, le=10.0, description="Warn above this largest |u| / gap at rest hc (-): "
        "the first-order gap d = u_y − y′u_x assumes |u| ≪ hc (checked when "
        "wall.geometry = 'linearised').")
    max_strain: float = Field(0.05, gt=0, le=10.0,
                              description="Warn above this largest principal strain (-).")


#: Defaults of the soft-palate case (Table 1 and model-defaults §2) where they differ from the
#: in-vitro ones; keys the case file sets win.
PALATE_DEFAULTS: dict[str, dict[str, Any]] = {
    "material": {"youngs_modulus_Pa": 5.0e4},
    "fluid": {"pressure_drop_Pa": 70.0, "separation_coefficient": 1.2},
    "mesh": {"size_min_m": 4.0e-4, "size_max_m": 1.0e-3, "refine_distance_m": 5.0e-3},
    "study": {"pressure_drop_max_Pa": 150.0},
}

#: Defaults of the in-vitro shell case where they differ from the in-vitro ones: a mesh with
#: two or more elements across the 0.3 mm wall (three at the constriction), and Newton's
#: coupling: the thin ring is so compliant that the fixed-point strategies (Aitken, IQN-ILS)
#: stall on some meshes and loads where Newton converges in 4–8 iterations. With a
#: large-deformation ``material.model`` (no compliance operator for Newton) IQN-ILS.
SHELL_DEFAULTS: dict[str, dict[str, Any]] = {
    "mesh": {"size_min_m": 1.0e-4, "size_max_m": 1.5e-4},
    "coupling": {"strategy": "newton"},
}


#: Defaults of the 3D in-vitro tube where they differ from the in-vitro ones: a coarse
#: cross-section (the 3D solid's unknowns grow with its square), no corner grading, and the
#: first-order gap the strips sample.
INVITRO3D_DEFAULTS: dict[str, dict[str, Any]] = {
    "mesh": {"size_min_m": 1.5e-3, "size_max_m": 4.0e-3, "corner_size_m": 0.0},
    "wall": {"geometry": "linearised"},
}

#: Defaults of the 3D latex tube (``tube3d.body = "shell"``) where they differ from
#: :data:`INVITRO3D_DEFAULTS`: the graded ring (two cells through the 0.3 mm wall, at least
#: two for any size_max_m, cells along the ring of mesh.size_min_m at the constriction), each
#: coupled step from the solid's sparse factorisation (a dense compliance on the thin tube's
#: wetted dofs would cost more than the solves), and IQN-ILS (5–9 iterations from rest at
#: 5–50 Pa, half the time of Newton–Krylov: benchmarks/RESULTS.md §15).
SHELL3D_DEFAULTS: dict[str, dict[str, Any]] = {
    "mesh": {"size_min_m": 6.0e-4, "size_max_m": 6.0e-4, "corner_size_m": 0.0},
    "shell": {"mesh": "graded"},
    "coupling": {"strategy": "iqn-ils", "operator": "direct"},
    "wall": {"geometry": "linearised"},
}


class Config(_Section):
    """A complete case."""

    case: Literal["invitro", "invitro-shell", "invitro-3d", "palate"] = Field(
        "invitro", description="Which geometry: invitro (the cylinder as one solid, as the "
        "paper), invitro-shell (a latex ring around a water core), invitro-3d (the cylinder as "
        "a 3D tube across the pipe, the fluid as spanwise strips), palate.")
    geometry: GeometryConfig = GeometryConfig()
    shell: ShellConfig = ShellConfig()
    tube3d: Tube3DConfig = Tube3DConfig()
    palate: PalateConfig = PalateConfig()
    material: MaterialConfig = MaterialConfig()
    fluid: FluidConfig = FluidConfig()
    mesh: MeshConfig = MeshConfig()
    coupling: CouplingConfig = CouplingConfig()
    study: StudyConfig = StudyConfig()
    pcrit: PcritConfig = PcritConfig()
    wall: WallConfig = WallConfig()
    validity: ValidityConfig = ValidityConfig()
    surgery: list[SurgeryConfig] = Field(
        default_factory=list, description="Virtual surgery on the palate ([[surgery]] tables), "
        "applied in order to the velum and the pharyngeal wall as placed before it.")

    @model_validator(mode="before")
    @classmethod
    def _case_defaults(cls, data: Any) -> Any:
        defaults = {"palate": PALATE_DEFAULTS, "invitro-shell": SHELL_DEFAULTS,
                    "invitro-3d": INVITRO3D_DEFAULTS}
        if isinstance(data, dict) and data.get("case") in defaults:
            data = dict(data)
            chosen = defaults[str(data["case"])]
            material = data.get("material")
            tube = data.get("tube3d")
            body = tube.get("body") if isinstance(tube, dict) else getattr(tube, "body", None)
            if chosen is INVITRO3D_DEFAULTS and body == "shell":
                chosen = SHELL3D_DEFAULTS
            if (chosen is SHELL_DEFAULTS and isinstance(material, dict)
                    and material.get("model", "linear") != "linear"):
                # Newton needs the linear ring's compliance operator
                chosen = {**chosen, "coupling": {"strategy": "iqn-ils"}}
            for section, values in chosen.items():
                given = data.get(section, {})
                if isinstance(given, dict):
                    data[section] = {**values, **given}
        return data

    def _check_ring(self) -> None:
        """The ring (2D shell or 3D tube): thinner than the radius, resolved by the mesh, not
        collapsed by its pre-pressure."""
        t, r = self.shell.thickness_m, self.geometry.radius_m
        if t >= r:
            raise ValueError(f"shell.thickness_m = {t:g} m must be below geometry.radius_m = "
                             f"{r:g} m (a shell thicker than the radius)")
        # the graded ring has max(2, ceil(t / size_max_m)) cells across by construction; its
        # size_min_m is the cells' length along the ring
        if self.shell.mesh == "gmsh":
            for name in ("size_max_m", "size_min_m"):
                size = getattr(self.mesh, name)
                if size > 0.5 * t * (1.0 + 1e-12):
                    raise ValueError(f"mesh.{name} = {size:g} m is too coarse for "
                                     f"shell.thickness_m = {t:g} m: at least two elements "
                                     f"across the wall need mesh.{name} <= {0.5 * t:g} m")
        m = self.material
        p_cr = ring_buckling_pressure_Pa(m.youngs_modulus_Pa, m.poisson_ratio, t, r - 0.5 * t)
        if self.shell.pre_pressure_Pa <= -p_cr:
            raise ValueError(f"shell.pre_pressure_Pa = {self.shell.pre_pressure_Pa:g} Pa is "
                             f"beyond collapse: a ring of thickness {t:g} m and E = "
                             f"{m.youngs_modulus_Pa:g} Pa buckles at an external pressure "
                             f"p_cr = 3D/R³ = {p_cr:.4g} Pa; shell.pre_pressure_Pa must be "
                             f"> {-p_cr:.4g} Pa")

    def _check_shell(self) -> None:
        """The 2D ring (:meth:`_check_ring`): the exact-geometry wall; no contact with a
        large-deformation ring."""
        self._check_ring()
        if self.wall.geometry != "exact":
            raise ValueError("case = 'invitro-shell' needs wall.geometry = 'exact' (the "
                             "pre-pressure is a load at rest of the exact-geometry wall)")
        if self.material.model != "linear" and self.coupling.contact:
            raise ValueError(f"coupling.contact is not implemented for case = 'invitro-shell' "
                             f"with material.model = {self.material.model!r} (contact of a large-"
                             f"deformation ring around its water core)")

    def _check_tube3d(self) -> None:
        """The 3D tube: linear Taylor–Hood, the first-order gap, no wall shear or contact."""
        m = self.material
        if m.model != "linear" or m.element != "taylor-hood":
            raise ValueError(f"case = 'invitro-3d' needs material.model = 'linear' and "
                             f"material.element = 'taylor-hood' (the 3D solid), got "
                             f"{m.model!r} and {m.element!r}")
        if self.wall.geometry != "linearised":
            raise ValueError("case = 'invitro-3d' needs wall.geometry = 'linearised' (the strips "
                             "sample the first-order gap d = u_y − y′u_x on their centre lines)")
        if self.fluid.apply_wall_shear:
            raise ValueError("fluid.apply_wall_shear is not implemented for case = 'invitro-3d'")
        if self.coupling.contact:
            raise ValueError("coupling.contact is not implemented for case = 'invitro-3d'")
        if self.tube3d.body == "shell":
            self._check_ring()

    @model_validator(mode="after")
    def _sweep_mach(self) -> Config:
        check_mach(self.study.pressure_drop_max_Pa, self.fluid.density_kg_m3,
                   self.fluid.allow_high_mach, "study.pressure_drop_max_Pa")
        return self

    @model_validator(mode="after")
    def _case_sections(self) -> Config:
        if self.case == "palate" and self.geometry != GeometryConfig():
            raise ValueError("[geometry] is the in-vitro geometry; for case = 'palate' use "
                             "[palate]")
        if self.case != "palate" and self.palate != PalateConfig():
            raise ValueError("[palate] applies to case = 'palate' only")
        shelled = self.case == "invitro-shell" or (self.case == "invitro-3d"
                                                   and self.tube3d.body == "shell")
        if not shelled and self.shell != ShellConfig():
            raise ValueError("[shell] applies to case = 'invitro-shell' and to case = "
                             "'invitro-3d' with tube3d.body = 'shell' only")
        if self.case == "invitro-shell":
            self._check_shell()
        if self.case != "invitro-3d" and self.tube3d != Tube3DConfig():
            raise ValueError("[tube3d] applies to case = 'invitro-3d' only")
        if self.case == "invitro-3d":
            self._check_tube3d()
        elif self.coupling.strategy == "newton" and self.coupling.operator == "direct":
            # the 3D tube's strips have a matrix-free Jacobian (Newton–Krylov); the 2D walls'
            # Newton needs the compliance matrix
            raise ValueError("coupling: strategy 'newton' needs the compliance operator: set "
                             "operator to 'auto' or 'compliance' (Newton–Krylov without it is "
                             "for case = 'invitro-3d')")
        if self.case == "palate" and self.fluid.apply_wall_shear:
            raise ValueError("fluid.apply_wall_shear is implemented for case = 'invitro' only")
        if self.fluid.apply_wall_shear and self.wall.geometry == "exact":
            raise ValueError("fluid.apply_wall_shear is implemented for wall.geometry = "
                             "'linearised' only")
        if self.material.model != "linear":
            if self.wall.geometry == "linearised":
                raise ValueError(f"material.model = {self.material.model!r} (large deformations) "
                                 "needs wall.geometry = 'exact'")
            if self.coupling.strategy == "newton":
                raise ValueError(f"coupling.strategy = 'newton' needs the linear solid's "
                                 f"compliance operator; with material.model = "
                                 f"{self.material.model!r} use 'iqn-ils', 'aitken' or 'constant'")
            if self.coupling.operator == "compliance":
                raise ValueError("coupling.operator = 'compliance' needs material.model = "
                                 "'linear'")
        if self.surgery and self.case != "palate":
            raise ValueError("[[surgery]] applies to case = 'palate' only")
        for i, op in enumerate(self.surgery):
            if op.kind == "stiffening" and self.material.model != "linear":
                raise ValueError(f"surgery.{i}: kind = 'stiffening' needs material.model = "
                                 f"'linear' (a region-wise modulus is implemented for the "
                                 f"linear solid only), got {self.material.model!r}")
        if shelled and self.fluid.tissue_pressure_Pa is not None:
            which = ("case = 'invitro-shell'" if self.case == "invitro-shell"
                     else "case = 'invitro-3d' with tube3d.body = 'shell'")
            raise ValueError(f"fluid.tissue_pressure_Pa does not apply to {which}: its water "
                             "core's pressure is a result (the area or volume constraint's "
                             "multiplier) plus shell.pre_pressure_Pa")
        if (self.case == "palate" and self.fluid.tissue_pressure_Pa is not None
                and self.palate.reference_pressure_Pa is not None):
            raise ValueError("fluid.tissue_pressure_Pa and palate.reference_pressure_Pa both "
                             "set the pressure on the velum's non-airway faces: give one")

        return self


def _format(err: ValidationError, source: str) -> str:
    lines = [f"invalid configuration{' ' + source if source else ''}:"]
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"]) or "(top level)"
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            msg = "unknown key"
        elif e["type"] == "value_error":
            msg = msg.removeprefix("Value error, ")
        value = e.get("input")
        shown = "" if isinstance(value, dict) else f" (got {value!r})"
        lines.append(f"  {loc}: {msg}{shown}")
    return "\n".join(lines)


def config_from_dict(data: dict[str, Any], source: str = "") -> Config:
    """Validate a nested dict (as read from TOML) into a :class:`Config`."""
    try:
        return Config.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format(err, source)) from None


def load_config(path: str | Path) -> Config:
    """Read and validate a TOML case file; raises :class:`ConfigError` naming the bad field."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"cannot read configuration {p}: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise ConfigError(f"cannot read configuration {p}: not UTF-8 text (byte "
                          f"{err.object[err.start]:#04x} at offset {err.start}); a case file is "
                          "TOML text") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"invalid TOML in {p}: {err}") from None
    palate = data.get("palate")
    if isinstance(palate, dict):  # files are relative to the case file
        for key in ("velum_file", "pharynx_file"):
            value = palate.get(key)
            if isinstance(value, str) and value and not Path(value).is_absolute():
                palate[key] = str((p.parent / value).resolve())
    return config_from_dict(data, str(p))


def with_overrides(config: Config, overrides: dict[str, Any]) -> Config:
    """A new validated config with dotted-key overrides, e.g. ``{"fluid.pressure_drop_Pa": 70}``;
    a surgery's parameter by its index, ``{"surgery.0.length_mm": 8.0}``."""
    data = config.model_dump()
    for key, value in overrides.items():
        section, _, name = key.partition(".")
        if not name:
            data[section] = value
        elif section == "surgery":
            index, _, field = name.partition(".")
            ops = data.get("surgery") or []
            if not (index.isdigit() and field and int(index) < len(ops)):
                raise ConfigError(f"{key}: a surgery parameter is surgery.N.key with N from 0 to "
                                  f"{len(ops) - 1} (the case has {len(ops)} [[surgery]] "
                                  "tables)" if ops else f"{key}: the case has no [[surgery]]")
            ops[int(index)][field] = value
        else:
            data.setdefault(section, {})[name] = value
    return config_from_dict(data, "(with overrides)")


def example_toml(case: str = "invitro") -> str:
    """A commented example case file listing every parameter with its default and meaning."""
    titles = {"invitro": "the in-vitro setup", "invitro-shell": "the in-vitro setup as a latex "
              "ring around a water core", "invitro-3d": "the in-vitro setup as a 3D tube with "
              "spanwise flow strips", "palate": "the soft palate (velum) case"}
    skip = {"invitro": {"palate", "shell", "tube3d"}, "invitro-shell": {"palate", "tube3d"},
            "invitro-3d": {"palate", "shell"}, "palate": {"geometry", "shell", "tube3d"}}
    if case not in titles:
        raise ConfigError(f"unknown case {case!r}; available: {', '.join(titles)} (and the "
                          "example profiles channel, walls)")
    cfg = config_from_dict({"case": case})
    out = [
        f"# airwayfsi case file: {titles[case]} of Chouly et al. (Table 1).",
        "# Every key is optional; the values shown are the defaults. SI units throughout.",
        f"# Run:   airwayfsi run {case}.toml --out results/run",
        f"#        airwayfsi sweep {case}.toml --out results/sweep",
        "",
        f'case = "{cfg.case}"',
    ]
    for name, field in Config.model_fields.items():
        if name in ("case", "surgery") or name in skip[case]:
            continue
        section = getattr(cfg, name)
        out += ["", f"[{name}]"]
        doc = type(section).__doc__
        if doc:
            out.append(f"# {doc.strip().splitlines()[0]}")
        for key, f in type(section).model_fields.items():
            value = getattr(section, key)
            rng = []
            for m in f.metadata:
                for attr, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
                    if getattr(m, attr, None) is not None:
                        rng.append(f"{sym} {getattr(m, attr)}")
            if value is None:
                text = "# unset"
            elif isinstance(value, bool):
                text = "true" if value else "false"
            elif isinstance(value, str):
                text = f'"{value}"'
            else:
                text = repr(value)
            comment = f.description or ""
            if rng:
                comment += f" Allowed: {', '.join(rng)}."
            out.append(f"# {key} =  # (unset) {comment}" if value is None
                       else f"{key} = {text}  # {comment}")
        _ = field
    if case == "palate":
        out += ["", "# Virtual surgery (airwayfsi surgery CASE --out DIR compares pre and post):",
                "# one [[surgery]] table per operation, applied in order; kinds and keys:"]
        for kind, keys in SURGERY_PARAMETERS.items():
            out.append(f"#   kind = \"{kind}\": {', '.join(keys)}")
        out += ["# [[surgery]]", "# kind = \"uppp\"", "# length_mm = 5.0"]
    return "\n".join(out) + "\n"
