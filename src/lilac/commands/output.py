"""Human-readable output of the commands' summaries (``--json`` prints the same dict for programs)."""

from __future__ import annotations


def _value(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, dict):
        return ", ".join(f"{k} {_value(v)}" for k, v in value.items()) or "none"
    if isinstance(value, list | tuple):
        return ", ".join(_value(v) for v in value) or "none"
    return "none" if value is None else str(value)


def lines(report: dict, indent: str = "  ") -> str:
    """One ``key: value`` line per entry; a nested dict's entries on one line, lists comma-separated."""
    return "\n".join(f"{indent}{key.replace('_', ' ')}: {_value(value)}" for key, value in report.items())
