"""The problem file: YAML in engineering units, validated into an SI `Problem`.

Every error names the field it concerns (`mounts[1].stiffness: expected 3 numbers, got 2`) and,
where the file has it, the line. YAML is read with the safe loader only, and a key given twice
in one mapping is an error rather than silently overwritten.
"""

from __future__ import annotations

import difflib
import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)

from .errors import InputError, field_message
from .problem import (
    DIRECTIONS,
    GROUND,
    INERTIA_KEYS,
    Body,
    DesignVariable,
    Excitation,
    Load,
    Mount,
    Optimization,
    Problem,
    Reference,
    Variant,
)

MM = 1e-3  # m per mm
N_PER_MM = 1e3  # N/m per N/mm
ORTHONORMAL_TOLERANCE = 0.02  # on |T T' - I|; allows angles rounded to about a degree
NAME_PATTERN = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_-]*$")


# --- scalar and vector field types -------------------------------------------------------


def _type_name(value: Any) -> str:
    if value is None:
        return "nothing"
    return {bool: "true/false", str: "text", dict: "a mapping", list: "a list"}.get(
        type(value), type(value).__name__
    )


def _finite_number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"expected a number, got {_type_name(value)} {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"expected a finite number, got {value!r}")
    return float(value)


def _vector(length: int, *, minimum: float | None = None):
    def validate(value: Any) -> tuple[float, ...]:
        if not isinstance(value, list | tuple):
            raise ValueError(f"expected {length} numbers, got {_type_name(value)} {value!r}")
        if len(value) != length:
            raise ValueError(f"expected {length} numbers, got {len(value)}")
        numbers = tuple(_finite_number(item) for item in value)
        if minimum is not None and any(number < minimum for number in numbers):
            raise ValueError(f"expected numbers >= {minimum:g}, got {list(numbers)}")
        return numbers

    return BeforeValidator(validate)


def _name(value: Any) -> str:
    if not isinstance(value, str) or not NAME_PATTERN.match(value):
        raise ValueError(
            f"expected a name of letters, digits, '_' or '-' (no dots or spaces), got {value!r}"
        )
    return value


Number = Annotated[float, BeforeValidator(_finite_number)]
PositiveNumber = Annotated[float, BeforeValidator(_finite_number), Field(gt=0)]
NonNegativeNumber = Annotated[float, BeforeValidator(_finite_number), Field(ge=0)]
Vector3 = Annotated[tuple[float, float, float], _vector(3)]
Stiffness3 = Annotated[tuple[float, float, float], _vector(3, minimum=0.0)]
Name = Annotated[str, BeforeValidator(_name)]
Direction = Literal["x", "y", "z", "rx", "ry", "rz"]


