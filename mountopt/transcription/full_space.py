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

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from ..analysis.tracked import DesignAnalysis
from ..cache import StructureCache
from ..criteria.base import Block, Criterion, Setup, SymbolicModel, labelled
from ..model import SymbolicOutputs
from .common import (
    TWO_PI,
    Blocks,
    Dynamic,
    Gathered,
    Kind,
    Structure,
    Transcribed,
    core_sizes,
    core_values,
    energies,
    gather,
    in_registry_order,
    model_of,
    model_parameters,
    numbers,
    setup_tolerances,
    structure_of,
    symbolic_elements,
    vectors,
)
from .nlp import Nlp, Template
from .robust import RobustLayout, RobustStructure, deviate, robust_terms

__all__ = ["FullSpace", "setup_tolerances", "template", "transcribe"]

TEMPLATES: StructureCache[Template] = StructureCache(size=64)


def template(
    structure: Structure, function: ca.Function, dynamic: Dynamic | None = None
) -> Template:
    """The symbolic NLP of a structure, built once per process. `function` is the system's
    `p -> (M, K, D)` and `dynamic()` gives its `(p, f) -> (K', K'')` and `(p, f) -> elements`
    (see `System.dynamic_function`; called only where the NLP needs them); the topology fixes
    them all."""
    return TEMPLATES.get(structure, lambda: _build(structure, function, dynamic))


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


def _build(structure: Structure, function: ca.Function, dynamic: Dynamic | None = None):
    n, tracking = structure.n_dofs, structure.tracking
    m, slots = len(tracking), tracking.slots
    core = {name: ca.SX.sym(name, size) for name, size in core_sizes(structure)}
    design = ca.SX.sym("x", len(structure.design.names))
    frequency = ca.SX.sym("f", slots)
    shapes = ca.SX.sym("psi", n, slots)
    p = model_parameters(structure, core, design)
    deviation = None
    if structure.robust is not None:  # the tolerances' deviations u, 0 in the NLP itself
        deviation = ca.SX.sym("u", len(structure.robust))
        p = deviate(p, structure.robust, core["tolerance_width"], deviation)
    system = SymbolicOutputs(structure.topology, function, p)
    mass, stiffness = system["M"], system["K"]
    dynamic_stiffness = None
    element_terms = None
    if dynamic is not None:
        if structure.topology.frequency_dependent:
            stiffness_at = dynamic()[0]

            def dynamic_stiffness(frequency_hz):
                return tuple(stiffness_at(p, frequency_hz))

        element_terms = symbolic_elements(structure, dynamic, p)
    modal = _modal_stiffness(structure, stiffness, dynamic_stiffness, core, frequency)
    # S M S psi is evaluated as s * (M (s * psi)): S is a parameter, and forming S M S would
    # add n^2 products to the expressions (and to their Hessian).
    s, omega2_ref = core["dof_scale"], core["omega2_ref"]
    residuals, normalizations, momenta, phis = [], [], [], []
    for j in range(slots):
        phi = s * shapes[:, j]
        momentum = mass @ phi
        eigenvalue = (TWO_PI * frequency[j]) ** 2
        residuals.append(s * (modal[j] @ phi - eigenvalue * momentum) / omega2_ref)
        normalizations.append(ca.dot(phi, momentum) - 1)
        momenta.append(momentum)
        phis.append(phi)
    modes = (frequency[:m], ca.horzcat(*phis[:m]), energies(structure, core, phis[:m], momenta[:m]))
    model = model_of(
        structure,
        core,
        design,
        p,
        system,
        modes,
        other_frequencies=frequency[m:],
        dynamic_stiffness=dynamic_stiffness,
        element_terms=element_terms,
    )
    directions = tracking.slot_labels
    blocks = Blocks()
    blocks.variables += [
        Block("design", design, structure.design.names),
        Block("frequencies", frequency, labelled("f", directions)),
        Block(
            "shapes",
            ca.vec(shapes),
            tuple(f"psi[{d}][{dof}]" for d in directions for dof in structure.dof_labels),
        ),
    ]
    blocks.equalities += [
        Block(
            "residuals",
            ca.vertcat(*residuals),
            tuple(f"residual[{d}][{dof}]" for d in directions for dof in structure.dof_labels),
        ),
        Block("normalizations", ca.vertcat(*normalizations), labelled("normalization", directions)),
    ]
    gathered = gather(structure, model, blocks)
    objective, outputs = gathered.objective, gathered.outputs
    robust = None
    if structure.robust is not None:
        robust = _robust_blocks(structure, model, modal, frequency, deviation, core, gathered)
    parameters = [(name, core[name]) for name, _ in core_sizes(structure)] + gathered.data
    v = vectors(gathered.blocks, parameters)
    g, layout = v.g, None
    if robust is not None:  # the nominal NLP: every deviation at 0
        hidden = {b.name for b in robust.hidden}
        v = replace(v, inequalities={k: i for k, i in v.inequalities.items() if k not in hidden})
        zero = ca.SX.zeros(deviation.numel())
        names = list(outputs)
        objective, g, *values = ca.substitute(
            [objective, g, *outputs.values()], [deviation], [zero]
        )
        outputs = dict(zip(names, values, strict=True))
        layout = _layout(structure.robust, robust, v.x, v.p, deviation)
    function = ca.Function("outputs", [v.x, v.p], list(outputs.values()), ["x", "p"], list(outputs))
    return v.template(v.x, v.p, objective, g, function, robust=layout)


