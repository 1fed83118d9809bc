"""Comparing a documented table with a fresh run's when the figures are the
outcome of a noisy, chaotic closed loop: the text must be the same, and
each number within its own tolerance.

Why: docs/identification.md's logs come from a closed loop (1024-count
encoders, a PFC whose torque may chatter between its limits) in which a
last-bit difference flips an encoder count within 0.1 s and makes a
different realisation of the quantization noise from there on. The
simulator's runs are bit-identical on any machine (its transcendental
functions come from the libm crate); the identification of one log is well
conditioned (a 1e-15 relative change of the log moves its estimates by
~1e-12), and its own arithmetic (numpy's) is what may still differ in the
last bits. :func:`deviations` returns, for every number, how far the fresh
one is from the documented one, in the unit its tolerance is stated in (see
``tests/test_identification.py``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

# A number not part of a name (`m22c`, `b_w`): not preceded by a word
# character or a dot.
NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")
CLAMPED = re.compile(r" \(`\w+` set to 0\)")
ENTRY = re.compile(r"`(\w+)` ([-+]\d+\.\d+) % \((\d+\.\d+) %\)")


@dataclass
class Deviation:
    """One number of a table: ``kind`` says which tolerance applies,
    ``amount`` is the deviation in that tolerance's unit."""

    kind: str
    where: str
    doc: str
    fresh: str
    amount: float
    section: str = ""
    name: str = ""


def _skeleton(line: str) -> tuple[str, list[str]]:
    return NUMBER.sub("#", line), NUMBER.findall(line)


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _num(cell: str) -> float:
    m = NUMBER.search(cell)
    assert m is not None, cell
    return float(m.group(0))


def _percent(cell: str) -> float:
    return math.nan if cell == "-" else _num(cell)


def _parameter_row(
    doc: str, fresh: str, where: str, same_fit: bool, section: str
) -> list[Deviation]:
    """A row ``| name | unit | true | identified | std. error | error |``:
    the identified value and its error in units of the standard error of
    the difference of two independent estimates, sqrt(se_doc^2 + se_fresh^2);
    the ratio of the standard errors when ``same_fit`` (the same parameters
    set to 0: otherwise the fit has other free parameters, e.g. a free
    `m13c` raises the standard error of `m11` tenfold); the rows "split
    from the prior" are not estimates (see the test) and give none."""
    d, f = _cells(doc), _cells(fresh)
    name = d[0].strip("`")
    out = [Deviation("exact", where + " true", d[2], f[2], float(d[2] != f[2]))]
    if not NUMBER.fullmatch(d[4]):
        return out
    se_d, se_f, true = float(d[4]), float(f[4]), float(d[2])
    se = math.hypot(se_d, se_f)
    # The identified value is printed to 6 significant digits: half a unit
    # of its last digit is rounding, not deviation. A field held at its
    # bound (0, standard error 0) in both: the same 0, or not.
    rounding = 0.5 * 10 ** (math.floor(math.log10(max(abs(_num(d[3])), 1e-300))) - 5)
    gap = max(abs(_num(d[3]) - _num(f[3])) - rounding, 0.0)
    out.append(
        Deviation(
            "stderr",
            where + " identified",
            d[3],
            f[3],
            gap / se if se > 0 else (0.0 if gap == 0 else math.inf),
            section,
            name,
        )
    )
    if same_fit and se_d > 0 and se_f > 0:
        out.append(Deviation("stderr_ratio", where + " std. error", d[4], f[4], se_f / se_d))
    if true != 0:
        ed, ef = _percent(d[5]), _percent(f[5])
        # Percentages with two decimals: 0.01 points of rounding at most.
        out.append(
            Deviation(
                "stderr",
                where + " error",
                d[5],
                f[5],
                max(abs(ed - ef) - 0.01, 0.0) / (100 * se / abs(true)),
                section,
                name,
            )
        )
    return out


