"""Controllers by name: ``make_controller(name, limits, room)``.

Names (``CONTROLLERS``): ``none`` (no redirection, resets only: the control
condition), ``original`` and ``original-multi`` (steer-to-center, dissertation
Fig. 65), ``potential-field`` (dissertation Ch. VI, laser only), ``s2c`` and
``s2o`` (RDWT/OpenRDW), ``apf-thomas`` (Thomas & Rosenberg 2019) and
``apf-messinger`` (Messinger et al. 2019).  Every controller takes the same
limits preset (limits.py) and the same reset strategy (resets.py).
"""

from __future__ import annotations

from collections.abc import Callable

from freewalk.errors import ConfigError
from freewalk.redirect.apf_bachmann import BachmannApfController
from freewalk.redirect.apf_messinger import MessingerApfController
from freewalk.redirect.apf_thomas import ThomasApfController
from freewalk.redirect.arc import ArcController
from freewalk.redirect.base import (
    Controller,
    Observation,
    RoomBoundary,
    Steering,
    UserMotion,
    boundary_of,
)
from freewalk.redirect.common import pose_room
from freewalk.redirect.limits import Limits, get_limits
from freewalk.redirect.lookahead import LookaheadController
from freewalk.redirect.original import OriginalConfig, OriginalController
from freewalk.redirect.potential_field import PotentialFieldController
from freewalk.redirect.resets import ResetConfig, Resetter
from freewalk.redirect.s2c import S2CController
from freewalk.redirect.s2o import S2OController
from freewalk.redirect.srl import Policy, SrlController, srl_network_width
from freewalk.world.floorplan import FloorPlan

CONTROLLERS = (
    "none",
    "original",
    "original-multi",
    "potential-field",
    "s2c",
    "s2o",
    "apf-thomas",
    "apf-messinger",
    "arc",
    "srl",
    "apf-bachmann",
    "lookahead",
)
ABSOLUTE = tuple(c for c in CONTROLLERS if c != "potential-field")


class NoRedirection:
    """The control condition: never rotates the world; resets from the pose like the others."""

    name = "none"
    needs_scan = False
    needs_pose = True

    def __init__(
        self, limits: Limits, room: RoomBoundary | None = None, resetter: Resetter | None = None
    ) -> None:
        self.limits = limits
        self.room = room
        self.resetter = resetter or Resetter()

    def reset_state(self) -> None:
        """Stateless."""

    def step(self, motion: UserMotion, obs: Observation) -> Steering:
        xy, heading, room = pose_room(self.name, self.room, obs, motion)
        if not room.contains(xy):
            return Steering(0.0, fault="outside-room")
        return Steering(0.0, reset=self.resetter.check_pose(xy, heading, room))


def make_controller(
    name: str,
    limits: str | Limits = "dissertation",
    room: FloorPlan | RoomBoundary | None = None,
    reset: str = "2:1",
    reset_buffer_m: float = 0.5,
    srl_policy: Callable[[int], Policy] | None = None,
) -> Controller:
    """A controller by name with the given limits preset, room and reset strategy.

    ``room`` (a FloorPlan, RoomBoundary or polygon) is required by the absolute
    controllers unless every Observation carries one; ``potential-field`` ignores it.
    ``srl_policy`` loads the SRL network for a room width: ``width_m -> policy``
    (e.g. ``functools.partial(sim.srl_net.load_srl_policy, models_dir)``).
    Unknown names or presets raise ConfigError.
    """
    lim = get_limits(limits)
    boundary = None if room is None else boundary_of(room)
    resetter = Resetter(ResetConfig(kind=reset, buffer_m=reset_buffer_m))
    if name == "none":
        return NoRedirection(lim, boundary, resetter)
    if name in ("original", "original-multi"):
        cfg = OriginalConfig(multiple_targets=name == "original-multi")
        return OriginalController(lim, boundary, cfg, resetter)
    if name == "potential-field":
        return PotentialFieldController(lim, resetter=resetter)
    if name == "s2c":
        return S2CController(lim, boundary, resetter=resetter)
    if name == "s2o":
        return S2OController(lim, boundary, resetter=resetter)
    if name == "apf-thomas":
        return ThomasApfController(lim, boundary, resetter=resetter)
    if name == "apf-messinger":
        return MessingerApfController(lim, boundary, resetter=resetter)
    if name == "srl":
        if srl_policy is None:
            raise ConfigError(
                "controller 'srl' needs OpenRDW's SRL networks: give their folder "
                "(--srl-models PATH; pip install 'freewalk[srl]')"
            )
        if boundary is None:
            raise ConfigError("controller 'srl' needs the room (give room=...)")
        policy = srl_policy(srl_network_width(boundary))
        return SrlController(lim, policy, boundary, resetter=resetter)
    if name == "apf-bachmann":
        return BachmannApfController(lim, boundary, resetter=resetter)
    if name == "lookahead":
        return LookaheadController(lim, boundary, resetter=resetter)
    if name == "arc":
        return ArcController(lim, boundary, resetter=resetter)
    raise ConfigError(f"unknown controller '{name}'; choose one of {', '.join(CONTROLLERS)}")
