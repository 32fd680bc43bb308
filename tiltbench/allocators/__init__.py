"""Allocators: the classical methods of the seeds, one result type and a registry.

Example::

    from tiltbench.allocators import make_allocator, available_allocators
    alloc = make_allocator("wls", vehicle)
    res = alloc.allocate(v, u0=u0, x=x, dt=0.002)
"""

# Importing the modules registers their allocators.
from tiltbench.allocators import (  # noqa: F401
    edms,
    mixer,
    neural,
    nullspace,
    pinv,
    qp,
    sqp,
    svd,
    wls,
)
from tiltbench.allocators.base import (
    REGISTRY,
    Allocator,
    WeightedAllocator,
    available_allocators,
    make_allocator,
    register,
    vehicle_defaults,
)
from tiltbench.allocators.result import STATUSES, AllocationResult
from tiltbench.allocators.wls import solve_wls
from tiltbench.plugins import load_group as _load_group


def _accept_allocator(obj: object) -> None:
    """A plugin's entry point: an Allocator subclass to register, or a module that did."""
    if isinstance(obj, type) and issubclass(obj, Allocator):
        register(obj)


_load_group("tiltbench.allocators", _accept_allocator)

__all__ = ["REGISTRY", "STATUSES", "AllocationResult", "Allocator", "WeightedAllocator",
           "available_allocators", "make_allocator", "register", "solve_wls",
           "vehicle_defaults"]
