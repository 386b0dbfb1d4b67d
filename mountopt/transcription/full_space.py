"""The full-space transcription: the tracked eigenpairs are NLP variables, held by residuals.

Everything is pure CasADi SX built from the same `System.function` that the numeric analysis
evaluates, so the NLP can be exported exactly. Every number (nominal values, design bounds,
scaling, the criteria's data) is an NLP parameter or a bound: the expressions depend only on
the `Structure`, so one `Template`, and one solver built on it, serve every problem of it.

Variables, each scaled to order 1:
- the normalized design `x in [0, 1]`; its SI values set the model parameters through the
  design's layout (`mountopt.design`): one parameter each, or a designed inclination's nine
  rotation entries through the Euler angles;
- the tracked modes' frequencies `f_j` in Hz: the powertrain's, then any other body's mode
  that a criterion tracks (`Criterion.tracked_modes`); the powertrain's alone are the model's
  `frequencies`, `shapes` and `energy`, the others' are `other_frequencies`;
- their shapes in diagonally scaled coordinates, `phi_j = S psi_j` with `S = diag(M0)^(-1/2)`,
  so that `psi_j' (S M S) psi_j = 1` gives entries of order 1;
- any variables of the criteria (the body response's complex amplitudes, for one).

Equalities: `(S K S - (2 pi f_j)^2 S M S) psi_j / w_ref^2 = 0` and `psi_j' S M S psi_j = 1`,
then the criteria's. The criteria's inequalities follow; one whose expression is a plain
variable (the band on `f_j`) becomes that variable's bounds.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from ..analysis.frames import ROTATIONS, Frame
from ..analysis.frames import rotation as frame_rotation
from ..analysis.tracked import DesignAnalysis, Tracking, analyse_design
from ..cache import StructureCache
from ..criteria import REGISTRY
from ..criteria.base import (
    Block,
    Criterion,
    Data,
    Numbers,
    Section,
    Setup,
    SymbolicElement,
    SymbolicModel,
    labelled,
)
from ..design import DesignLayout
from ..model import Topology
from ..tolerances import ToleranceSet, tolerance_set
from .nlp import Inequality, Nlp, Template
from .robust import RobustLayout, RobustStructure, deviate, robust_terms

TWO_PI = 2 * np.pi


@dataclass(frozen=True)
class Structure:
    """What fixes the NLP's expressions: the model's topology, which parameters are designed
    and which are exactly zero, the tracked modes, and each criterion's structure."""

    topology: Topology
    parameter_count: int
    fixed: tuple[int, ...]  # parameters held as NLP parameters: the nonzero, undesigned ones
    design: DesignLayout  # which parameters the design sets, and how
    tracking: Tracking
    criteria: tuple[tuple[type[Criterion], Hashable], ...]
    fixed_modal_frequency: bool = False  # modes take K'(X) at one frequency, a parameter
    robust: RobustStructure | None = None  # the constraints in their robust form

    @property
    def n_dofs(self) -> int:
        return len(self.topology.dofs)


def in_registry_order(criteria: Sequence[Criterion]) -> tuple[Criterion, ...]:
    return tuple(sorted(criteria, key=lambda c: REGISTRY.index(type(c))))


def setup_tolerances(setup: Setup) -> ToleranceSet:
    """The toleranced parameters of a setup's problem and variant."""
    designed = frozenset(int(i) for i in setup.space.indices)
    return tolerance_set(setup.system, setup.problem.tolerances, designed)


def _robust_structure(setup: Setup) -> RobustStructure | None:
    robust = setup.settings.robust
    if robust is None or setup.problem.tolerances is None:
        return None
    parameters = tuple((t.index, t.relative) for t in setup_tolerances(setup).parameters)
    return RobustStructure(robust.method, parameters) if parameters else None