class StrictModel(BaseModel):
    """Unknown keys are errors, with a suggestion for the likely typo."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _no_unknown_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            allowed = list(cls.model_fields)
            for key in data:
                if key not in allowed:
                    close = difflib.get_close_matches(str(key), allowed, n=1)
                    hint = f" (did you mean '{close[0]}'?)" if close else ""
                    raise ValueError(
                        f"unknown key '{key}'{hint}; allowed keys: {', '.join(allowed)}"
                    )
        return data


# --- the file's sections --------------------------------------------------------------------


class UnitsIn(StrictModel):
    length: Literal["mm"] = "mm"
    stiffness: Literal["N/mm"] = "N/mm"
    mass: Literal["kg"] = "kg"
    inertia: Literal["kg*m^2"] = "kg*m^2"
    angle: Literal["deg"] = "deg"


class InertiaIn(StrictModel):
    xx: PositiveNumber
    yy: PositiveNumber
    zz: PositiveNumber
    xy: Number = 0.0
    xz: Number = 0.0
    yz: Number = 0.0


class BodyIn(StrictModel):
    mass: PositiveNumber
    cg: Vector3
    inertia: InertiaIn


class OrientationIn(StrictModel):
    """Direction angles (deg) between each local axis and the vehicle X, Y and Z axes."""

    u: Vector3
    v: Vector3
    w: Vector3


def _pair_of_names(value: Any) -> Any:
    if not isinstance(value, list | tuple) or len(value) != 2:
        count = len(value) if isinstance(value, list | tuple) else _type_name(value)
        raise ValueError(f"expected two body names (or a body and 'ground'), got {count}")
    return tuple(_name(item) for item in value)


class MountIn(StrictModel):
    name: Name
    connects: Annotated[tuple[str, str], BeforeValidator(_pair_of_names)]
    position: Vector3
    stiffness: Stiffness3
    orientation: OrientationIn | None = None
    loss_factor: NonNegativeNumber = 0.0


FreeDofs = Literal["all"] | list[Direction]


class VariantIn(StrictModel):
    free: dict[Name, FreeDofs]


Percentages = dict[Direction, Annotated[NonNegativeNumber, Field(le=100)]]


class ReferenceIn(StrictModel):
    frequencies_hz: dict[Direction, PositiveNumber] = Field(default_factory=dict)
    decoupling_percent: Percentages = Field(default_factory=dict)
    optimized_decoupling_percent: Percentages = Field(default_factory=dict)


NumberOrVector = Annotated[float, BeforeValidator(_finite_number)] | list[Number]


class VariableIn(StrictModel):
    path: str
    lower: NumberOrVector
    upper: NumberOrVector
    initial: NumberOrVector | None = None


class ConstraintsIn(StrictModel):
    frequency_band_hz: Annotated[tuple[float, float], _vector(2, minimum=0.0)] | None = (5.0, 15.0)
    min_separation_hz: NonNegativeNumber | None = 1.0
    mode_order: list[Direction] | None = None


class DecouplingIn(StrictModel):
    weight: NonNegativeNumber = 1.0


class BodyResponseIn(StrictModel):
    weight: NonNegativeNumber = 0.0
    excitation: Name | None = None
    body: Name | None = None


class ObjectiveIn(StrictModel):
    decoupling: DecouplingIn = Field(default_factory=DecouplingIn)
    body_response: BodyResponseIn = Field(default_factory=BodyResponseIn)


class SolverIn(StrictModel):
    name: str = "ipopt"
    options: dict[str, Any] = Field(default_factory=dict)


class OptimizationIn(StrictModel):
    variant: Name | None = None
    variables: Annotated[list[VariableIn], Field(min_length=1)]
    constraints: ConstraintsIn = Field(default_factory=ConstraintsIn)
    objective: ObjectiveIn = Field(default_factory=ObjectiveIn)
    solver: SolverIn = Field(default_factory=SolverIn)


class LoadIn(StrictModel):
    force: Vector3 = (0.0, 0.0, 0.0)
    moment: Vector3 = (0.0, 0.0, 0.0)


class ExcitationIn(StrictModel):
    frequency_hz: PositiveNumber
    loads: Annotated[dict[Name, LoadIn], Field(min_length=1)]


class ProblemIn(StrictModel):
    name: str
    units: UnitsIn | None = None
    powertrain: Name | None = None
    bodies: Annotated[dict[Name, BodyIn], Field(min_length=1)]
    mounts: Annotated[list[MountIn], Field(min_length=1)]
    variants: dict[Name, VariantIn] | None = None
    reference: dict[Name, ReferenceIn] = Field(default_factory=dict)
    optimization: OptimizationIn | None = None
    excitations: dict[Name, ExcitationIn] = Field(default_factory=dict)


# --- YAML reading ---------------------------------------------------------------------------


# libyaml's parser where PyYAML has it (its wheels do): parsing is about 10x faster, which is
# most of a small command's run time. Both are safe loaders: no arbitrary objects.
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _UniqueKeyLoader(_SAFE_LOADER):  # type: ignore[misc, valid-type]
    """The safe loader, refusing a key given twice in one mapping."""

    def construct_mapping(self, node, deep=False):
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    f"key '{key}' appears twice (first on line {seen[key] + 1})",
                    key_node.start_mark,
                )
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


def _line_index(node: yaml.Node | None, path: tuple = ()) -> dict[tuple, int]:
    """The 1-based line on which each field path starts, from the YAML node tree."""
    lines: dict[tuple, int] = {}
    if node is None:
        return lines
    lines[path] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            child = (*path, key_node.value)
            lines.update(_line_index(value_node, child))
            lines[child] = key_node.start_mark.line + 1
    elif isinstance(node, yaml.SequenceNode):
        for index, item in enumerate(node.value):
            lines.update(_line_index(item, (*path, index)))
    return lines


def read_yaml(text: str, source: str) -> tuple[Any, dict[tuple, int]]:
    loader = _UniqueKeyLoader(text)
    try:
        node = loader.get_single_node()  # one parse gives the values and their lines
        document = None if node is None else loader.construct_document(node)
        lines = _line_index(node)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(error, "problem", None) or str(error)
        raise InputError([f"{source}: YAML syntax error{where}: {problem}"]) from None
    finally:
        loader.dispose()
    if not isinstance(document, dict):
        raise InputError(
            [f"{source}: expected a mapping of fields at the top, got {_type_name(document)}"]
        )
    return document, lines


# --- errors ---------------------------------------------------------------------------------


def format_path(location: tuple) -> str:
    text = ""
    for part in location:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text


def _located(location: tuple, message: str, lines: dict[tuple, int]) -> str:
    for depth in range(len(location), -1, -1):
        if location[:depth] in lines:
            message = f"{message} (line {lines[location[:depth]]})"
            break
    return field_message(format_path(location), message)


def _pydantic_location(location: tuple) -> tuple:
    """Drops pydantic's internal steps (union branches, validator names) from a location."""
    cleaned = []
    for part in location:
        if isinstance(part, str) and (
            part.startswith(("function-", "literal[", "list[", "tuple["))
            or part in ("str", "float", "int", "dict", "list", "tuple", "bool", "none", "[key]")
            or part.endswith("In")
        ):
            continue
        cleaned.append(part)
    return tuple(cleaned)


