"""The problem file's blocks, as pydantic models (file units). The optimization's
`constraints` and `objective` blocks are assembled from the criteria's own blocks."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Discriminator, Field, Tag, create_model, model_validator

from .. import limits
from ..criteria import REGISTRY, Section
from ..io.yaml import type_name
from ..problem import SearchSettings
from .fields import (
    Angles3,
    Count,
    Direction,
    ExcitationFrequency,
    Frequency,
    Load3,
    LossFactor,
    Mass,
    Matrix3,
    MomentOfInertia,
    Name,
    NonNegativeNumber,
    Number,
    NumberOrVector,
    Point3,
    Points2,
    Positive3,
    PositiveNumber,
    ProductOfInertia,
    RotationalStiffness3,
    Seed,
    Sequence,
    Stiffness2,
    Stiffness3,
    StrictModel,
    Title,
    Vector3,
    count,
    finite_number,
    in_domain,
    name,
    vector,
)


class UnitsIn(StrictModel):
    length: Literal["mm"] = "mm"
    stiffness: Literal["N/mm"] = "N/mm"
    mass: Literal["kg"] = "kg"
    inertia: Literal["kg*m^2"] = "kg*m^2"
    angle: Literal["deg"] = "deg"
    rotational_stiffness: Literal["N*m/rad"] = "N*m/rad"


class InertiaIn(StrictModel):
    """Moments xx, yy, zz and products xy, xz, yz (which enter the tensor negated), or the
    tensor itself; `convert` checks that exactly one form is given."""

    xx: MomentOfInertia | None = None
    yy: MomentOfInertia | None = None
    zz: MomentOfInertia | None = None
    xy: ProductOfInertia | None = None
    xz: ProductOfInertia | None = None
    yz: ProductOfInertia | None = None
    tensor: Matrix3 | None = None


class BodyIn(StrictModel):
    mass: Mass
    cg: Point3
    inertia: InertiaIn


class OrientationIn(StrictModel):
    """One of three forms (`convert` checks that exactly one is given): direction angles (deg)
    between each local axis u, v, w and the vehicle X, Y, Z axes; the matrix whose rows are
    the local axes; or Euler angles (deg) about x, y, z with a `sequence` (see
    `mountopt.rotations`)."""

    u: Angles3 | None = None
    v: Angles3 | None = None
    w: Angles3 | None = None
    matrix: Matrix3 | None = None
    euler_deg: Angles3 | None = None
    sequence: Sequence | None = None


def _pair_of_names(value: Any) -> Any:
    if not isinstance(value, list | tuple) or len(value) != 2:
        count = len(value) if isinstance(value, list | tuple) else type_name(value)
        raise ValueError(f"expected two body names (or a body and 'ground'), got {count}")
    return tuple(name(item) for item in value)


# --- frequency-dependent elements ----------------------------------------------------------

TableLossFactor = (
    LossFactor | Annotated[tuple[float, float, float], vector(3, domain=limits.LOSS_FACTOR)]
)


class DynamicIn(StrictModel):
    """A measured table: at each frequency, the dynamic stiffness along u, v, w (N/mm) and
    the loss factor (one number for all axes, or one per axis)."""

    frequency_hz: Annotated[list[Frequency], Field(min_length=2)]
    stiffness: list[Stiffness3]
    loss_factor: list[TableLossFactor]


class HydraulicIn(StrictModel):
    """The fluid of a hydraulic mount along one local axis (its main rubber is the element's
    own stiffness and loss factor along that axis)."""

    axis: Literal["u", "v", "w"] = "w"
    k_f: Annotated[float, in_domain(limits.STIFFNESS), Field(gt=0)]  # N/mm: A_p^2 / C_1
    m_e: Mass  # kg: fluid inertance as an effective mass A_p^2 I_i
    c_e: NonNegativeNumber  # N s/mm: inertia-track damping A_p^2 R_i
    b_r: NonNegativeNumber = 0.0  # N s/mm: viscous damping of the main rubber


class MountIn(StrictModel):
    other_forms = (("rod", "a torque rod: name, connects, rod, loss_factor"),)

    name: Name
    connects: Annotated[tuple[str, str], BeforeValidator(_pair_of_names)]
    position: Point3
    stiffness: Stiffness3 | None = None  # required unless a `dynamic` table gives it
    orientation: OrientationIn | None = None
    loss_factor: LossFactor | None = None  # 0 unless given (or given by the table)
    dynamic: DynamicIn | None = None
    hydraulic: HydraulicIn | None = None
    static_stiffness: Stiffness3 | None = None  # default: stiffness / stiffness_ratio
    rotational_stiffness: RotationalStiffness3 = (0.0, 0.0, 0.0)  # N m/rad about u, v, w
    attachment_stiffness: Stiffness3 | None = None  # N/mm along u, v, w, in series


class RodGeometryIn(StrictModel):
    ends: Points2  # end 1 on connects[0], end 2 on connects[1]
    stiffness: Stiffness2  # N/mm, each end's bushing


class RodIn(StrictModel):
    name: Name
    connects: Annotated[tuple[str, str], BeforeValidator(_pair_of_names)]
    rod: RodGeometryIn
    loss_factor: LossFactor = 0.0


def _element_kind(value: Any) -> str:
    return "RodIn" if isinstance(value, dict) and "rod" in value else "MountIn"


# A mount entry with a `rod` key is a torque rod; the tags are the models' names, which error
# locations leave out.
ElementIn = Annotated[
    Annotated[MountIn, Tag("MountIn")] | Annotated[RodIn, Tag("RodIn")],
    Discriminator(_element_kind),
]


FreeDofs = Literal["all"] | list[Direction]


class VariantIn(StrictModel):
    free: dict[Name, FreeDofs]


Percentages = dict[Direction, Annotated[NonNegativeNumber, Field(le=100)]]


class ReferenceIn(StrictModel):
    frequencies_hz: dict[Direction, Frequency] = Field(default_factory=dict)
    decoupling_percent: Percentages = Field(default_factory=dict)
    optimized_decoupling_percent: Percentages = Field(default_factory=dict)


class VariableIn(StrictModel):
    path: str
    lower: NumberOrVector
    upper: NumberOrVector
    initial: NumberOrVector | None = None


def _section_model(section: Section, **core: Any) -> type[StrictModel]:
    """The block of a section: the keys of every registered criterion in it, and `core`."""
    fields = {c.key: (c.block, c.default) for c in REGISTRY if c.section is section}
    return create_model(f"{section.value.title()}In", __base__=StrictModel, **fields, **core)


ConstraintsIn = _section_model(Section.CONSTRAINT, mode_order=(list[Direction] | None, None))
ObjectiveIn = _section_model(Section.OBJECTIVE)


class SolverIn(StrictModel):
    name: str | None = None  # None: the transcription's default (optimize.DEFAULT_SOLVERS)
    transcription: Literal["full", "reduced"] | None = None  # None: optimize's default
    options: dict[str, Any] = Field(default_factory=dict)


_SEARCH = SearchSettings()


class SearchIn(StrictModel):
    """The global search of `solve` (see `problem.SearchSettings`); the defaults are its."""

    screen: count(0, limits.MAX_SCREEN) = _SEARCH.screen  # type: ignore[valid-type]
    starts: count(1, limits.MAX_STARTS) = _SEARCH.starts  # type: ignore[valid-type]
    hits: Count = _SEARCH.hits
    # relative: optima this close are one; wider would merge distinct ones
    tolerance: Annotated[PositiveNumber, Field(le=0.01)] = _SEARCH.tolerance
    seed: Seed = _SEARCH.seed
    time_s: PositiveNumber = _SEARCH.time_s


class RobustIn(StrictModel):
    """`optimization.robust`: the constraints in their first-order robust form against the
    file's `tolerances` (see `problem.RobustSettings`)."""

    method: Literal["worst_case", "sigma"] = "worst_case"
    k: PositiveNumber | None = None  # sigma only; default 3
    samples: count(0, limits.MAX_MONTE_CARLO_SAMPLES) = 10_000  # type: ignore[valid-type]
    seed: Seed = 0