def _robust_blocks(
    structure: Structure,
    model: SymbolicModel,
    modal: list[ca.SX],
    frequency: ca.SX,
    deviation: ca.SX,
    core: dict,
    gathered: Gathered,
):
    """The robust form of the eligible constraints (`robust.robust_terms`), put in place of
    them in the gathered blocks; its slack rows are hidden from the reports."""
    blocks, outputs = gathered.blocks, gathered.outputs
    sensitivity = _frequency_derivatives(model, modal, frequency, deviation)
    robust = robust_terms(
        structure.robust,
        blocks.variables,
        blocks.equalities,
        gathered.eligible,
        deviation,
        {j: sensitivity[j, :] for j in range(len(structure.tracking))},  # f comes first
        core["robust_scale"],
        model.variable,
    )
    blocks.variables += robust.variables
    blocks.equalities += robust.equalities
    blocks.inequalities[:] = [robust.replaced.get(b.name, b) for b in blocks.inequalities]
    blocks.inequalities += robust.hidden
    for name, block in robust.replaced.items():
        blocks.owners[block.name] = blocks.owners[name]
        eligible = next(b for b in gathered.eligible if b.name == name)
        outputs[f"robust_{name}_value"] = eligible.expression
    blocks.owners.update({b.name: "robust" for b in robust.hidden})
    return robust


def _frequency_derivatives(
    model: SymbolicModel, modal: list[ca.SX], frequency: ca.SX, deviation: ca.SX
) -> ca.SX:
    """(m, k): `df_j/du = phi_j' (dK_j/du) phi_j / (8 pi^2 f_j phi_j' M phi_j - phi_j' (dK_j/df_j)
    phi_j)`, with phi_j and f_j held (the NLP's own variables) and K_j the stiffness of mode
    j's residual: the derivative of the eigenvalue along the residual's solutions."""
    rows = []
    for j in range(model.shapes.size2()):  # the powertrain's; other tracked modes (clear_of)
        phi = model.shapes[:, j]  # are held by their residuals, as any other state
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
class FullSpace(Transcribed):
    """The full-space NLP of one problem."""

    kind: Kind = Kind.FULL

    def started(self, design: np.ndarray) -> Nlp:
        """The NLP started from the warm start of a normalized design."""
        return self.nlp.with_start(self.warm_start(design))

    def continued(self, x: np.ndarray) -> Nlp:
        """The NLP started from an NLP point (another solve's solution)."""
        return self.nlp.with_start(x)

    def rates(self, nlp: Nlp, x: np.ndarray) -> np.ndarray:
        """The tracked modes' energy fractions in their own DOFs at an NLP point."""
        return nlp.outputs(x)["E"]

    def unpack(
        self, x: np.ndarray, p0: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Normalized design, frequencies (Hz) and mass-normalized shapes (columns) of an NLP
        point: every slot's."""
        blocks = self.template.variables
        n, slots = self.structure.n_dofs, self.setup.tracking.slots
        shapes = x[blocks["shapes"]].reshape(slots, n).T * self.setup.dof_scale[:, None]
        return x[blocks["design"]], x[blocks["frequencies"]], shapes

    def warm_start(self, design: np.ndarray, analysis: DesignAnalysis | None = None) -> np.ndarray:
        """The NLP point of a normalized design, from the numeric analysis (`analysis`, when
        the caller has it): each slot takes the mode that the assignment rule gives its
        direction."""
        analysis = self.analysis(design, analysis)
        x = self.initial_point(design, analysis)
        blocks = self.template.variables
        x[blocks["frequencies"]] = analysis.modal.frequencies_hz[analysis.slot_indices]
        shapes = analysis.modal.shapes[:, analysis.slot_indices] / self.setup.dof_scale[:, None]
        x[blocks["shapes"]] = shapes.T.ravel()
        if self.template.robust is not None:
            x = self.template.robust.fill(x, self.nlp.p0, blocks)
        return x


def transcribe(setup: Setup, criteria: Sequence[Criterion]) -> FullSpace:
    """The full-space NLP of a problem, started from the warm start of its initial design."""
    criteria = in_registry_order(criteria)
    structure = structure_of(setup, criteria)
    system = setup.system
    shared = template(
        structure, system.function, lambda: (system.dynamic_function, system.element_function)
    )
    values = core_values(setup, structure)
    transcription = FullSpace(setup, criteria, structure, numbers(setup, criteria, shared, values))
    x0 = transcription.warm_start(setup.space.normalized(setup.space.initial), setup.initial)
    return replace(transcription, nlp=transcription.nlp.with_start(x0))