def _pydantic_message(error: dict) -> str:
    kind, message = error["type"], error["msg"]
    value = error.get("input")
    if kind == "missing":
        return "required field is missing"
    if kind in ("dict_type", "model_type", "model_attributes_type"):
        return f"expected a mapping of fields, got {_type_name(value)}"
    if kind in ("list_type", "tuple_type"):
        return f"expected a list, got {_type_name(value)}"
    if kind == "string_type":
        return f"expected text, got {_type_name(value)}"
    if kind == "literal_error":
        return f"expected {error['ctx']['expected']}, got {value!r}"
    if kind == "too_short":
        return "must not be empty"
    return message.removeprefix("Value error, ")


def _validation_messages(error: ValidationError, lines: dict[tuple, int]) -> list[str]:
    messages: list[str] = []
    seen: set[tuple] = set()
    for item in error.errors():
        location = _pydantic_location(tuple(item["loc"]))
        # A field that failed both branches of `"all" | [directions]` reports once.
        if location in seen:
            continue
        seen.add(location)
        messages.append(_located(location, _pydantic_message(item), lines))
    return messages


# --- cross-field checks and conversion to SI ------------------------------------------------


def _rotation_from_angles(orientation: OrientationIn) -> tuple[np.ndarray, str | None]:
    """Rows of direction cosines (Eq. 3), projected onto the nearest rotation."""
    raw = np.cos(np.radians(np.array([orientation.u, orientation.v, orientation.w])))
    deviation = np.abs(raw @ raw.T - np.eye(3)).max()
    if deviation > ORTHONORMAL_TOLERANCE:
        return raw, (
            f"the axes u, v, w are not orthonormal (|T T' - I| = {deviation:.3f} > "
            f"{ORTHONORMAL_TOLERANCE}); each row holds the angles between one local axis "
            "and X, Y, Z"
        )
    if np.linalg.det(raw) < 0:
        return raw, "the axes u, v, w form a left-handed frame; w must be u x v"
    left, _, right = np.linalg.svd(raw)
    return left @ right, None


