"""What the transcriptions share: the structure that fixes an NLP's expressions, the model's
parameters as NLP parameters, the criteria's terms gathered into named blocks, and one
problem's numbers (bounds and parameter values).

Every number of a problem is an NLP parameter or a bound, so the expressions depend only on
the `Structure`: one `Template`, and one solver built on it, serve every problem of it.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import casadi as ca
import numpy as np

from ..analysis.tracked import DesignAnalysis, Tracking, analyse_design
from ..criteria import REGISTRY
from ..criteria.base import Block, Criterion, Data, Numbers, Setup, SymbolicModel
from ..model import Topology
from .nlp import Nlp, Template

TWO_PI = 2 * np.pi


class Kind(StrEnum):
    """Which transcription turns a problem into its NLP."""

    FULL = "full"  # eigenpairs as NLP variables held by residuals: exportable algebra
    REDUCED = "reduced"  # the design alone; eigenpairs are implicit functions of it


@dataclass(frozen=True)
class Structure:
    """What fixes the NLP's expressions: the model's topology, which parameters are designed
    and which are exactly zero, the tracked modes, and each criterion's structure."""

    topology: Topology
    parameter_count: int
    fixed: tuple[int, ...]  # parameters held as NLP parameters: the nonzero, undesigned ones
    design: tuple[int, ...]  # parameters the design sets
    tracking: Tracking
    criteria: tuple[tuple[type[Criterion], Hashable], ...]

    @property
    def n_dofs(self) -> int:
        return len(self.topology.dofs)

    @property
    def dof_labels(self) -> tuple[str, ...]:
        return tuple(f"{body}.{direction}" for body, direction in self.topology.dofs)


def in_registry_order(criteria: Sequence[Criterion]) -> tuple[Criterion, ...]:
    return tuple(sorted(criteria, key=lambda c: REGISTRY.index(type(c))))


def structure_of(setup: Setup, criteria: Sequence[Criterion]) -> Structure:
    designed = {int(i) for i in setup.space.indices}
    nonzero = np.flatnonzero(setup.system.parameters.nominal)
    return Structure(
        topology=setup.system.topology,
        parameter_count=len(setup.system.parameters),
        fixed=tuple(int(i) for i in nonzero if int(i) not in designed),
        design=tuple(int(i) for i in setup.space.indices),
        tracking=setup.tracking,
        criteria=tuple((type(c), c.structure(setup)) for c in criteria),
    )


def core_sizes(structure: Structure) -> tuple[tuple[str, int], ...]:
    """The NLP parameters every transcription has, before its own and the criteria's."""
    return (
        ("nominal", len(structure.fixed)),
        ("design_lower", len(structure.design)),
        ("design_span", len(structure.design)),
        ("dof_scale", structure.n_dofs),
        ("omega2_ref", 1),
    )


def core_values(setup: Setup, structure: Structure) -> dict[str, Any]:
    space = setup.space
    return {
        "nominal": setup.system.parameters.nominal[list(structure.fixed)],
        "design_lower": space.lower,
        "design_span": space.span,
        "dof_scale": setup.dof_scale,
        "omega2_ref": setup.residual_scale,
    }


def _placement(count: int, indices: Sequence[int]) -> ca.DM:
    """The 0/1 matrix that puts a vector's entries at `indices` of a vector of `count`."""
    sparsity = ca.Sparsity.triplet(count, len(indices), list(indices), list(range(len(indices))))
    return ca.DM(sparsity, 1.0)


def model_parameters(structure: Structure, core: Mapping[str, ca.SX], design: ca.SX) -> ca.SX:
    """The model's parameter vector p as an expression of the design and the core
    parameters: the undesigned zeros stay exact zeros, which CasADi folds away."""
    count = structure.parameter_count
    values = core["design_lower"] + design * core["design_span"]
    return ca.mtimes(_placement(count, structure.fixed), core["nominal"]) + ca.mtimes(
        _placement(count, structure.design), values
    )


@dataclass
class Blocks:
    """Named blocks of variables, equalities and inequalities, in order."""

    variables: list[Block] = field(default_factory=list)
    equalities: list[Block] = field(default_factory=list)
    inequalities: list[Block] = field(default_factory=list)


@dataclass(frozen=True)
class Gathered:
    """The criteria's share of an NLP: their blocks (added to the transcription's), the
    objective, their outputs and their NLP parameters."""

    blocks: Blocks
    objective: ca.SX
    outputs: dict[str, ca.SX]
    data: list[tuple[str, ca.SX]]  # ("<criterion key>.<name>", symbol)


def gather(structure: Structure, model: SymbolicModel, blocks: Blocks) -> Gathered:
    """Asks every criterion of the structure for its terms on `model`."""
    objective, outputs, data_symbols = ca.SX(0), {"E": model.energy}, []
    for kind, criterion_structure in structure.criteria:
        data = Data(kind.key)
        terms = kind.symbolic(criterion_structure, model, data)
        blocks.variables += terms.variables
        blocks.equalities += terms.equalities
        blocks.inequalities += terms.inequalities
        if terms.objective is not None:
            objective += terms.objective
        outputs.update({f"{kind.key}_{name}": value for name, value in terms.outputs.items()})
        data_symbols += [(f"{kind.key}.{name}", symbol) for name, symbol in data.symbols.items()]
    return Gathered(blocks, objective, outputs, data_symbols)


def slices(items: Sequence[tuple[str, int]]) -> dict[str, slice]:
    result, start = {}, 0
    for name, size in items:
        result[name] = slice(start, start + size)
        start += size
    return result


def block_slices(blocks: Sequence[Block]) -> dict[str, slice]:
    return slices([(b.name, b.expression.numel()) for b in blocks])


