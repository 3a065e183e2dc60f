"""Configuration: one master list of parameters, validated, with units in the names.

A case file is TOML. Every section and key below is optional (defaults are the paper's in-vitro
case, Table 1, and the assumptions of the project's model defaults); unknown keys are errors;
every number has an allowed range. ``load_config`` returns a frozen :class:`Config`;
``Config.model_dump()`` is the fully resolved set saved next to every result.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


class GeometryConfig(_Section):
    """In-vitro geometry (model-defaults §1): a cylinder resting on the lower wall of a pipe."""

    radius_m: float = Field(0.0125, gt=0, le=1.0, description="Cylinder radius R (m).")
    gap_m: float = Field(1.1e-3, gt=0, le=0.1,
                         description="Gap at rest hc between cylinder top and upper wall (m).")
    width_m: float = Field(0.025, gt=0, le=1.0, description="Spanwise channel width w (m).")


class MaterialConfig(_Section):
    """Linear, isotropic, homogeneous, nearly incompressible solid."""

    youngs_modulus_Pa: float = Field(8.0e5, gt=0, le=1e12, description="Young's modulus E (Pa).")
    poisson_ratio: float = Field(0.499, gt=-1.0, lt=0.5, description="Poisson's ratio ν (-).")
    element: Literal["taylor-hood", "p2", "p1"] = Field(
        "taylor-hood", description="Finite element: mixed P2/P1 (locking-free), or P2/P1 "
        "displacement-only (these lock as ν → 0.5; kept for comparison).")


class FluidConfig(_Section):
    """Reduced fluid model and the imposed pressure drop."""

    model: Literal["bernoulli"] = Field("bernoulli", description="Fluid model.")
    pressure_drop_Pa: float = Field(600.0, ge=0, le=1e5, description="Δp = p0 − ps (Pa).")
    outlet_pressure_Pa: float = Field(0.0, ge=-1e5, le=1e5, description="ps, gauge (Pa).")
    separation_coefficient: float = Field(1.05, ge=1.0, le=10.0,
                                          description="c: the jet separates where A = c·Ac (-).")
    density_kg_m3: float = Field(1.2, gt=0, le=2000.0, description="Air density ρ (kg/m³).")
    viscosity_Pa_s: float = Field(1.8e-5, gt=0, le=1.0, description="Dynamic viscosity μ (Pa·s).")
    viscous_loss: bool = Field(False, description="Add the Poiseuille loss −12μφ/w ∫h⁻³dx.")


class MeshConfig(_Section):
    """Finite-element mesh and fluid grid."""

    size_min_m: float = Field(2.0e-4, gt=0, le=0.1,
                              description="Element size at the constriction (m).")
    size_max_m: float = Field(1.5e-3, gt=0, le=0.1, description="Element size elsewhere (m).")
    refine_distance_m: float = Field(3.0e-3, gt=0, le=1.0,
                                     description="Radius around the constriction kept at "
                                     "size_min_m (m).")
    fluid_extent: float = Field(0.95, gt=0.1, lt=1.0,
                                description="The fluid grid covers |x| ≤ fluid_extent·R (-).")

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
    tolerance_displacement: float = Field(1e-9, gt=0, lt=1,
                                          description="Relative change of the wall displacement.")
    tolerance_flow_rate: float = Field(1e-12, gt=0, lt=1,
                                       description="Relative change of the flow rate.")
    max_iterations: int = Field(200, ge=1, le=100000, description="Iteration limit.")
    operator: Literal["auto", "compliance", "direct"] = Field(
        "auto", description="Wall operator: a dense compliance matrix built once (one solve per "
        "fluid-grid node), a sparse solve per iteration, or auto (compliance for sweeps).")


    cache: bool = Field(True, description="Keep compliance operators on disk, keyed by a hash "
                        "of mesh, material and boundary conditions, and reuse them.")
    cache_dir: str = Field("", description="Cache directory; empty: $AIRWAYFSI_CACHE_DIR, else "
                           "$XDG_CACHE_HOME/airwayfsi, else ~/.cache/airwayfsi.")

    @model_validator(mode="after")
    def _newton(self) -> CouplingConfig:
        if self.strategy == "newton" and self.operator == "direct":
            raise ValueError("strategy 'newton' needs the compliance operator: set operator to "
                             "'auto' or 'compliance'")
        return self


class StudyConfig(_Section):
    """Pressure sweep."""

    pressure_drop_min_Pa: float = Field(0.0, ge=0, le=1e5, description="First Δp (Pa).")
    pressure_drop_max_Pa: float = Field(1200.0, gt=0, le=1e5, description="Last Δp (Pa).")
    points: int = Field(30, ge=2, le=100000, description="Number of Δp values.")

    @model_validator(mode="after")
    def _range(self) -> StudyConfig:
        if self.pressure_drop_min_Pa >= self.pressure_drop_max_Pa:
            raise ValueError(f"pressure_drop_min_Pa ({self.pressure_drop_min_Pa}) must be < "
                             f"pressure_drop_max_Pa ({self.pressure_drop_max_Pa})")
        return self


class Config(_Section):
    """A complete case."""

    case: Literal["invitro"] = Field("invitro", description="Which geometry.")
    geometry: GeometryConfig = GeometryConfig()
    material: MaterialConfig = MaterialConfig()
    fluid: FluidConfig = FluidConfig()
    mesh: MeshConfig = MeshConfig()
    coupling: CouplingConfig = CouplingConfig()
    study: StudyConfig = StudyConfig()


class ConfigError(ValueError):
    """A configuration that cannot be used; the message names the field and the allowed range."""


def _format(err: ValidationError, source: str) -> str:
    lines = [f"invalid configuration {source}:"]
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"]) or "(top level)"
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            msg = "unknown key"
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
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"invalid TOML in {p}: {err}") from None
    return config_from_dict(data, str(p))


def with_overrides(config: Config, overrides: dict[str, Any]) -> Config:
    """A new validated config with dotted-key overrides, e.g. ``{"fluid.pressure_drop_Pa": 70}``."""
    data = config.model_dump()
    for key, value in overrides.items():
        section, _, name = key.partition(".")
        if not name:
            data[section] = value
        else:
            data.setdefault(section, {})[name] = value
    return config_from_dict(data, "(with overrides)")


def example_toml(case: str = "invitro") -> str:
    """A commented example case file listing every parameter with its default and meaning."""
    if case != "invitro":
        raise ConfigError(f"unknown case {case!r}; available: invitro")
    cfg = Config()
    out = [
        "# airwayfsi case file: the in-vitro setup of Chouly et al. (Table 1).",
        "# Every key is optional; the values shown are the defaults. SI units throughout.",
        "# Run:   airwayfsi run invitro.toml --out results/run",
        "#        airwayfsi sweep invitro.toml --out results/sweep",
        "",
        f'case = "{cfg.case}"',
    ]
    for name, field in Config.model_fields.items():
        if name == "case":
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
            if isinstance(value, bool):
                text = "true" if value else "false"
            elif isinstance(value, str):
                text = f'"{value}"'
            else:
                text = repr(value)
            comment = f.description or ""
            if rng:
                comment += f" Allowed: {', '.join(rng)}."
            out.append(f"{key} = {text}  # {comment}")
        _ = field
    return "\n".join(out) + "\n"