class OptimizationIn(StrictModel):
    variant: Name | None = None
    frame: Literal["vehicle", "tra", "principal"] = "vehicle"  # of the decoupling rates
    variables: Annotated[list[VariableIn], Field(min_length=1)]
    constraints: ConstraintsIn = Field(default_factory=ConstraintsIn)  # type: ignore[valid-type]
    objective: ObjectiveIn = Field(default_factory=ObjectiveIn)  # type: ignore[valid-type]
    solver: SolverIn = Field(default_factory=SolverIn)
    search: SearchIn = Field(default_factory=SearchIn)
    robust: RobustIn | None = None


class LoadIn(StrictModel):
    force: Load3 = (0.0, 0.0, 0.0)
    moment: Load3 = (0.0, 0.0, 0.0)
    at: Point3 | None = None  # the force's point, in the file's length unit; default: the CG


class SingleExcitationIn(StrictModel):
    frequency_hz: ExcitationFrequency
    loads: Annotated[dict[Name, LoadIn], Field(min_length=1)]


# --- excitation by engine order over a speed range ------------------------------------------


def _tagged(number_tag: str, table_tag: str):
    """A number or a table, told apart by its type, so an error names one form only. The tags
    are names that the messages leave out of field paths (a type name and a model name)."""
    return Discriminator(lambda value: table_tag if isinstance(value, dict) else number_tag)