def _check_names(document: ProblemIn) -> list[tuple[tuple, str]]:
    errors: list[tuple[tuple, str]] = []
    bodies = set(document.bodies)
    if GROUND in bodies:
        errors.append((("bodies", GROUND), f"'{GROUND}' is reserved for the fixed frame"))
    seen: dict[str, int] = {}
    for index, mount in enumerate(document.mounts):
        if mount.name in seen:
            errors.append(
                (
                    ("mounts", index, "name"),
                    f"'{mount.name}' is already the name of mounts[{seen[mount.name]}]",
                )
            )
        seen.setdefault(mount.name, index)
        for end, body in enumerate(mount.connects):
            if body != GROUND and body not in bodies:
                errors.append(
                    (
                        ("mounts", index, "connects", end),
                        f"unknown body '{body}' (known: {', '.join(sorted(bodies))}, {GROUND})",
                    )
                )
        if mount.connects[0] == mount.connects[1]:
            errors.append(
                (
                    ("mounts", index, "connects"),
                    f"an element must join two different bodies, got '{mount.connects[0]}' twice",
                )
            )
    if document.powertrain is not None and document.powertrain not in bodies:
        errors.append((("powertrain",), f"unknown body '{document.powertrain}'"))
    for name, variant in (document.variants or {}).items():
        for body, dofs in variant.free.items():
            if body not in bodies:
                errors.append((("variants", name, "free", body), f"unknown body '{body}'"))
            if isinstance(dofs, list) and len(set(dofs)) != len(dofs):
                errors.append((("variants", name, "free", body), "a DOF is listed twice"))
        if not any(variant.free.values()):
            errors.append((("variants", name, "free"), "no DOF is free"))
    variant_names = set(document.variants or {"default": None})
    for name in document.reference:
        if name not in variant_names:
            errors.append(
                (
                    ("reference", name),
                    f"unknown variant '{name}' (known: {', '.join(sorted(variant_names))})",
                )
            )
    return errors


def _inertia_warning(body: Body) -> str | None:
    principal = np.linalg.eigvalsh(body.inertia_tensor())
    if principal[0] <= 0:
        return None  # an error, reported by _check_physics
    if principal[0] + principal[1] < principal[2] * (1 - 1e-9):
        return (
            f"bodies.{body.name}.inertia: the principal moments {np.round(principal, 4).tolist()} "
            "break the triangle inequality (I1 + I2 >= I3), so no real rigid body has this "
            "tensor; it is used as given"
        )
    return None


def _bodies(document: ProblemIn) -> tuple[list[Body], list[tuple[tuple, str]]]:
    bodies, errors = [], []
    for name, body in document.bodies.items():
        inertia = tuple(getattr(body.inertia, key) for key in INERTIA_KEYS)
        converted = Body(name, body.mass, tuple(c * MM for c in body.cg), inertia)
        if np.linalg.eigvalsh(converted.inertia_tensor())[0] <= 0:
            errors.append(
                (
                    ("bodies", name, "inertia"),
                    "the tensor is not positive definite; check the products of inertia (they "
                    "enter with a minus sign, Eq. 13)",
                )
            )
        bodies.append(converted)
    return bodies, errors


def _mounts(document: ProblemIn) -> tuple[list[Mount], list[tuple[tuple, str]]]:
    mounts, errors = [], []
    for index, mount in enumerate(document.mounts):
        rotation = np.eye(3)
        if mount.orientation is not None:
            rotation, problem = _rotation_from_angles(mount.orientation)
            if problem:
                errors.append((("mounts", index, "orientation"), problem))
        mounts.append(
            Mount(
                name=mount.name,
                connects=mount.connects,
                position=tuple(c * MM for c in mount.position),
                stiffness=tuple(k * N_PER_MM for k in mount.stiffness),
                rotation=tuple(tuple(float(c) for c in row) for row in rotation),
                loss_factor=mount.loss_factor,
            )
        )
    return mounts, errors


def _variants(document: ProblemIn) -> list[Variant]:
    if not document.variants:
        return [Variant("default", {name: DIRECTIONS for name in document.bodies})]
    return [
        Variant(
            name,
            {
                body: DIRECTIONS if dofs == "all" else tuple(d for d in DIRECTIONS if d in dofs)
                for body, dofs in variant.free.items()
            },
        )
        for name, variant in document.variants.items()
    ]


