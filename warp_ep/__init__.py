"""warp_ep: a batched Warp simulator of the Equilibrium-Point model of human movement.

The small public API: :func:`get_model` (models by name), :mod:`warp_ep.plan` (EP planning),
:class:`Batch` (N instances of a model) and :func:`simulate` (integrate them in a
:class:`Scene`: ground, fall test, objects; :class:`Ground` and :class:`FallTest` are two of
its pieces), :func:`run_reach` (plan + simulate + score), :mod:`warp_ep.scores`, and the sweep
API (:mod:`warp_ep.sweep`: ``open_sweep``, ...)::

    import warp_ep

    batch = warp_ep.Batch.build(warp_ep.get_model("humanoid-walk"), ep_q)
    traj = warp_ep.simulate(batch, warp_ep.Scene(ground=warp_ep.Ground()), duration=2.0)

``Batch``, ``simulate``, ``Scene``, ``Ground`` and ``FallTest`` are loaded on first use, so
that ``import warp_ep`` stays as quick as importing the models (none of them starts Warp).
"""

from typing import TYPE_CHECKING

from .errors import InputError, ModelError, WarpEPError
from .models import get_model, model_names

if TYPE_CHECKING:  # what the lazy names below are, for type checkers and editors
    from .batch import Batch, simulate
    from .scene import FallTest, Ground, Scene

__version__ = "0.1.0"

#: public names and the module that defines each, imported by __getattr__ on first use
_LAZY = {"Batch": "batch", "simulate": "batch", "Scene": "scene", "Ground": "scene",
         "FallTest": "scene"}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


def run_reach(*args, **kwargs):
    """See :func:`warp_ep.reach.run_reach`."""
    from .reach import run_reach as _run_reach

    return _run_reach(*args, **kwargs)


__all__ = ["get_model", "model_names", "Batch", "simulate", "Scene", "Ground", "FallTest",
           "run_reach", "InputError", "ModelError", "WarpEPError"]
