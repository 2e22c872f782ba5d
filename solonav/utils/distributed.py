"""Ray, the optional ``[distributed]`` extra: one way to connect to it, with a clear error when it is missing."""

from __future__ import annotations

import os

from solonav.utils.validation import ConfigError


def connect_ray(address: str, *, tune: bool = False):
    """The ``ray`` module, connected: ``"local"`` starts Ray on this machine, anything else is a cluster address.

    An already initialised Ray is used as it is. ``tune`` also checks that Ray Tune imports.
    """
    try:
        import ray

        if tune:
            import ray.tune  # noqa: F401
    except ImportError as error:  # pragma: no cover - depends on the optional extra
        what = "Ray Tune" if tune else "Ray"
        raise ConfigError(f"--ray needs {what}: pip install 'solonav[distributed]'") from error
    if not ray.is_initialized():
        if address == "local":
            ray.init(num_cpus=os.cpu_count() or 1, include_dashboard=False, log_to_driver=False,
                     configure_logging=False)
        else:
            ray.init(address=address, log_to_driver=False)
    return ray
