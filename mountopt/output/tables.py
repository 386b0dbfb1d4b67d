"""Tables as text and as Markdown: one renderer (tabulate) for every command."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from tabulate import tabulate

Row = Sequence[Any]


def counted(count: int, noun: str) -> str:
    """`1 sample`, `2 samples`: a count with its noun in the right number."""
    return f"{count} {noun}{'' if count == 1 else 's'}"


def text_table(
    header: Sequence[str], rows: Sequence[Row], groups: Sequence[tuple[str, int]] = ()
) -> str:
    """A plain-text table: a header, a rule, then the rows, right-aligned. `groups` puts a
    line above the header, each (title, columns) centred over its columns."""
    align = ["left"] + ["right"] * (len(header) - 1)
    header = list(header)
    while True:
        table = tabulate(
            rows, headers=header, tablefmt="simple", disable_numparse=True, colalign=align
        )
        lines = table.splitlines()
        widened = _widened(header, _spans(lines[1]), groups)
        if widened == header:
            break
        header = widened  # a title wider than its columns widens their last one
    if any(title for title, _ in groups):  # no line of blank titles
        lines.insert(0, _group_line(_spans(lines[1]), groups))
    return "\n".join(line.rstrip() for line in lines)


def _spans(rule: str) -> list[tuple[int, int]]:
    """Each column's (start, end), read from the rule line's dashes."""
    spans, start = [], 0
    for run in rule.split(" "):
        if run:
            spans.append((start, start + len(run)))
        start += len(run) + 1
    return spans


def _widened(
    header: list[str], spans: list[tuple[int, int]], groups: Sequence[tuple[str, int]]
) -> list[str]:
    """The header with the last column of each group whose title does not fit padded."""
    widened, column = list(header), 0
    for title, count in groups:
        last = column + count - 1
        missing = len(title) - (spans[last][1] - spans[column][0])
        if missing > 0:
            widened[last] = " " * missing + widened[last]
        column += count
    return widened


def _group_line(spans: list[tuple[int, int]], groups: Sequence[tuple[str, int]]) -> str:
    """Titles centred over runs of columns."""
    line, column = "", 0
    for title, count in groups:
        first, last = spans[column], spans[column + count - 1]
        width = last[1] - first[0]
        line = line.ljust(first[0]) + (title.center(width) if title else " " * width)
        column += count
    return line.rstrip()


def markdown_table(header: Sequence[str], rows: Sequence[Row]) -> str:
    align = ["left"] + ["right"] * (len(header) - 1)
    return tabulate(
        rows, headers=list(header), tablefmt="pipe", disable_numparse=True, colalign=align
    )


MARKDOWN_SIGNIFICANT = frozenset("\\`*_[]<>|~#&!")


def markdown_text(text: str) -> str:
    """Free text (a problem's name) for Markdown: each character Markdown or HTML would read
    as markup backslash-escaped (CommonMark takes any escaped ASCII punctuation literally)."""
    return "".join(f"\\{c}" if c in MARKDOWN_SIGNIFICANT else c for c in text)


def optional(value: float | None, spec: str, scale: float = 1.0) -> str:
    """A number formatted, or '-' where there is none."""
    return "-" if value is None else format(scale * value, spec)


def grid_point(value: float, decimals: int) -> str:
    """A point of a frequency or speed grid with `decimals` decimals, or three significant
    digits where those decimals would leave fewer (0.001 Hz is not '0.00')."""
    if 0 < abs(value) < 10.0 ** (2 - decimals):
        return f"{value:.3g}"
    return f"{value:.{decimals}f}"
