"""Studies: many cases, each built from a configuration, run serially or on Dask.

* :mod:`.grid`: :func:`parameter_study`, the coupled steady state over every combination of a
  grid of configuration values, or over Latin-hypercube / Sobol samples of distributions
  (:func:`sample_points`), serial or on Dask; :func:`dataset`, the result as labelled data.
* :mod:`.inverse`: :func:`estimate_modulus`, the Young's modulus from an observed deformed
  contour (Gauss–Newton, with its confidence interval).

The pressure sweep of one case is :meth:`airwayfsi.Case.sweep` (:mod:`airwayfsi.coupling.sweep`):
it reuses one assembled case, so it sits below the cases.
"""

from .grid import (
    RESULT_KEYS,
    RESULT_UNITS,
    Distribution,
    StudyPoint,
    StudyResult,
    dataset,
    grid_points,
    parameter_study,
    run_point,
    sample_points,
)
from .inverse import InverseError, ModulusEstimate, deformed_surface, estimate_modulus

__all__ = ["RESULT_KEYS", "RESULT_UNITS", "Distribution", "InverseError", "ModulusEstimate",
           "StudyPoint", "StudyResult", "dataset", "deformed_surface", "estimate_modulus",
           "grid_points", "parameter_study", "run_point", "sample_points"]
