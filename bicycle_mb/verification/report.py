"""Human-readable text of a verification: the table of checks and the per-coefficient table.

The Markdown report with its figures is :func:`bicycle_mb.figures.verification.write_report`.
"""

from __future__ import annotations

from ..model.dynamics import MODES
from ..linear.linearize import MATRIX_NAMES
from .verify import VerificationReport, digits

__all__ = ["format_table", "coefficient_table"]


def format_table(report: VerificationReport) -> str:
    """The checks as a fixed-width table: worst error, digits, threshold, verdict."""
    lines = [f"SPACAR-style verification of {report.model} (linearization and small-deviation runs at "
             f"{report.speed:.6g} m/s)", ""]
    header = f"{'check':<32} {'worst error':>12} {'digits':>7} {'threshold':>10}  result"
    lines += [header, "-" * len(header)]
    for c in report.checks:
        lines.append(f"{c.name:<32} {c.worst:>12.3e} {c.digits:>7.2f} {c.threshold:>10.1e}  "
                     f"{'pass' if c.passed else 'FAIL'}")
    lines.append("")
    for c in report.checks:
        if "order" in c.details:
            eps = c.details["perturbations"]
            diffs = c.details["scaled_differences"]
            pairs = ", ".join(f"{e:g}: {d:.3e}" for e, d in zip(eps, diffs))
            lines.append(f"{c.name}: scaled differences by perturbation ({pairs}); order {c.details['order']:.3f}")
    lines += ["", coefficient_table(report), ""]
    lines.append("PASSED: every check met its threshold." if report.passed else
                 "FAILED: " + ", ".join(c.name for c in report.failed))
    return "\n".join(lines)


def coefficient_table(report: VerificationReport) -> str:
    """Each numerical coefficient (entries 00, 01, 10, 11) with its digits of agreement."""
    lines = []
    for mode in MODES:
        lin = report.linearizations[mode]
        lines.append(f"{mode} linearization vs Appendix A: entries 00 01 10 11 (digits of agreement)")
        for m in MATRIX_NAMES:
            num, ref = getattr(lin.coefficients, m), getattr(report.analytic, m)
            row_digits = digits(num, ref)
            cells = "  ".join(f"{num[i, j]: .14e} ({row_digits[i, j]:5.2f})" for i in range(2) for j in range(2))
            lines.append(f"  {m:<3} {cells}")
    return "\n".join(lines)
