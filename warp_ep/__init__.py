"""warp_ep: a batched Warp simulator of the Equilibrium-Point model of human movement.

The small public API: :func:`get_model` (models by name), :mod:`warp_ep.plan` (EP planning),
:class:`~warp_ep.batch.Batch` and :func:`~warp_ep.batch.simulate`, :func:`run_reach`
(plan + simulate + score), :mod:`warp_ep.scores`, and the sweep API (:func:`open_sweep`, ...).
"""

from .errors import InputError, ModelError, WarpEPError
from .models import get_model, model_names

__version__ = "0.1.0"


def run_reach(*args, **kwargs):
    """See :func:`warp_ep.reach.run_reach`."""
    from .reach import run_reach as _run_reach

    return _run_reach(*args, **kwargs)


__all__ = ["get_model", "model_names", "run_reach", "InputError", "ModelError", "WarpEPError"]
