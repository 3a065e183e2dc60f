"""Figures. Each function takes results (arrays, solutions, sweeps) and returns a matplotlib
Figure; none solves anything, none shows anything (the Agg backend). :func:`save` writes a PNG.

=====================  =========================================================
:mod:`.coupled`        one coupled steady state: wall, pressure
:mod:`.fluid`          a fluid solution: pressure and gap, wall shear, velocity profiles
:mod:`.sweep`          a Δp sweep: the paper's figures 8 and 9
:mod:`.invitro`        the cylinder at rest and deformed (figures 6 and 7)
:mod:`.palate`         the velum at rest and deformed (figure 10)
:mod:`.sensitivity`    the reproduction's sensitivity panel
:mod:`.sobol`          Sobol indices (S1, ST with confidence) per parameter and output
:mod:`.solid_models`   linear against large-deformation solid
:mod:`.pcrit`          the passive critical closing pressure
:mod:`.inverse`        the modulus estimated from an observed contour
=====================  =========================================================

A new family of figures is one module here.
"""

from ._common import MODEL_LABELS, save
from .coupled import pressure_figure, wall_figure
from .fluid import fluid_figure, velocity_profiles_figure, wall_shear_figure
from .inverse import modulus_fit_figure
from .invitro import cylinder_figure, setup_variants_figure
from .palate import velum_figure
from .pcrit import (
    clinical_pcrit_figure,
    closed_state_figure,
    passive_pcrit_figure,
    pcrit_sensitivity_figure,
)
from .sensitivity import sensitivity_figure
from .sobol import sobol_figure
from .solid_models import solid_model_figure
from .surgery import OperatedShape, surgery_flow_figure, surgery_shapes_figure
from .sweep import constriction_comparison_figure, constriction_figure, flow_rate_figure

__all__ = [
    "MODEL_LABELS",
    "OperatedShape",
    "constriction_comparison_figure",
    "constriction_figure",
    "cylinder_figure",
    "setup_variants_figure",
    "flow_rate_figure",
    "fluid_figure",
    "modulus_fit_figure",
    "clinical_pcrit_figure",
    "closed_state_figure",
    "passive_pcrit_figure",
    "pcrit_sensitivity_figure",
    "pressure_figure",
    "save",
    "sensitivity_figure",
    "sobol_figure",
    "solid_model_figure",
    "surgery_flow_figure",
    "surgery_shapes_figure",
    "velocity_profiles_figure",
    "velum_figure",
    "wall_figure",
    "wall_shear_figure",
]