def _references(document: ProblemIn) -> dict[str, Reference]:
    return {
        name: Reference(
            frequencies_hz=dict(reference.frequencies_hz),
            decoupling={k: v / 100 for k, v in reference.decoupling_percent.items()},
            optimized_decoupling={
                k: v / 100 for k, v in reference.optimized_decoupling_percent.items()
            },
        )
        for name, reference in document.reference.items()
    }


DESIGN_PATH = re.compile(
    r"^mounts\.(?P<mount>[^.]+)\.(?P<field>position|stiffness|loss_factor)(?:\.(?P<part>[^.]+))?$"
)
DESIGN_FIELDS = {  # field -> (components, SI per file unit)
    "position": (("x", "y", "z"), MM),
    "stiffness": (("u", "v", "w"), N_PER_MM),
    "loss_factor": ((), 1.0),
}


def _as_tuple(value: float | list[float] | None, count: int, what: str) -> tuple[float, ...]:
    if value is None:
        raise ValueError(f"{what}: required")
    if isinstance(value, list):
        if count == 1 or len(value) != count:
            expected = "a number" if count == 1 else f"{count} numbers"
            raise ValueError(f"expected {expected}, got a list of {len(value)}")
        return tuple(value)
    if count != 1:
        raise ValueError(f"expected {count} numbers, got one")
    return (float(value),)


def _design_variable(
    index: int, spec: VariableIn, mounts: dict[str, Mount]
) -> tuple[DesignVariable | None, list[tuple[tuple, str]]]:
    where = ("optimization", "variables", index)
    match = DESIGN_PATH.match(spec.path)
    if not match:
        return None, [
            (
                (*where, "path"),
                f"unknown path '{spec.path}'; a design path is mounts.<name>.position, "
                "mounts.<name>.stiffness or mounts.<name>.loss_factor, optionally with one "
                "component (.x/.y/.z or .u/.v/.w)",
            )
        ]
    mount_name, field_name, part = match["mount"], match["field"], match["part"]
    if mount_name not in mounts:
        known = ", ".join(mounts)
        return None, [((*where, "path"), f"no mount '{mount_name}' (known: {known})")]
    components, to_si = DESIGN_FIELDS[field_name]
    if part is not None and part not in components:
        allowed = ", ".join(components) or "none"
        return None, [
            ((*where, "path"), f"'{field_name}' has no component '{part}' (components: {allowed})")
        ]
    mount = mounts[mount_name]
    current = {
        "position": dict(zip(components, mount.position, strict=False)),
        "stiffness": dict(zip(components, mount.stiffness, strict=False)),
        "loss_factor": {None: mount.loss_factor},
    }[field_name]
    chosen = (part,) if part else (components or (None,))
    nominal = tuple(current[c] / to_si for c in chosen)
    count = len(nominal)
    errors: list[tuple[tuple, str]] = []
    values = {}
    for key in ("lower", "upper", "initial"):
        raw = getattr(spec, key)
        if raw is None and key == "initial":
            values[key] = nominal
            continue
        try:
            values[key] = _as_tuple(raw, count, key)
        except ValueError as error:
            errors.append(((*where, key), str(error)))
    if errors:
        return None, errors
    lower, upper, initial = values["lower"], values["upper"], values["initial"]
    if any(lo > hi for lo, hi in zip(lower, upper, strict=True)):
        errors.append(((*where,), f"lower {list(lower)} exceeds upper {list(upper)}"))
    elif any(not lo <= x <= hi for lo, x, hi in zip(lower, initial, upper, strict=True)):
        source = "initial" if spec.initial is not None else "the nominal value"
        errors.append(
            (
                (*where, "initial"),
                f"{source} {list(initial)} lies outside the bounds {list(lower)} .. {list(upper)}",
            )
        )
    prefix = f"mounts.{mount_name}.{field_name}"
    parameters = tuple(prefix if c is None else f"{prefix}.{c}" for c in chosen)
    variable = DesignVariable(
        path=spec.path,
        parameters=parameters,
        lower=tuple(v * to_si for v in lower),
        upper=tuple(v * to_si for v in upper),
        initial=tuple(v * to_si for v in initial),
        to_file=1.0 / to_si,
        scalar=part is not None or not components,
    )
    return variable, errors