def _entries(d_cell: str, f_cell: str, where: str, count: int) -> list[Deviation]:
    """A cell of the largest errors with their relative standard errors
    (``count`` of them). The same parameter in both: the difference of the
    errors in units of sqrt(se_doc^2 + se_fresh^2); a parameter only in one:
    how far its error exceeds the other cell's smallest (which bounds it
    there), in the same unit of its and that smallest one's standard
    errors."""
    ed = {n: (float(e), float(s)) for n, e, s in ENTRY.findall(d_cell)}
    ef = {n: (float(e), float(s)) for n, e, s in ENTRY.findall(f_cell)}
    assert len(ed) == len(ef) == count, (d_cell, f_cell)
    d4 = min(ed.values(), key=lambda x: abs(x[0]))
    f4 = min(ef.values(), key=lambda x: abs(x[0]))

    def scale(a: float, b: float) -> float:
        # Standard errors shown with one decimal: 0.0 % is up to 0.05 %.
        return math.hypot(max(a, 0.05), max(b, 0.05))

    out = []
    for name in sorted(set(ed) | set(ef)):
        # Errors shown with two decimals: 0.01 points of rounding.
        if name in ed and name in ef:
            gap = abs(ed[name][0] - ef[name][0])
            amount = max(gap - 0.01, 0.0) / scale(ed[name][1], ef[name][1])
        elif name in ef:
            gap = abs(ef[name][0]) - abs(d4[0])
            amount = max(gap - 0.01, 0.0) / scale(ef[name][1], d4[1])
        else:
            gap = abs(ed[name][0]) - abs(f4[0])
            amount = max(gap - 0.01, 0.0) / scale(ed[name][1], f4[1])
        out.append(
            Deviation(
                "stderr", f"{where} {name}", str(ed.get(name, "-")), str(ef.get(name, "-")), amount
            )
        )
    return out


# The tolerance of each column of the tables that are not base-parameter
# tables, by the start of their header ("entries": a cell of largest errors).
COLUMNS: dict[str, list[str]] = {
    "| robot | f_d saturated |": [
        "exact",
        "saturation",
        "acceleration",
        "acceleration",
        "entries",
        "exact",
        "exact",
    ],
    "| robot | controller |": ["exact", "exact", "saturation", "condition", "condition", "exact"],
    "| robot, prior |": ["exact", "exact", "exact", "acceleration", "acceleration"],
}


def _row(doc: str, fresh: str, where: str, kinds: list[str]) -> list[Deviation]:
    d, f = _cells(doc), _cells(fresh)
    assert len(d) == len(f) == len(kinds), (doc, fresh)
    out: list[Deviation] = []
    for i, (a, b, kind) in enumerate(zip(d, f, kinds, strict=True)):
        w = f"{where} column {i + 1}"
        if kind == "entries":
            assert _skeleton(ENTRY.sub("E", a))[0] == _skeleton(ENTRY.sub("E", b))[0], (a, b)
            out += _entries(a, b, w, len(ENTRY.findall(a)))
            continue
        sa, na = _skeleton(a)
        sb, nb = _skeleton(b)
        assert sa == sb, f"{w} differs in its text: {a!r}, {b!r}"
        for x, y in zip(na, nb, strict=True):
            if kind == "exact":
                amount = float(x != y)
            elif kind == "condition":
                amount = abs(float(y) - float(x)) / abs(float(x))
            else:
                amount = abs(float(y) - float(x))
            out.append(Deviation(kind, w, x, y, amount))
    return out