Rpm = Annotated[tuple[float, float], vector(2, minimum=0.0)]


class TorqueTableIn(StrictModel):
    rpm: Annotated[list[PositiveNumber], Field(min_length=2)]
    n_m: Annotated[list[NonNegativeNumber], Field(min_length=2)]


class ForceTableIn(StrictModel):
    rpm: Annotated[list[PositiveNumber], Field(min_length=2)]
    n: Annotated[list[NonNegativeNumber], Field(min_length=2)]


class TorqueIn(StrictModel):
    amplitude: Annotated[
        Annotated[NonNegativeNumber, Tag("float")] | Annotated[TorqueTableIn, Tag("TorqueTableIn")],
        _tagged("float", "TorqueTableIn"),
    ]
    about: CrankOrAxis
    phase_deg: Number = 0.0  # relative to the force


class UnbalanceIn(StrictModel):
    mass_kg: Mass  # reciprocating mass per cylinder
    crank_radius_mm: Annotated[float, in_domain(limits.COORDINATE), Field(gt=0)]
    rod_length_mm: Annotated[float, in_domain(limits.COORDINATE), Field(gt=0)]
    cylinders: Literal[4] = 4


class ForceIn(StrictModel):
    unbalance: UnbalanceIn | None = None
    amplitude: (
        Annotated[
            Annotated[NonNegativeNumber, Tag("float")]
            | Annotated[ForceTableIn, Tag("ForceTableIn")],
            _tagged("float", "ForceTableIn"),
        ]
        | None
    ) = None
    along: Vector3 = (0.0, 0.0, 1.0)  # the cylinder axis
    at: Point3 | None = None  # where it acts; default the CG


class OrderExcitationIn(StrictModel):
    rpm: Rpm
    order: PositiveNumber
    body: Name | None = None  # default: the powertrain
    torque: TorqueIn | None = None
    force: ForceIn | None = None

    @model_validator(mode="after")
    def _within_the_model(self) -> OrderExcitationIn:
        highest = self.order * max(self.rpm) / 60.0
        if highest > limits.FREQUENCY.upper:
            raise ValueError(
                f"order {self.order:g} at {max(self.rpm):g} rpm excites {highest:.4g} Hz, "
                f"above the {limits.FREQUENCY.upper:g} Hz a rigid-body model covers"
            )
        return self


ExcitationIn = Annotated[
    Annotated[SingleExcitationIn, Tag("SingleExcitationIn")]
    | Annotated[OrderExcitationIn, Tag("OrderExcitationIn")],
    Discriminator(
        lambda value: (
            "OrderExcitationIn"
            if isinstance(value, dict) and "rpm" in value
            else "SingleExcitationIn"
        )
    ),
]


def _powertrain_form(value: Any) -> Any:
    """`powertrain: engine` is short for `powertrain: {body: engine}`."""
    return {"body": name(value)} if isinstance(value, str) else value


class PowertrainIn(StrictModel):
    body: Name
    crank_axis: Vector3 | None = None  # vehicle axes; any length but 0


def _axis_form(value: Any) -> Any:
    """'crank', or a vector checked here: the union would report its first branch alone
    ("expected 'crank'") for a vector of the wrong length or out of its domain."""
    if value == "crank":
        return value
    if isinstance(value, list | tuple):
        return vector(3).func(value)
    raise ValueError(f"expected 'crank' or 3 numbers, got {type_name(value)} {value!r}")