def structure_of(setup: Setup, criteria: Sequence[Criterion]) -> Structure:
    designed = set(setup.space.layout.written)
    nonzero = np.flatnonzero(setup.system.parameters.nominal)
    return Structure(
        topology=setup.system.topology,
        parameter_count=len(setup.system.parameters),
        fixed=tuple(int(i) for i in nonzero if int(i) not in designed),
        design=setup.space.layout,
        tracking=setup.tracking,
        criteria=tuple((type(c), c.structure(setup)) for c in criteria),
        fixed_modal_frequency=setup.problem.modal_frequency_hz is not None
        and setup.system.frequency_dependent,
        robust=_robust_structure(setup),
    )


def _core_sizes(structure: Structure) -> tuple[tuple[str, int], ...]:
    frame = (("frame_rotation", 9),) if structure.tracking.frame is not Frame.VEHICLE else ()
    robust = structure.robust
    tolerance = (("tolerance_width", len(robust)), ("robust_scale", 1)) if robust else ()
    return (
        ("nominal", len(structure.fixed)),
        ("design_lower", len(structure.design.names)),
        ("design_span", len(structure.design.names)),
        ("design_angles", structure.design.fixed_angle_count),
        ("dof_scale", structure.n_dofs),
        ("omega2_ref", 1),
        *((("modal_frequency_hz", 1),) if structure.fixed_modal_frequency else ()),
        *frame,
        *tolerance,
    )


def _in_frame(rotation: ca.SX | None, rows: list[int], vector: ca.SX) -> ca.SX:
    """The vector with its entries `rows` turned by `rotation` (None: as it is)."""
    if rotation is None:
        return vector
    turned = ca.SX(vector)
    turned[rows] = rotation @ vector[rows]
    return turned


TEMPLATES: StructureCache[Template] = StructureCache(size=64)


def template(
    structure: Structure,
    function: ca.Function,
    dynamic: Callable[[], tuple[ca.Function, ca.Function]] | None = None,
) -> Template:
    """The symbolic NLP of a structure, built once per process. `function` is the system's
    `p -> (M, K, D)` and `dynamic()` gives its `(p, f) -> (K', K'')` and `(p, f) -> elements`
    (see `System.dynamic_function`; called only where the NLP needs them); the topology fixes
    them all."""
    return TEMPLATES.get(structure, lambda: _build(structure, function, dynamic))


@dataclass
class _Blocks:
    """Named blocks of variables, equalities and inequalities, in order."""

    variables: list[Block]
    equalities: list[Block]
    inequalities: list[Block]
    owners: dict[str, str]  # inequality block -> its criterion's key


def _slices(items: Sequence[tuple[str, int]]) -> dict[str, slice]:
    slices, start = {}, 0
    for name, size in items:
        slices[name] = slice(start, start + size)
        start += size
    return slices


def _block_slices(blocks: Sequence[Block]) -> dict[str, slice]:
    return _slices([(b.name, b.expression.numel()) for b in blocks])


def _variable_indices(x: ca.SX, expression: ca.SX) -> np.ndarray | None:
    """The x entries that `expression` consists of, if each of its entries is a plain
    variable; else None."""
    if expression.numel() == 0 or not expression.is_symbolic():
        return None
    position = {x[k].element_hash(): k for k in range(x.numel())}
    indices = [position.get(expression[k].element_hash()) for k in range(expression.numel())]
    return None if None in indices else np.array(indices, int)


def _frame_rows(structure: Structure) -> list[int]:
    """The system rows of the tracked body's rotations, which a frame turns."""
    dofs = structure.topology.dofs
    body = structure.tracking.body
    return [dofs.index((body, d)) for d in ROTATIONS if (body, d) in dofs]


def _symbolic_elements(
    structure: Structure, dynamic: Callable[[], tuple[ca.Function, ca.Function]], p: ca.SX
) -> Callable[[ca.SX], tuple[SymbolicElement, ...]]:
    names = [element[0] for element in structure.topology.elements]

    def at(frequency_hz) -> tuple[SymbolicElement, ...]:
        parts = dynamic()[1](p, frequency_hz)
        return tuple(
            SymbolicElement(name, *parts[4 * i : 4 * i + 4]) for i, name in enumerate(names)
        )

    return at