def _kind(skeleton: str, index: int, count: int) -> str:
    """The tolerance of the ``index``-th number of a line that is not a row
    of base parameters."""
    if skeleton.startswith("**") and "condition number" in skeleton:
        # identified in # ms; # regression rows, condition number #; pitch #
        tail = ["time", "exact", "condition", "pitch"]
        return tail[index - (count - 4)] if index >= count - 4 else "exact"
    if skeleton.startswith("Accelerations"):
        return "exact" if index == 0 else "acceleration"
    if skeleton.startswith("PFC designed"):
        return "position" if index >= count - 2 else "exact"
    if skeleton.startswith("The identified robot as files"):
        # the design's numbers, then the two scenario runs' RMS errors
        return "position" if index in (count - 1, count - 3) else "exact"
    if skeleton.startswith("| # s |"):
        # window | largest inertial error | b_w | c_w | b_a | c_a
        columns = ["exact", "window_inertial", "window_wheel", "window_wheel"]
        return (columns + ["window_arm", "window_arm"])[index]
    if skeleton.startswith("With the noise seeds"):
        # seeds 2 to 5 instead of 1, four inertial errors, four friction errors
        return "exact" if index < 3 else ("seeds_inertial" if index < 7 else "seeds_friction")
    if "(identified combination)" in skeleton:
        # The weak direction's two coefficients, the unit's 2, true, identified, error.
        tail = ["combination", "combination", "combination_error"]
        if index < 2:
            return "coefficient"
        return tail[index - (count - 3)] if index >= count - 3 else "exact"
    return "exact"


def _generic(doc: str, fresh: str, where: str) -> list[Deviation]:
    sd, nd = _skeleton(doc)
    _, nf = _skeleton(fresh)
    out = []
    for i, (a, b) in enumerate(zip(nd, nf, strict=True)):
        kind = _kind(sd, i, len(nd))
        x, y = float(a), float(b)
        if kind == "exact":
            amount = float(a != b)
        elif kind in ("condition", "combination"):
            amount = abs(y - x) / abs(x)
        else:
            amount = abs(y - x)
        out.append(Deviation(kind, f"{where} number {i}", a, b, amount))
    return out


def deviations(doc: str, fresh: str) -> list[Deviation]:
    """Every number of ``fresh`` against ``doc``, after checking that the two
    have the same lines with the same text between the numbers (the tables
    of :data:`COLUMNS` column by column, a cell of largest errors with the
    same text outside them)."""
    ld, lf = doc.strip().splitlines(), fresh.strip().splitlines()
    assert len(ld) == len(lf), f"{len(ld)} lines documented, {len(lf)} fresh"
    out: list[Deviation] = []
    section = ""

    def clamped(lines: list[str], start: int) -> list[str]:
        # The notes "set to 0" of the section that starts at ``start``.
        notes = []
        for line in lines[start + 1 :]:
            if line.startswith("**"):
                break
            notes += CLAMPED.findall(line)
        return notes

    same_fit = True
    columns: list[str] | None = None
    for k, (d, f) in enumerate(zip(ld, lf, strict=True)):
        # A parameter whose true value is 0 is set to 0 when its estimate
        # comes out on the wrong side of 0, which the noise decides: the
        # note may come and go, and its value (0) is compared like any.
        sd, sf = (_skeleton(CLAMPED.sub("", x))[0] for x in (d, f))
        if d.startswith("**"):
            section = d.split("**")[1]
            same_fit = clamped(ld, k) == clamped(lf, k)
        if d.startswith("| ") and k + 1 < len(ld) and ld[k + 1].startswith("| ---"):
            assert d == f, f"line {k + 1}: another table header:\n{d}\n{f}"
            columns = next((v for h, v in COLUMNS.items() if d.startswith(h)), None)
            continue
        if not d.startswith("|"):
            columns = None
        where = f"{section}, line {k + 1}"
        if columns is not None and not d.startswith("| ---"):
            out += _row(d, f, where, columns)
            continue
        assert sd == sf, f"line {k + 1} differs in its text:\n{d}\n{f}"
        if d.startswith("| `") and "identified combination" not in d and len(_cells(d)) == 6:
            out += _parameter_row(d, f, where + " " + _cells(d)[0], same_fit, section)
        else:
            out += _generic(d, f, where)
    return out
