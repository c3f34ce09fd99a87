"""A swimmer: the unicycle body, the sensors it carries and the controller that steers it."""

from __future__ import annotations

from dataclasses import dataclass, replace

from trailtrack.core.constants import OMEGA, SPEED
from trailtrack.core.validation import ParameterError, choice, positive, swimming_speed
from trailtrack.swimmer.controllers import Braitenberg, Controller, Proportional, TemporalDifference
from trailtrack.swimmer.sensors import Sensor

AGENTS: tuple[str, ...] = ("unicycle", "fish")
"""The bodies a swimmer can have: the kinematic unicycle, or the suite's three-link fish."""

STRATEGIES: tuple[str, ...] = (
    "excitatory",
    "inhibitory",
    "temporal-difference",
    "temporal-difference-inverse",
    "proportional",
)

TURBULENT_PLUMES: tuple[str, ...] = ("turbulent-plume", "turbulent-plume-plumetracknets")
"""The turbulent plumes, whose gradients are ill-defined: a learner reads the raw value there."""
PLUMES: tuple[str, ...] = ("laminar-plume", *TURBULENT_PLUMES)
"""The odor plumes: ``odor`` is what a sensor reads there unless told."""


def default_quantity(flow: str) -> str:
    """What a sensor reads in the field named ``flow`` (``flows.named.build_field``'s
    spelling) unless told: odor in the plumes, the flow speed elsewhere."""
    return "odor" if flow in PLUMES else "speed"


def default_reading(flow: str, strategy: str | None = None) -> str:
    """How a sensor reads unless told. A rule (``strategy``) reads what it acts on: the raw
    value for the temporal-difference rules (they compare it with itself ``tau`` ago), the
    gradient across the body for the others (they steer by its sign). A learner or a suite
    task (no ``strategy``) reads the gradient across the body, except in the turbulent plume,
    whose gradients are ill-defined: there it reads the raw value."""
    if strategy is not None:
        return "raw" if strategy.startswith("temporal-difference") else "transverse"
    return "raw" if flow in TURBULENT_PLUMES else "transverse"


@dataclass(frozen=True)
class Swimmer:
    """A kinematic unicycle of constant ``speed`` V whose sensors feed its controller."""

    controller: Controller
    sensors: tuple[Sensor, ...]
    speed: float = SPEED

    def __post_init__(self) -> None:
        swimming_speed(self.speed)
        if not isinstance(self.controller, Controller):
            raise ParameterError(
                "controller must be callable on (N, n_inputs) readings and have n_inputs and omega"
            )
        if len(self.sensors) != self.controller.n_inputs:
            raise ParameterError(
                f"the controller takes {self.controller.n_inputs} sensor readings but the swimmer "
                f"carries {len(self.sensors)} sensors"
            )

    @property
    def omega(self) -> float:
        """Maximum turn rate ``Omega``."""
        return self.controller.omega

    @property
    def turning_radius(self) -> float:
        """Dimensionless minimum turning radius ``V / (Omega L)``."""
        return self.speed / self.omega


def make_swimmer(
    strategy: str,
    sensor: Sensor,
    omega: float = OMEGA,
    speed: float = SPEED,
    tau: float = 0.5,
    gain: float = 1.0,
) -> Swimmer:
    """The swimmer of a named strategy (see :data:`STRATEGIES`) built around one sensor.

    The temporal-difference rules read ``sensor`` twice: now and ``tau`` later than its own delay.
    """
    choice("strategy", strategy, STRATEGIES)
    if strategy in ("excitatory", "inhibitory"):
        controller = Braitenberg(omega, excitatory=strategy == "excitatory")
        return Swimmer(controller, (sensor,), speed)
    if strategy == "proportional":
        return Swimmer(Proportional(omega, gain), (sensor,), speed)
    positive("temporal-difference delay tau", tau)
    earlier = replace(sensor, delay=sensor.delay + tau)
    controller = TemporalDifference(omega, inverse=strategy.endswith("inverse"))
    return Swimmer(controller, (sensor, earlier), speed)