def _excitations(parsed: ProblemIn) -> tuple[dict[str, Excitation], list[tuple[tuple, str]]]:
    excitations, errors = {}, []
    for name, excitation in parsed.excitations.items():
        for body in excitation.loads:
            if body not in parsed.bodies:
                errors.append((("excitations", name, "loads", body), f"unknown body '{body}'"))
        excitations[name] = Excitation(
            name,
            excitation.frequency_hz,
            tuple(Load(body, load.force, load.moment) for body, load in excitation.loads.items()),
        )
    return excitations, errors


def _optimization(
    parsed: ProblemIn, mounts: list[Mount], bodies: list[Body], variants: list[Variant]
) -> tuple[Optimization | None, list[tuple[tuple, str]]]:
    spec = parsed.optimization
    if spec is None:
        return None, []
    errors: list[tuple[tuple, str]] = []
    by_name = {m.name: m for m in mounts}
    variables, claimed = [], {}
    for index, item in enumerate(spec.variables):
        variable, problems = _design_variable(index, item, by_name)
        errors += problems
        if variable is None:
            continue
        for parameter in variable.parameters:
            if parameter in claimed:
                errors.append(
                    (
                        ("optimization", "variables", index, "path"),
                        f"'{parameter}' is already set by "
                        f"optimization.variables[{claimed[parameter]}]",
                    )
                )
            claimed.setdefault(parameter, index)
        variables.append(variable)
    variant_names = [v.name for v in variants]
    variant = spec.variant if spec.variant is not None else variant_names[0]
    if variant not in variant_names:
        errors.append(
            (
                ("optimization", "variant"),
                f"unknown variant '{variant}' (known: {', '.join(variant_names)})",
            )
        )
        return None, errors
    free = next(v for v in variants if v.name == variant).free
    powertrain = parsed.powertrain or bodies[0].name
    tracked = free.get(powertrain, ())
    constraints = spec.constraints
    band = constraints.frequency_band_hz
    if band is not None and band[0] >= band[1]:
        errors.append(
            (
                ("optimization", "constraints", "frequency_band_hz"),
                f"the lower edge {band[0]:g} Hz must lie below the upper {band[1]:g} Hz",
            )
        )
    order = constraints.mode_order
    if order is not None and sorted(order) != sorted(tracked):
        errors.append(
            (
                ("optimization", "constraints", "mode_order"),
                f"must list each tracked direction of '{powertrain}' once: {', '.join(tracked)}",
            )
        )
    response = spec.objective.body_response
    response_body = response.body
    if response.weight > 0 or response.excitation is not None:
        where = ("optimization", "objective", "body_response")
        if response.excitation is None:
            errors.append(((*where, "excitation"), "required when the weight is above 0"))
        elif response.excitation not in parsed.excitations:
            known = ", ".join(parsed.excitations) or "none defined"
            errors.append(
                ((*where, "excitation"), f"unknown excitation '{response.excitation}' ({known})")
            )
        if response_body is None:
            others = [b for b in bodies if b.name != powertrain and free.get(b.name)]
            response_body = max(others, key=lambda b: b.mass).name if others else None
        if response_body is None or not free.get(response_body):
            errors.append(
                (
                    (*where, "body"),
                    f"needs a body with free DOFs in variant '{variant}' other than the powertrain",
                )
            )
    optimization = Optimization(
        variant=variant,
        variables=tuple(variables),
        frequency_band_hz=band,
        min_separation_hz=constraints.min_separation_hz,
        mode_order=tuple(order) if order else None,
        decoupling_weight=spec.objective.decoupling.weight,
        response_weight=response.weight,
        response_excitation=response.excitation,
        response_body=response_body,
        solver=spec.solver.name,
        solver_options=dict(spec.solver.options),
    )
    return optimization, errors


