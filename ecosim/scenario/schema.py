"""The scenario schema: every field, its default, its range and its meaning.

A minimal scenario is a few lines because every field has a default; ``docs/scenarios.md``
is generated from the descriptions here.  Units: metres, seconds (simulated), charge as a
fraction of a full battery (0..1), rates per simulated second.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from learning.checks import at_least, at_most
from learning.episodes import SECTION_7, check_order
from learning.records import check_printable

__all__ = [
    "Adversaries",
    "Bots",
    "ControllerSpec",
    "Emf",
    "EpisodeRule",
    "Lightning",
    "Output",
    "PowerLine",
    "Scenario",
    "Speeds",
    "Storms",
    "Sunlight",
    "SwarmRule",
    "Tower",
    "Wind",
    "World",
]


class Section(BaseModel):
    """Base of every section: unknown keys are refused, values are validated on assignment.

    A validator that checks a combination of fields raises ``ValueError("key: ...")``
    starting with the key path (relative to its section) it blames, so that the loader
    points at that key's line in the file.  Every number must be finite (``.inf`` and
    ``.nan`` are refused) and lie in the range its field documents: ranges are chosen so
    that the simulation can honour any value in them (no event rate or time step that
    would stall it, no size that would not fit in memory).
    """

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False,
                              allow_inf_nan=False)


# The ranges of the kinds of quantity found in many sections, each written once.
def _fraction(default: float, description: str, *, positive: bool = False) -> Any:
    """A chance, or a share of a whole (charge, cloud cover): in [0, 1], (0, 1] if
    ``positive``."""
    if positive:
        return Field(default, gt=0, le=1, description=description)
    return Field(default, ge=0, le=1, description=description)


def _rate(default: float, description: str) -> Any:
    """Events (Poisson) or charge per second: in [0, 100], 0 never, 100 as fast as the
    simulation honours."""
    return Field(default, ge=0, le=100, description=description)


def _distance(default: float, description: str) -> Any:
    """A range or radius (m): in (0, 1e5]."""
    return Field(default, gt=0, le=1e5, description=description)


def _mean_time(default: float, description: str) -> Any:
    """A mean duration (s): in (0, 1e7]."""
    return Field(default, gt=0, le=1e7, description=description)


class Tower(Section):
    """One hydro tower (Fig. 5)."""

    x: float = Field(description="East coordinate of the tower's foot (m).")
    y: float = Field(description="North coordinate of the tower's foot (m).")
    height: float = Field(30.0, gt=0, le=1000,
                          description="Height of the apex above ground (m).")


class PowerLine(Section):
    """A power line: a sequence of towers; a sky wire joins consecutive apexes."""

    name: str | None = Field(None, description="Optional label of the line.")
    towers: list[Tower] = Field(min_length=2, max_length=10_000,
                                description="Towers in order along the line (at least 2).")


def _default_lines() -> list[PowerLine]:
    return [
        PowerLine(name="north", towers=[Tower(x=100.0 + 150.0 * i, y=350.0) for i in range(6)]),
        PowerLine(name="south", towers=[Tower(x=100.0 + 150.0 * i, y=650.0) for i in range(6)]),
    ]


class World(Section):
    """The plane the ecosystem lives on, and its power lines."""

    width: float = Field(1000.0, gt=0, le=1e6,
                         description="Extent east-west (m); x in [0, width].")
    height: float = Field(1000.0, gt=0, le=1e6,
                          description="Extent north-south (m); y in [0, height].")
    lines: list[PowerLine] = Field(
        default_factory=_default_lines, max_length=10_000,
        description="Power lines (default: two parallel lines of 6 towers). An empty list is "
                    "allowed, as a control: no tower or wire, so bots only roam, swarm, recharge "
                    "and meet adversaries; lightning (which strikes near lines) and EMF faults "
                    "never happen.")
    inspection_interval: float = Field(
        60.0, ge=0.1, le=1e7,
        description="A tower needs inspection again this long after its last one (s).")
    tower_detect_range: float = Field(
        25.0, gt=0, le=1e4,
        description="A swarm detects a tower within this distance (m) (Table 4, states 10, 13).")

    @model_validator(mode="after")
    def _towers_inside(self) -> World:
        """Every tower lies inside the world: 0 <= x <= width and 0 <= y <= height."""
        for i, line in enumerate(self.lines):
            for j, t in enumerate(line.towers):
                if not (0 <= t.x <= self.width and 0 <= t.y <= self.height):
                    raise ValueError(
                        f"lines.{i}.towers.{j}: expected a tower inside the world "
                        f"[0, {self.width:g}] x [0, {self.height:g}] (got ({t.x:g}, {t.y:g}))"
                    )
        return self


class Sunlight(Section):
    """Sunlight with a day cycle and cloud cover (Table 4: weak / plenty of sunlight)."""

    day_length: float = Field(120.0, ge=1, le=1e7,
                              description="Length of one day-night cycle (s).")
    start_phase: float = _fraction(0.25, "Phase of the day at t = 0 (0 midnight, 0.5 noon).")
    peak: float = _fraction(1.0, "Irradiance at noon under a clear sky (0..1).", positive=True)
    cloud_mean: float = _fraction(0.3, "Mean cloud cover (0 clear .. 1 overcast).")
    cloud_change_rate: float = _rate(0.05, "Rate at which cloud cover changes regime (per s).")
    weak_threshold: float = _fraction(0.35, "Irradiance below this is 'weak sunlight'.")


class Wind(Section):
    """Wind with gusts; high winds endanger bots on wires."""

    mean: float = Field(4.0, ge=0, le=200, description="Mean wind speed outside storms (m/s).")
    gust_rate: float = _rate(0.1, "Gusts per second (Poisson).")
    gust_strength: float = Field(8.0, ge=0, le=200,
                                 description="Mean extra speed of a gust (m/s).")
    gust_duration: float = Field(1.0, gt=0, le=1e6, description="Mean duration of a gust (s).")
    high_threshold: float = Field(14.0, gt=0, le=500,
                                  description="Wind at or above this is 'high winds' (m/s).")
    blow_off_chance: float = _fraction(
        0.02, "Chance per second that high winds knock a bot off a wire.")
    fall_kill_chance: float = _fraction(
        0.5, "Chance that a bot knocked off a wire by the wind is destroyed by the fall.")


class Storms(Section):
    """Storms raise the wind and bring lightning."""

    rate: float = _rate(1 / 120, "Storms per second (Poisson); 0 disables storms.")
    duration: float = _mean_time(25.0, "Mean storm duration (s, exponential).")
    intensity: float = Field(12.0, ge=0, le=200, description="Extra wind during a storm (m/s).")


class Lightning(Section):
    """Lightning strikes during storms, near towers and wires (§14)."""

    strike_rate: float = _rate(0.5, "Strikes per second during a storm (Poisson).")
    danger_radius: float = _distance(
        60.0, "Swarms within this distance of a strike are in danger (m).")
    warning_time: float = Field(2.0, ge=0, le=1e5,
                                description="How long a strike zone stays dangerous (s).")
    damage: float = _fraction(0.3, "Charge lost by a bot on a wire or tower inside the radius.")
    kill_chance: float = _fraction(
        0.1, "Chance that a bot on a wire inside the radius is destroyed.")
    near_line_spread: float = Field(30.0, ge=0, le=1e5,
                                    description="Spread of strike positions about the lines (m).")


class Emf(Section):
    """Electromagnetic-field faults on the lines, detectable within range."""

    fault_rate: float = _rate(1 / 90, "Faults per second over all lines (Poisson).")
    duration: float = _mean_time(30.0, "Mean fault duration (s).")
    detect_range: float = _distance(
        40.0, "A swarm on or near a line detects a fault within this distance (m).")


class Adversaries(Section):
    """A population of animal adversaries that roam and hunt bots on the ground."""

    kind: str = Field("fox", description="Label of the kind (written in trajectories).")
    count: int = Field(3, ge=0, le=100_000, description="How many.")
    speed: float = Field(3.0, ge=0, le=100, description="Roaming and hunting speed (m/s).")
    sensor_range: float = _distance(50.0, "Hunts bots on the ground within this distance (m).")
    attack_range: float = _distance(3.0, "Attacks bots within this distance (m).")
    attack_drain: float = _fraction(0.05, "Charge drained per attack from each bot in range.")
    attack_interval: float = Field(0.5, ge=0.01, le=1e6,
                                   description="Time between attacks (s).")
    kill_chance: float = _fraction(0.05, "Chance that an attack destroys a bot.")


class Speeds(Section):
    """Crawling speeds (m/s) on each kind of support."""

    ground: float = Field(1.5, gt=0, le=100, description="On the ground.")
    tower: float = Field(3.0, gt=0, le=100, description="Up and down a tower.")
    wire: float = Field(1.0, gt=0, le=100, description="Along a sky wire.")


class SwarmRule(Section):
    """When bots form, merge and disperse swarms."""

    min_size: int = Field(
        2, ge=2, le=1_000_000,
        description="Bots in range of each other form a swarm from this many (thesis: two).")
    max_size: int = Field(8, ge=2, le=1_000_000,
                          description="A swarm over this size disperses.")
    disperse_time: float = Field(
        3.0, ge=0, le=1e6,
        description="After a dispersal the bots move apart and join no swarm for this long (s).")

    @model_validator(mode="after")
    def _ordered(self) -> SwarmRule:
        """``max_size`` is at least ``min_size``."""
        at_least("max_size", self.max_size, "min_size", self.min_size)
        return self


class Bots(Section):
    """The bot population."""

    count: int = Field(40, ge=0, le=10_000_000, description=(
        "Bots at the start (a run whose bots would not fit in this machine's memory is "
        "refused before it starts, with the estimate)."))
    initial_charge: float = _fraction(0.8, "Battery charge at the start (0..1).")
    initial_charge_spread: float = _fraction(0.15, "Uniform spread about the initial charge.")
    low_charge_threshold: float = _fraction(
        0.3, "Average swarm charge below this is 'low energy' (Tables 4, 6).")
    sensor_range: float = _distance(
        30.0, "Detects bots, adversaries and towers within this distance (m).")
    speed: Speeds = Field(default_factory=Speeds, description="Crawling speeds.")
    solar_recharge: float = _rate(
        0.04, "Charge gained per second in full sunlight while recharging.")
    passive_solar: float = _fraction(
        0.5, "Fraction of the solar gain collected while doing anything but Recharge or "
             "Shut down (the cells are always in the light; Recharge turns them to the sun).")
    idle_drain: float = _rate(0.002, "Charge lost per second when idle.")
    move_drain: float = _rate(0.006, "Charge lost per second when crawling.")
    dormant_removal: float = _mean_time(
        90.0, "A shut-down bot with no charge is removed after this long (s).")
    wake_charge: float = _fraction(
        0.1, "A shut-down bot recharging in sunlight wakes up at this charge.", positive=True)
    rapid_speed_factor: float = Field(
        2.0, ge=1, le=100, description="'Search rapid' moves this many times faster than 'search'.")
    rapid_drain_factor: float = Field(
        3.0, ge=1, le=100,
        description="'Search rapid' drains this many times more charge than crawling.")
    swarm: SwarmRule = Field(default_factory=SwarmRule, description="Swarm formation rules.")
    spawn_area: Literal["uniform", "near_lines"] = Field("uniform", description="Where bots start.")
    arrival_rate: float = Field(
        0.0, ge=0, le=1000,
        description="New bots arriving per second (Poisson), placed like the first ones; 0: none.")


class EpisodeRule(Section):
    """Episode lengths: uniform over min, min+step, ..., max (§7: [2 s, 4 s] in 200 ms)."""

    min: float = Field(SECTION_7[0], ge=0.001, le=1e6, description="Shortest episode (s).")
    max: float = Field(SECTION_7[1], ge=0.001, le=1e6, description="Longest episode (s).")
    step: float = Field(SECTION_7[2], ge=0.001, le=1e6, description="Granularity (s).")

    @model_validator(mode="after")
    def _ordered(self) -> EpisodeRule:
        """``max`` is at least ``min``."""
        check_order(self.min, self.max)
        return self


class ControllerSpec(Section):
    """The learning method each swarm's Controller runs (``learning.make(method, **params)``)."""

    method: str = Field(
        "irc", description="Method name known to learning.make (random irc rcrc ac acrc mc toe "
                           "eoe, baselines).")
    params: dict[str, Any] = Field(default_factory=dict,
                                   description="The method's hyperparameters.")
    decide_by_reward: bool = Field(
        False, description="Ethogram d = 1 when r >= r_ref instead of by the choice.")