def _modal_stiffness(
    structure: Structure, stiffness: ca.SX, dynamic: Callable | None, core: dict, frequency: ca.SX
) -> list[ca.SX]:
    """The stiffness in each tracked mode's residual (every slot's): K, or with
    frequency-dependent elements K'(f_j) at the mode's own frequency variable (or K'(X) at a
    fixed one)."""
    slots = structure.tracking.slots
    if dynamic is None or not structure.topology.frequency_dependent:
        return [stiffness] * slots
    if structure.fixed_modal_frequency:
        return [dynamic(core["modal_frequency_hz"])[0]] * slots
    return [dynamic(frequency[j])[0] for j in range(slots)]


def _build(
    structure: Structure,
    function: ca.Function,
    dynamic: Callable[[], tuple[ca.Function, ca.Function]] | None = None,
):
    n, tracking = structure.n_dofs, structure.tracking
    m, slots = len(tracking), tracking.slots
    core = {name: ca.SX.sym(name, size) for name, size in _core_sizes(structure)}
    design = ca.SX.sym("x", len(structure.design.names))
    frequency = ca.SX.sym("f", slots)
    shapes = ca.SX.sym("psi", n, slots)
    p = ca.SX.zeros(structure.parameter_count)  # exact zeros, which CasADi folds away
    for k, index in enumerate(structure.fixed):
        p[index] = core["nominal"][k]
    values = core["design_lower"] + design * core["design_span"]
    p = structure.design.apply(p, values, core["design_angles"])
    deviation = None
    if structure.robust is not None:  # the tolerances' deviations u, 0 in the NLP itself
        deviation = ca.SX.sym("u", len(structure.robust))
        p = deviate(p, structure.robust, core["tolerance_width"], deviation)
    mass, stiffness, damping, static, local_maps, static_local = function(p)
    dynamic_stiffness = None
    element_terms = None
    if dynamic is not None:
        if structure.topology.frequency_dependent:
            stiffness_at = dynamic()[0]

            def dynamic_stiffness(frequency_hz):
                return tuple(stiffness_at(p, frequency_hz))

        element_terms = _symbolic_elements(structure, dynamic, p)
    modal = _modal_stiffness(structure, stiffness, dynamic_stiffness, core, frequency)
    # S M S psi is evaluated as s * (M (s * psi)): S is a parameter, and forming S M S would
    # add n^2 products to the expressions (and to their Hessian).
    s, omega2_ref = core["dof_scale"], core["omega2_ref"]
    frame = ca.reshape(core["frame_rotation"], 3, 3).T if "frame_rotation" in core else None
    turned = _frame_rows(structure)
    residuals, normalizations, energies, phis = [], [], [], []
    for j in range(slots):
        phi = s * shapes[:, j]
        momentum = mass @ phi
        eigenvalue = (TWO_PI * frequency[j]) ** 2
        residuals.append(s * (modal[j] @ phi - eigenvalue * momentum) / omega2_ref)
        normalizations.append(ca.dot(phi, momentum) - 1)
        if j < m:
            row = tracking.rows[j]
            energies.append(
                _in_frame(frame, turned, phi)[row] * _in_frame(frame, turned, momentum)[row]
            )
        phis.append(phi)
    dof_labels = tuple(f"{body}.{direction}" for body, direction in structure.topology.dofs)
    model = SymbolicModel(
        design=design,
        p=p,
        mass=mass,
        stiffness=stiffness,
        damping=damping,
        static_stiffness=static,
        local_maps=local_maps,
        static_local=static_local,
        frequencies=frequency[:m],
        shapes=ca.horzcat(*phis[:m]),
        energy=ca.vertcat(*energies),
        tracking=tracking,
        dof_labels=dof_labels,
        dof_scale=s,
        residual_scale=omega2_ref,
        other_frequencies=frequency[m:],
        dynamic_stiffness=dynamic_stiffness,
        element_terms=element_terms,
    )
    directions = tracking.slot_labels
    blocks = _Blocks([], [], [], {})
    blocks.variables += [
        Block("design", design, structure.design.names),
        Block("frequencies", frequency, labelled("f", directions)),
        Block(
            "shapes",
            ca.vec(shapes),
            tuple(f"psi[{d}][{dof}]" for d in directions for dof in dof_labels),
        ),
    ]
    blocks.equalities += [
        Block(
            "residuals",
            ca.vertcat(*residuals),
            tuple(f"residual[{d}][{dof}]" for d in directions for dof in dof_labels),
        ),
        Block("normalizations", ca.vertcat(*normalizations), labelled("normalization", directions)),
    ]
    objective, outputs, data_symbols = ca.SX(0), {"E": model.energy}, []
    eligible = []  # the inequality blocks that take the robust form
    for kind, criterion_structure in structure.criteria:
        data = Data(kind.key)
        terms = kind.symbolic(criterion_structure, model, data)
        blocks.variables += terms.variables
        blocks.equalities += terms.equalities
        blocks.inequalities += terms.inequalities
        blocks.owners.update({b.name: kind.key for b in terms.inequalities})
        if kind.section is Section.CONSTRAINT and not kind.nominal_only:
            eligible += terms.inequalities
        if terms.objective is not None:
            objective += terms.objective
        outputs.update({f"{kind.key}_{name}": value for name, value in terms.outputs.items()})
        data_symbols += [(f"{kind.key}.{name}", symbol) for name, symbol in data.symbols.items()]
    robust = None
    if structure.robust is not None:
        sensitivity = _frequency_derivatives(model, modal, frequency, deviation)
        robust = robust_terms(
            structure.robust,
            blocks.variables,
            blocks.equalities,
            eligible,
            deviation,
            {j: sensitivity[j, :] for j in range(m)},  # f comes first in the state
            core["robust_scale"],
            model.variable,
        )
        blocks.variables += robust.variables
        blocks.equalities += robust.equalities
        blocks.inequalities = [robust.replaced.get(b.name, b) for b in blocks.inequalities]
        blocks.inequalities += robust.hidden
        for name, block in robust.replaced.items():
            blocks.owners[block.name] = blocks.owners[name]
            outputs[f"robust_{name}_value"] = next(b for b in eligible if b.name == name).expression
            outputs[f"robust_{name}_derivative"] = robust.derivatives[name]
        blocks.owners.update({b.name: "robust" for b in robust.hidden})
    x = ca.vertcat(*(b.expression for b in blocks.variables))
    bounded = {
        b.name: indices
        for b in blocks.inequalities
        if (indices := _variable_indices(x, b.expression)) is not None
    }
    rows = blocks.equalities + [b for b in blocks.inequalities if b.name not in bounded]
    parameters = [(name, core[name]) for name, _ in _core_sizes(structure)] + data_symbols
    p_vector = ca.vertcat(*(symbol for _, symbol in parameters))
    g = ca.vertcat(*(b.expression for b in rows))
    hidden = {b.name for b in robust.hidden} if robust is not None else set()
    layout = None
    if robust is not None:  # the nominal NLP: every deviation at 0
        zero = ca.SX.zeros(deviation.numel())
        names = list(outputs)
        objective, g, *values = ca.substitute(
            [objective, g, *outputs.values()], [deviation], [zero]
        )
        outputs = dict(zip(names, values, strict=True))
        layout = _layout(structure.robust, robust, x, p_vector, deviation)
    return Template(
        x=x,
        p=p_vector,
        f=objective,
        g=g,
        variable_names=tuple(label for b in blocks.variables for label in b.labels),
        constraint_names=tuple(label for b in rows for label in b.labels),
        variables=_block_slices(blocks.variables),
        constraints=_block_slices(rows),
        parameters=_slices([(name, symbol.numel()) for name, symbol in parameters]),
        bounded=bounded,
        outputs=ca.Function(
            "outputs", [x, p_vector], list(outputs.values()), ["x", "p"], list(outputs)
        ),
        inequalities={
            b.name: Inequality(blocks.owners[b.name], b.unit, b.labels)
            for b in blocks.inequalities
            if b.name not in hidden
        },
        robust=layout,
    )