def variable_indices(x: ca.SX, expression: ca.SX) -> np.ndarray | None:
    """The x entries that `expression` consists of, if each of its entries is a plain
    variable; else None."""
    if expression.numel() == 0 or not expression.is_symbolic():
        return None
    position = {x[k].element_hash(): k for k in range(x.numel())}
    indices = [position.get(expression[k].element_hash()) for k in range(expression.numel())]
    return None if None in indices else np.array(indices, int)


@dataclass(frozen=True)
class Vectors:
    """The NLP's vectors as the criteria's blocks left them: x, the rows of g (equalities,
    then the inequalities that are not plain variables' bounds) and p, with their names and
    layout; `template` puts the transcription's own f, g and outputs with them."""

    x: ca.SX
    g: ca.SX
    p: ca.SX
    variable_names: tuple[str, ...]
    constraint_names: tuple[str, ...]
    variables: dict[str, slice]
    constraints: dict[str, slice]
    parameters: dict[str, slice]
    bounded: dict[str, np.ndarray]

    def template(self, x: Any, p: Any, f: Any, g: Any, outputs: ca.Function, **extra) -> Template:
        """The Template of these vectors' layout, with the NLP's own x, p, f, g and outputs
        (SX: these vectors themselves; MX: symbols of the same sizes) and `extra` fields."""
        return Template(
            x=x,
            p=p,
            f=f,
            g=g,
            variable_names=self.variable_names,
            constraint_names=self.constraint_names,
            variables=self.variables,
            constraints=self.constraints,
            parameters=self.parameters,
            bounded=self.bounded,
            outputs=outputs,
            **extra,
        )


def model_of(
    structure: Structure,
    core: Mapping[str, ca.SX],
    design: ca.SX,
    matrices: Sequence[ca.SX],
    frequencies: ca.SX,
    shapes: ca.SX,
    energy: ca.SX,
) -> SymbolicModel:
    """What criteria see: the design, the model's p and `matrices` (M, K, D) on it, and the
    tracked modes as the transcription holds them."""
    mass, stiffness, damping = matrices
    return SymbolicModel(
        design=design,
        p=model_parameters(structure, core, design),
        mass=mass,
        stiffness=stiffness,
        damping=damping,
        frequencies=frequencies,
        shapes=shapes,
        energy=energy,
        tracking=structure.tracking,
        dof_labels=structure.dof_labels,
        dof_scale=core["dof_scale"],
        residual_scale=core["omega2_ref"],
    )


def vectors(blocks: Blocks, parameters: Sequence[tuple[str, ca.SX]]) -> Vectors:
    x = ca.vertcat(*(b.expression for b in blocks.variables))
    bounded = {
        b.name: indices
        for b in blocks.inequalities
        if (indices := variable_indices(x, b.expression)) is not None
    }
    rows = blocks.equalities + [b for b in blocks.inequalities if b.name not in bounded]
    return Vectors(
        x=x,
        g=ca.vertcat(*(b.expression for b in rows)),
        p=ca.vertcat(*(symbol for _, symbol in parameters)),
        variable_names=tuple(label for b in blocks.variables for label in b.labels),
        constraint_names=tuple(label for b in rows for label in b.labels),
        variables=block_slices(blocks.variables),
        constraints=block_slices(rows),
        parameters=slices([(name, symbol.numel()) for name, symbol in parameters]),
        bounded=bounded,
    )


def numbers(
    setup: Setup,
    criteria: Sequence[Criterion],
    template: Template,
    values: Mapping[str, Any],
) -> Nlp:
    """The NLP of one problem: the template with its bounds and the parameter `values` (by
    segment) and the criteria's."""
    n_x, n_g = template.size
    lbx, ubx = np.full(n_x, -np.inf), np.full(n_x, np.inf)
    lbx[template.variables["design"]], ubx[template.variables["design"]] = 0.0, 1.0
    lbg, ubg = np.zeros(n_g), np.zeros(n_g)
    p0 = np.zeros(template.p.numel())
    for name, value in values.items():
        p0[template.parameters[name]] = value
    for criterion in criteria:
        found: Numbers = criterion.numeric(setup)
        for name, value in found.data.items():
            p0[template.parameters[f"{criterion.key}.{name}"]] = value
        for name, (lower, upper) in found.bounds.items():
            if name in template.bounded:
                indices = template.bounded[name]
                lbx[indices] = np.maximum(lbx[indices], lower)
                ubx[indices] = np.minimum(ubx[indices], upper)
            else:
                lbg[template.constraints[name]] = lower
                ubg[template.constraints[name]] = upper
    return Nlp(template, lbx, ubx, lbg, ubg, np.zeros(n_x), p0)


@dataclass(frozen=True)
class Transcribed:
    """One problem's NLP in a transcription: its setup, criteria, structure and `Nlp`."""

    setup: Setup
    criteria: tuple[Criterion, ...]
    structure: Structure
    nlp: Nlp

    @property
    def template(self) -> Template:
        return self.nlp.template

    def analysis(self, design: np.ndarray, analysis: DesignAnalysis | None) -> DesignAnalysis:
        """The numeric analysis of a normalized design (`analysis`, when the caller has it)."""
        if analysis is not None:
            return analysis
        setup = self.setup
        p = setup.space.parameters(design, setup.system.parameters.nominal)
        return analyse_design(setup.system, p, setup.tracking)

    def initial_point(self, design: np.ndarray, analysis: DesignAnalysis) -> np.ndarray:
        """An NLP point with the design and the criteria's own variables' starting values."""
        x = np.zeros(self.nlp.size[0])
        blocks = self.template.variables
        x[blocks["design"]] = design
        for criterion in self.criteria:
            for name, values in criterion.initial(analysis, self.setup).items():
                x[blocks[name]] = values
        return x