class Output(Section):
    """What a run writes."""

    dir: str = Field("runs", description="Parent folder of run directories.")
    ethograms: bool = Field(True, description="Write one Parquet ethogram per episode.")
    trajectory_interval: float = Field(
        1.0, ge=0, le=1e7,
        description="Sample bot and adversary positions this often (s, 0 or at least 0.01); "
                    "0 disables.")
    events: bool = Field(
        True, description="Write events.parquet: storms, strikes, faults, attacks, deaths, "
                          "swarm changes, inspections (docs/ecosystem.md).")

    @model_validator(mode="after")
    def _sampling(self) -> Output:
        """``trajectory_interval`` is 0 (off) or at least 0.01 s."""
        if 0 < self.trajectory_interval < 0.01:
            raise ValueError("trajectory_interval: expected 0 (off) or at least 0.01 s "
                             f"(got {self.trajectory_interval:g})")
        return self


class Scenario(Section):
    """A whole ecosystem scenario."""

    name: str = Field("unnamed", min_length=1, max_length=200,
                      description="Scenario name (in manifests and file metadata); printable "
                                  "characters only.")
    description: str = Field("", description="Free text.")
    seed: int = Field(0, ge=0, description="Seed of every random stream of the run.")
    duration: float = Field(120.0, gt=0, le=1e8,
                            description="Simulated time to run (s, at most 1e8: three years).")
    decision_step: float = Field(0.2, ge=0.001, le=1e6,
                                 description="Time between swarm decisions (s).")
    episode: EpisodeRule = Field(default_factory=EpisodeRule, description="Episode lengths.")
    world: World = Field(default_factory=World, description="The world and its power lines.")
    sunlight: Sunlight = Field(default_factory=Sunlight, description="Sunlight.")
    wind: Wind = Field(default_factory=Wind, description="Wind.")
    storms: Storms = Field(default_factory=Storms, description="Storms.")
    lightning: Lightning = Field(default_factory=Lightning, description="Lightning.")
    emf: Emf = Field(default_factory=Emf, description="EMF faults.")
    adversaries: list[Adversaries] = Field(default_factory=lambda: [Adversaries()],
                                           description="Adversary populations.")
    bots: Bots = Field(default_factory=Bots, description="The bot population.")
    controller: ControllerSpec = Field(default_factory=ControllerSpec,
                                       description="Learning method.")
    output: Output = Field(default_factory=Output, description="Output options.")
    vision: dict[str, Any] | None = Field(
        None, description="Optional tracker section (see docs/vision.md); with it `ecosim run` "
                          "also starts the tracker.")

    @field_validator("name")
    @classmethod
    def _printable(cls, v: str) -> str:
        return check_printable(v)  # no terminal escapes echoed from a name

    @model_validator(mode="after")
    def _steps_fit(self) -> Scenario:
        """``decision_step`` is at most ``episode.min`` (an episode holds a decision)."""
        at_most("decision_step", self.decision_step, "episode.min", self.episode.min, unit="s")
        return self