CrankOrAxis = Annotated[Literal["crank"] | Vector3, BeforeValidator(_axis_form)]


class StaticTorqueIn(StrictModel):
    """A static torque about the crank axis (or `axis`), in N m."""

    body: Name | None = None  # default: the powertrain
    moment: Number
    axis: CrankOrAxis = "crank"


class PointLoadIn(StrictModel):
    force: Vector3 = (0.0, 0.0, 0.0)  # N
    moment: Vector3 = (0.0, 0.0, 0.0)  # N m
    at: Point3 | None = None  # the force's point, in the file's length unit; default: the CG


Limit3 = Positive3 | None


class LimitsIn(StrictModel):
    """The largest |local deflection| (mm) and |force| (N) along u, v, w, by mount name;
    `default` for every mount not named, `null` for none."""

    deflection_mm: dict[Name, Limit3] = Field(default_factory=dict)
    force_n: dict[Name, Limit3] = Field(default_factory=dict)


class LoadCaseIn(StrictModel):
    gravity: Vector3 | None = None  # in g, on every free body at its CG
    torque: StaticTorqueIn | None = None
    loads: dict[Name, PointLoadIn] = Field(default_factory=dict)
    limits: LimitsIn | None = None  # this case's own, mount by mount over the top-level ones


class StiffnessRatioIn(StrictModel):
    dynamic_to_static: PositiveNumber = 1.0


# --- tolerances of the parts ---------------------------------------------------------------


def _per_mount_form(value: Any) -> Any:
    """One number for every element, or a mapping by mount name (and `default`) of a number
    or [u, v, w] / [x, y, z]."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return {"default": value}
    if isinstance(value, dict):
        return value
    raise ValueError(
        f"expected a number (every element) or a mapping by mount name, got {type_name(value)}"
    )


def _per_axis(value: Any) -> float | tuple[float, float, float]:
    """One tolerance: a number for every axis, or three for u, v, w; none below 0."""
    if isinstance(value, list | tuple):
        if len(value) != 3:
            raise ValueError(f"expected a number or 3 numbers [u, v, w], got {len(value)}")
        numbers = tuple(finite_number(v) for v in value)
    else:
        numbers = (finite_number(value),)
    if any(n < 0 for n in numbers):
        raise ValueError(f"a tolerance must be at least 0, got {value}")
    return numbers[0] if len(numbers) == 1 else numbers  # type: ignore[return-value]


PerMount = Annotated[
    dict[Name, Annotated[Any, BeforeValidator(_per_axis)]], BeforeValidator(_per_mount_form)
]


class TolerancesIn(StrictModel):
    """The tolerances of the parts as built: +- percent of each element's stiffness along u,
    v, w, and +- mm of its position along x, y, z; uniform within them, or normal with the
    tolerance as 3 sigma."""

    stiffness_percent: PerMount = Field(default_factory=dict)
    distribution: Literal["uniform", "normal"] = "uniform"
    position_mm: PerMount | None = None


class ProblemIn(StrictModel):
    name: Title
    units: UnitsIn | None = None
    powertrain: Annotated[PowertrainIn, BeforeValidator(_powertrain_form)] | None = None
    stiffness_ratio: StiffnessRatioIn = Field(default_factory=StiffnessRatioIn)
    load_cases: dict[Name, LoadCaseIn] = Field(default_factory=dict)
    limits: LimitsIn | None = None
    tolerances: TolerancesIn | None = None
    bodies: Annotated[dict[Name, BodyIn], Field(min_length=1)]
    mounts: Annotated[list[ElementIn], Field(min_length=1)]
    variants: dict[Name, VariantIn] | None = None
    reference: dict[Name, ReferenceIn] = Field(default_factory=dict)
    optimization: OptimizationIn | None = None
    excitations: dict[Name, ExcitationIn] = Field(default_factory=dict)
    # Frequency-dependent elements: the modes' stiffness at this frequency (Hz); default: at
    # each mode's own frequency.
    modal_frequency_hz: Frequency | None = None


def model_names() -> set[str]:
    """Names of every model class, which pydantic puts into error locations."""
    found, pending = set(), [StrictModel]
    while pending:
        model = pending.pop()
        for subclass in model.__subclasses__():
            if subclass.__name__ not in found:
                found.add(subclass.__name__)
                pending.append(subclass)
    return found