def _frequency_derivatives(
    model: SymbolicModel, modal: list[ca.SX], frequency: ca.SX, deviation: ca.SX
) -> ca.SX:
    """(m, k): `df_j/du = phi_j' (dK_j/du) phi_j / (8 pi^2 f_j phi_j' M phi_j - phi_j' (dK_j/df_j)
    phi_j)`, with phi_j and f_j held (the NLP's own variables) and K_j the stiffness of mode
    j's residual: the derivative of the eigenvalue along the residual's solutions."""
    rows = []
    for j in range(frequency.numel()):
        phi = model.shapes[:, j]
        energy = ca.dot(phi, modal[j] @ phi)
        modal_mass = ca.dot(phi, model.mass @ phi)
        slope = 2 * TWO_PI**2 * frequency[j] * modal_mass - ca.jacobian(energy, frequency[j])
        rows.append(ca.jacobian(energy, deviation) / slope)
    return ca.vertcat(*rows)


def _layout(
    structure: RobustStructure, robust, x: ca.SX, p: ca.SX, deviation: ca.SX
) -> RobustLayout:
    zero = ca.SX.zeros(deviation.numel())
    parts = [part for _, jacobian, right in robust.groups for part in (jacobian, right)]
    derivatives = list(robust.derivatives.values())
    parts, derivatives = (
        ca.substitute(items, [deviation], [zero]) if items else [] for items in (parts, derivatives)
    )
    return RobustLayout(
        method=structure.method,
        replaced={name: block.name for name, block in robust.replaced.items()},
        hidden=tuple(b.name for b in robust.hidden),
        groups=tuple(name for name, _, _ in robust.groups),
        slacks={
            name: f"{name}_slack"
            for name in robust.replaced
            if any(b.name == f"{name}_slack" for b in robust.variables)
        },
        start=ca.Function("robust_start", [x, p], parts),
        derivatives=ca.Function("robust_derivatives", [x, p], derivatives),
    )


