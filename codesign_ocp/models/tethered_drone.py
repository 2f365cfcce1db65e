"""Registry name ``tethered_drone``: the component lives in ``models/drone/component.py``."""

from .drone.component import build  # noqa: F401  (importing registers the component)