def problem_from_document(
    document: dict, source: str = "<problem>", lines: dict[tuple, int] | None = None
) -> Problem:
    """Validates a parsed document (file units) and converts it to an SI `Problem`."""
    lines = lines or {}
    try:
        parsed = ProblemIn.model_validate(document)
    except ValidationError as error:
        raise InputError(_validation_messages(error, lines)) from None
    errors = _check_names(parsed)
    if errors:
        raise InputError([_located(loc, msg, lines) for loc, msg in errors])
    bodies, body_errors = _bodies(parsed)
    mounts, mount_errors = _mounts(parsed)
    if body_errors or mount_errors:
        raise InputError([_located(loc, msg, lines) for loc, msg in body_errors + mount_errors])
    variants = _variants(parsed)
    excitations, excitation_errors = _excitations(parsed)
    optimization, optimization_errors = _optimization(parsed, mounts, bodies, variants)
    if excitation_errors or optimization_errors:
        raise InputError(
            [_located(loc, msg, lines) for loc, msg in excitation_errors + optimization_errors]
        )
    warnings = [w for w in map(_inertia_warning, bodies) if w]
    warnings += [
        f"mounts[{i}].loss_factor: {m.loss_factor:g} is unusually high for rubber (0.05-0.3)"
        for i, m in enumerate(mounts)
        if m.loss_factor > 1
    ]
    return Problem(
        name=parsed.name,
        bodies=tuple(bodies),
        mounts=tuple(mounts),
        variants=tuple(variants),
        powertrain=parsed.powertrain or bodies[0].name,
        reference=_references(parsed),
        optimization=optimization,
        excitations=excitations,
        source=source,
        warnings=tuple(warnings),
    )


def load_problem(path: str | Path) -> Problem:
    """Reads and validates a problem file. Raises `InputError` with path-named messages."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise InputError([f"{path}: cannot read the problem file ({error})"]) from None
    document, lines = read_yaml(text, str(path))
    return problem_from_document(document, str(path), lines)


# --- writing values back into a problem file ------------------------------------------------


def _mapping_value(node: yaml.Node, key: str) -> yaml.Node | None:
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            if key_node.value == key:
                return value_node
    return None


def _mount_node(root: yaml.Node, name: str) -> yaml.MappingNode:
    mounts = _mapping_value(root, "mounts")
    for item in mounts.value if isinstance(mounts, yaml.SequenceNode) else []:
        name_node = _mapping_value(item, "name")
        if name_node is not None and name_node.value == name:
            return item
    raise InputError([f"mounts: no mount '{name}' in the file"])


def _number(value: float) -> str:
    return f"{value:.12g}"


def _insertion(mount: yaml.MappingNode, text: str, key: str, value: float) -> tuple[int, str]:
    """Where and what to insert for a key the mount does not have yet."""
    if mount.flow_style:
        closing = mount.end_mark.index - 1  # the '}'
        return closing, f", {key}: {_number(value)}"
    last_key = mount.value[-1][0]
    indent = " " * last_key.start_mark.column
    end = mount.value[-1][1].end_mark.index
    line_end = text.find("\n", end)
    line_end = len(text) if line_end < 0 else line_end
    return line_end, f"\n{indent}{key}: {_number(value)}"


def write_design_values(text: str, values: dict[str, float | list[float]], header: str) -> str:
    """The problem file's text with design values (file units, by path) written in place.

    Only the numbers change: comments, layout and every other value stay as they are.
    """
    root = yaml.compose(text, Loader=yaml.SafeLoader)
    edits: list[tuple[int, int, str]] = []
    for path, value in values.items():
        match = DESIGN_PATH.match(path)
        if match is None:
            raise InputError([f"{path}: not a design path"])
        mount = _mount_node(root, match["mount"])
        field_name, part = match["field"], match["part"]
        node = _mapping_value(mount, field_name)
        numbers = value if isinstance(value, list) else [value]
        if node is None:
            index, addition = _insertion(mount, text, field_name, numbers[0])
            edits.append((index, index, addition))
        elif isinstance(node, yaml.SequenceNode):
            components = DESIGN_FIELDS[field_name][0]
            chosen = [components.index(part)] if part else range(len(node.value))
            for position, number in zip(chosen, numbers, strict=True):
                item = node.value[position]
                edits.append((item.start_mark.index, item.end_mark.index, _number(number)))
        else:
            edits.append((node.start_mark.index, node.end_mark.index, _number(numbers[0])))
    for start, end, replacement in sorted(edits, reverse=True):
        text = text[:start] + replacement + text[end:]
    comment = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    return comment + text