@dataclass(frozen=True)
class FullSpace:
    """The full-space NLP of one problem: its setup, criteria, structure and `Nlp`."""

    setup: Setup
    criteria: tuple[Criterion, ...]
    structure: Structure
    nlp: Nlp

    @property
    def template(self) -> Template:
        return self.nlp.template

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Normalized design, frequencies (Hz) and mass-normalized shapes (columns) of an NLP
        point."""
        blocks = self.template.variables
        n, slots = self.structure.n_dofs, self.setup.tracking.slots
        shapes = x[blocks["shapes"]].reshape(slots, n).T * self.setup.dof_scale[:, None]
        return x[blocks["design"]], x[blocks["frequencies"]], shapes

    def warm_start(self, design: np.ndarray, analysis: DesignAnalysis | None = None) -> np.ndarray:
        """The NLP point of a normalized design, from the numeric analysis (`analysis`, when
        the caller has it): each slot takes the mode that the assignment rule gives its
        direction."""
        setup = self.setup
        if analysis is None:
            p = setup.space.parameters(design, setup.system.parameters.nominal)
            analysis = analyse_design(setup.system, p, setup.tracking)
        x = np.zeros(self.nlp.size[0])
        blocks = self.template.variables
        x[blocks["design"]] = design
        x[blocks["frequencies"]] = analysis.modal.frequencies_hz[analysis.slot_indices]
        shapes = analysis.modal.shapes[:, analysis.slot_indices] / setup.dof_scale[:, None]
        x[blocks["shapes"]] = shapes.T.ravel()
        for criterion in self.criteria:
            for name, values in criterion.initial(analysis, setup).items():
                x[blocks[name]] = values
        if self.template.robust is not None:
            x = self.template.robust.fill(x, self.nlp.p0, blocks)
        return x


def _numbers(
    setup: Setup, criteria: Sequence[Criterion], structure: Structure, template: Template
) -> Nlp:
    """The NLP of one problem: the template with this problem's bounds and parameters."""
    n_x, n_g = template.size
    lbx, ubx = np.full(n_x, -np.inf), np.full(n_x, np.inf)
    lbx[template.variables["design"]], ubx[template.variables["design"]] = 0.0, 1.0
    lbg, ubg = np.zeros(n_g), np.zeros(n_g)
    p0 = np.zeros(template.p.numel())
    space, system = setup.space, setup.system
    core = {
        "nominal": system.parameters.nominal[list(structure.fixed)],
        "design_lower": space.lower,
        "design_span": space.span,
        "design_angles": space.fixed_angles,
        "dof_scale": setup.dof_scale,
        "omega2_ref": setup.residual_scale,
    }
    if structure.fixed_modal_frequency:
        core["modal_frequency_hz"] = setup.problem.modal_frequency_hz
    if "frame_rotation" in template.parameters:
        core["frame_rotation"] = frame_rotation(setup.problem, setup.tracking.frame).ravel()
    robust = template.robust
    if robust is not None:
        core.update(_robust_numbers(setup, structure))
        for name in robust.hidden:
            lbg[template.constraints[name]], ubg[template.constraints[name]] = 0.0, np.inf
    for name, value in core.items():
        p0[template.parameters[name]] = value
    for criterion in criteria:
        numbers: Numbers = criterion.numeric(setup)
        for name, value in numbers.data.items():
            p0[template.parameters[f"{criterion.key}.{name}"]] = value
        for name, (lower, upper) in numbers.bounds.items():
            if robust is not None and name in robust.replaced:
                rows = template.constraints[robust.replaced[name]]
                size = (rows.stop - rows.start) // 2
                lbg[rows] = np.tile(np.broadcast_to(lower, size), 2)
                ubg[rows] = np.tile(np.broadcast_to(upper, size), 2)
            elif name in template.bounded:
                indices = template.bounded[name]
                lbx[indices] = np.maximum(lbx[indices], lower)
                ubx[indices] = np.minimum(ubx[indices], upper)
            else:
                lbg[template.constraints[name]] = lower
                ubg[template.constraints[name]] = upper
    return Nlp(template, lbx, ubx, lbg, ubg, np.zeros(n_x), p0)


def _robust_numbers(setup: Setup, structure: Structure) -> dict[str, np.ndarray | float]:
    """The tolerances' half-widths and c = k sigma_u of the sigma rows."""
    tolerances = setup_tolerances(setup)
    assert tuple(t.index for t in tolerances.parameters) == tuple(
        index for index, _ in structure.robust.parameters
    )
    return {
        "tolerance_width": tolerances.widths,
        "robust_scale": setup.settings.robust.k * tolerances.sigma,
    }


def transcribe(setup: Setup, criteria: Sequence[Criterion]) -> FullSpace:
    """The full-space NLP of a problem, started from the warm start of its initial design."""
    criteria = in_registry_order(criteria)
    structure = structure_of(setup, criteria)
    system = setup.system
    shared = template(
        structure, system.function, lambda: (system.dynamic_function, system.element_function)
    )
    transcription = FullSpace(
        setup, criteria, structure, _numbers(setup, criteria, structure, shared)
    )
    x0 = transcription.warm_start(setup.space.normalized(setup.space.initial), setup.initial)
    return replace(transcription, nlp=transcription.nlp.with_start(x0))
