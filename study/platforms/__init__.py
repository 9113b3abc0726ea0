"""Crowd platforms, one module each (`mturk`: the paper's; `prolific`, through the study server),
behind one class (`base.Platform`) and one registry: `get_platform(name)`, `register_platform(platform)` at run time, and platforms another
package declares under the entry-point group `gesture_study.platforms`."""

from core.registry import Registry
from study.platforms.base import Arrival, Platform, plain_id

PLATFORMS = Registry("platform", "gesture_study.platforms", {"mturk": "study.platforms.mturk:MTURK",
                                                                  "prolific": "study.platforms.prolific:PROLIFIC"})


def get_platform(name: str, where: str | None = None) -> Platform:
    """The platform called `name` (a UserError lists those there are)."""
    return PLATFORMS.get(name, where)


def register_platform(platform: Platform) -> Platform:
    """Make `platform` (an instance or a class) known by its name, for this process."""
    return PLATFORMS.register(platform() if isinstance(platform, type) else platform)


__all__ = ["PLATFORMS", "Arrival", "plain_id", "Platform", "get_platform", "register_platform"]
