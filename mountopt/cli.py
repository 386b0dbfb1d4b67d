"""The `mountopt` command line. Each command parses its arguments, calls the library, prints.

Exit codes: 0 success, 1 a solve that failed or is infeasible, 2 bad input. Warnings and errors
go to stderr, so that with `--json` stdout holds exactly one JSON document.
"""

from __future__ import annotations

import sys

import click

from . import report
from .errors import InputError
from .modal import analyse, unheld_directions
from .model import System, build_system
from .problem import Problem
from .schema import load_problem
from .studies import compare_variants

EXIT_INPUT_ERROR = 2


class _Group(click.Group):
    """Turns `InputError` into a clear message on stderr and exit code 2, without traceback."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except InputError as error:
            for message in error.messages:
                click.echo(f"error: {message}", err=True)
            ctx.exit(EXIT_INPUT_ERROR)


def _warn(messages: list[str]) -> None:
    for message in messages:
        click.echo(f"warning: {message}", err=True)


def _system_warnings(system: System) -> list[str]:
    unheld = unheld_directions(system)
    if not unheld:
        return []
    return [
        f"variant {system.variant.name}: no element holds {', '.join(unheld)}: "
        f"{len(unheld)} zero-frequency mode(s)"
    ]


def _load(path: str) -> Problem:
    problem = load_problem(path)
    _warn(list(problem.warnings))
    return problem


def _emit(document: dict, text: str, as_json: bool) -> None:
    click.echo(report.to_json(document) if as_json else text, nl=False)


problem_argument = click.argument("problem", type=click.Path(dir_okay=False))
json_option = click.option(
    "--json", "as_json", is_flag=True, help="Print one JSON document on stdout instead of a table."
)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="mountopt")
def main() -> None:
    """Modal analysis and decoupling optimization of powertrain mounting systems.

    A PROBLEM is a YAML file that describes rigid bodies (an engine, a car body, ...), the
    elastic elements that join them (mounts, bushings) and the variants to analyse (which
    DOFs are free). See problems/oem.yaml for a commented example.
    """


@main.command()
@problem_argument
@click.option("--variant", help="The variant to analyse (default: the first in the file).")
@json_option
def modes(problem: str, variant: str | None, as_json: bool) -> None:
    """Natural frequencies, mode shapes and decoupling rates of one variant.

    Lists every mode in frequency order with its dominant DOF, its decoupling rate (the
    kinetic-energy fraction in that DOF) and how its kinetic energy is distributed over all
    free DOFs, in percent.
    """
    system = build_system(_load(problem), variant)
    _warn(_system_warnings(system))
    result = analyse(system)
    _emit(report.modes_document(system, result), report.format_modes(system, result), as_json)


@main.command()
@problem_argument
@json_option
def compare(problem: str, as_json: bool) -> None:
    """The powertrain modes of every variant side by side, with the reference values.

    For each variant: the frequency and decoupling rate of the powertrain's mode in each
    direction, beside the file's `reference` values and our deviation from them. For
    problems/oem.yaml this is the paper's Table 7 next to ours.
    """
    loaded = _load(problem)
    _warn([w for v in loaded.variants for w in _system_warnings(build_system(loaded, v))])
    comparisons = compare_variants(loaded)
    _emit(
        report.comparison_document(loaded, comparisons),
        report.format_comparison(loaded, comparisons),
        as_json,
    )


@main.command()
@problem_argument
@json_option
def check(problem: str, as_json: bool) -> None:
    """Validate a problem file and summarize it.

    Exits 0 when the file is valid (warnings about physically odd but legal input are printed
    to stderr) and 2 with a message naming each bad field otherwise.
    """
    loaded = _load(problem)
    systems = [build_system(loaded, variant) for variant in loaded.variants]
    variant_warnings = [w for s in systems for w in _system_warnings(s)]
    _warn(variant_warnings)
    warnings = list(loaded.warnings) + variant_warnings
    _emit(
        report.check_document(loaded, systems, warnings),
        report.format_check(loaded, systems, warnings),
        as_json,
    )


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
