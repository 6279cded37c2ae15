"""Central composite designs (Box & Wilson 1951): a two-level factorial (full or fractional),
2k axial points at +/- alpha on each axis, and centre points.

Alpha, with n_f the number of factorial points and k the number of factors:

- ``rotatable``: alpha = n_f^(1/4): the prediction variance depends only on the distance from
  the centre (Box & Hunter 1957). Three factors: 8^(1/4) = 1.682.
- ``orthogonal``: alpha^2 = (sqrt(n_f N) - n_f) / 2, N the total run count: the centred square
  columns are mutually orthogonal (orthogonal quadratic terms; Myers, Montgomery &
  Anderson-Cook, Response Surface Methodology, 3rd ed., sec. 7.4).
- ``orthogonal_blocking``: alpha = sqrt(k (1 + n_ac / n_a) / (1 + n_fc / n_f)), n_a = 2k axial
  points, n_fc and n_ac the centre points in the factorial and axial blocks: block effects are
  orthogonal to the model (Box & Hunter 1957). This is what pyDOE3's ``ccdesign`` calls
  ``orthogonal`` (its default), which is why its designs are not the textbook rotatable ones.
- ``practical``: alpha = k^(1/4), Design-Expert's default from 6 factors on (axial values that
  can be run, where rotatable ones grow large; Stat-Ease, "Augment factorial to CCD").
- ``face`` (face-centred, alpha = 1), ``spherical`` (alpha = sqrt(k)), or a number > 0.

Default (``alpha=None``): rotatable below 6 factors, practical from 6 on, as Design-Expert.

``circumscribed`` (default) keeps the factorial points at +/-1 (the factor ranges) and puts the
axial points outside; ``inscribed`` scales the whole design by 1/alpha so the axial points are at
+/-1 and the factorial points at +/- 1/alpha. pyDOE3's ``ccdesign`` is not used: it asserts on
bad input instead of raising, and it has no blocks or fractional factorial portion.

Centre points: ``center=n`` or ``center=(n_factorial_block, n_axial_block)``. Default as
Design-Expert's 2- and 3-factor CCDs (13 and 20 runs): 5 for 2 factors, 6 otherwise. Blocks: 1,
2 (the factorial points with their centre points | the axial points with theirs), or 3 (the
factorial half-fractions I = +/- ABC.. in two blocks, then the axial block). When a single
count is given for a blocked design, the factorial block(s) get ceil(2n/3) of the centre points
and the axial block the rest (Design-Expert's 3-factor, 2-block design: 4 + 2, alpha 1.633).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import pandas as pd

from doe.factorial import search_generators, check_count, replicate_points, two_level_full
from doe.factors import Factor, check_factors
from doe.plan import Plan
from seedcal.errors import InputError

__all__ = ["central_composite", "ccd_alpha", "ALPHAS"]

ALPHAS = ("rotatable", "orthogonal", "orthogonal_blocking", "face", "spherical", "practical")
_ALIASES = {"face-centred": "face", "face-centered": "face", "face_centred": "face", "face_centered": "face",
            "faced": "face", "ccf": "face", "orthogonal-blocking": "orthogonal_blocking"}


def _factorial_portion(k: int, resolution: int | None) -> tuple[np.ndarray, list[str]]:
    if resolution is None:
        return two_level_full(k), []
    masks, q = search_generators(k, resolution)
    base = two_level_full(q)
    cols = [base[:, i] for i in range(q)]
    cols += [np.prod([base[:, i] for i in range(q) if m >> i & 1], axis=0) for m in masks]
    gens = [f"{chr(65 + q + j)}=" + "".join(chr(65 + i) for i in range(q) if m >> i & 1) for j, m in enumerate(masks)]
    return np.column_stack(cols), gens


def ccd_alpha(alpha, k: int, n_factorial: int, n_center_factorial: int, n_center_axial: int) -> float:
    """Axial distance for `alpha` (a name in `ALPHAS` or a number) [coded units]."""
    n_axial = 2 * k
    if isinstance(alpha, str):
        name = _ALIASES.get(alpha.strip().lower(), alpha.strip().lower())
        try:
            return ccd_alpha(float(name), k, n_factorial, n_center_factorial, n_center_axial)
        except ValueError:
            pass
        if name == "rotatable":
            return n_factorial ** 0.25
        if name == "spherical":
            return math.sqrt(k)
        if name == "practical":
            return k ** 0.25
        if name == "face":
            return 1.0
        if name == "orthogonal":
            n_total = n_factorial + n_axial + n_center_factorial + n_center_axial
            return math.sqrt((math.sqrt(n_factorial * n_total) - n_factorial) / 2.0)
        if name == "orthogonal_blocking":
            return math.sqrt(k * (1 + n_center_axial / n_axial) / (1 + n_center_factorial / n_factorial))
        raise InputError(f"central_composite: unknown alpha {alpha!r}; choose {', '.join(ALPHAS)} or a number")
    if isinstance(alpha, bool):
        raise InputError(f"central_composite: unknown alpha {alpha!r}")
    try:
        a = float(alpha)
    except (TypeError, ValueError):
        raise InputError(f"central_composite: unknown alpha {alpha!r}; choose {', '.join(ALPHAS)} or a number") from None
    if not (math.isfinite(a) and a > 0):
        raise InputError(f"central_composite: alpha must be a positive number, got {alpha!r}")
    return a


def _split_center(center, blocks: int) -> tuple[int, int]:
    if isinstance(center, (tuple, list)):
        if len(center) != 2:
            raise InputError(f"central_composite: center must be n or (n_factorial, n_axial), got {center!r}")
        return (check_count(center[0], "center (factorial block)", "central_composite"),
                check_count(center[1], "center (axial block)", "central_composite"))
    n = check_count(center, "center", "central_composite")
    if blocks == 1:
        return n, 0  # unblocked: where a centre run sits in standard order does not matter
    n_f = math.ceil(2 * n / 3)
    return n_f, n - n_f


def central_composite(factors: Sequence[Factor], alpha=None, center=None, form: str = "circumscribed",
                      blocks: int = 1, factorial_resolution: int | None = None, replicates: int = 1,
                      randomize: bool = False, seed: int | None = None) -> Plan:
    """Central composite design for 2 or more numeric factors.

    Parameters
    ----------
    factors : sequence of Factor
        Numeric factors; `low`/`high` are the factorial levels -1/+1 (circumscribed) or the
        axial levels (inscribed).
    alpha : str or float, optional
        See the module docstring [coded units when a number]; default rotatable below 6
        factors, practical from 6 on (Design-Expert's defaults).
    center : int or (int, int), optional
        Centre points in total, or (factorial block, axial block).
    form : {"circumscribed", "inscribed"}
    blocks : {1, 2, 3}
        See the module docstring; randomisation is within blocks.
    factorial_resolution : int, optional
        Use the minimum-aberration 2^(k-p) fraction of this resolution (>= 5 keeps every
        second-order term estimable) instead of the full 2^k.
    replicates : int
        Copies of the whole design.

    Returns
    -------
    Plan with ``point_type`` ``factorial``, ``axial``, ``centre``; options record alpha.
    """
    factors = check_factors(factors, min_count=2, design="central_composite", numeric_only=True)
    k = len(factors)
    blocks = check_count(blocks, "blocks", "central_composite", minimum=1)
    if blocks not in (1, 2, 3):
        raise InputError(f"central_composite: blocks must be 1, 2 or 3, got {blocks}")
    if blocks == 3 and k < 3:
        # with 2 factors the half-fractions I = +/- AB confound the A*B interaction with blocks
        raise InputError("central_composite: 3 blocks need at least 3 factors (with 2, A*B is confounded with blocks)")
    if form not in ("circumscribed", "inscribed"):
        raise InputError(f"central_composite: form must be circumscribed or inscribed, got {form!r}")
    if factorial_resolution is not None:
        factorial_resolution = check_count(factorial_resolution, "factorial_resolution", "central_composite", minimum=3)
    replicates = check_count(replicates, "replicates", "central_composite", minimum=1)
    if center is None:
        center = 5 if k == 2 else 6
    if alpha is None:
        alpha = "rotatable" if k < 6 else "practical"
    n_fc, n_ac = _split_center(center, blocks)
    fact, gens = _factorial_portion(k, factorial_resolution)
    n_f = len(fact)
    a = ccd_alpha(alpha, k, n_f, n_fc, n_ac)
    axial = np.zeros((2 * k, k))
    for i in range(k):
        axial[2 * i, i], axial[2 * i + 1, i] = -a, a
    scale = 1.0 / a if form == "inscribed" else 1.0
    zeros = np.zeros((1, k))
    rows, types, blk = [], [], []
    if blocks == 3:
        # the two half-fractions of the factorial, split by the sign of the k-way product
        sign = np.prod(fact, axis=1)
        halves = [fact[sign < 0], fact[sign > 0]]
        if len(halves[0]) == 0 or len(halves[1]) == 0:
            raise InputError("central_composite: the factorial portion cannot be split into two blocks "
                             "(the k-way interaction is aliased with the mean); use blocks=2")
        per = [n_fc - n_fc // 2, n_fc // 2]
        for b, (half, nc) in enumerate(zip(halves, per), start=1):
            rows += [half, np.repeat(zeros, nc, axis=0)]
            types += ["factorial"] * len(half) + ["centre"] * nc
            blk += [b] * (len(half) + nc)
    else:
        rows += [fact, np.repeat(zeros, n_fc, axis=0)] if blocks == 2 else [fact]
        types += ["factorial"] * n_f + (["centre"] * n_fc if blocks == 2 else [])
        blk += [1] * (n_f + (n_fc if blocks == 2 else 0))
    axial_block = blocks
    rows += [axial, np.repeat(zeros, n_ac, axis=0)]
    types += ["axial"] * (2 * k) + ["centre"] * n_ac
    blk += [axial_block] * (2 * k + n_ac)
    if blocks == 1:
        rows.append(np.repeat(zeros, n_fc, axis=0))
        types += ["centre"] * n_fc
        blk += [1] * n_fc
    coded = np.vstack(rows) * scale
    n_one = len(coded)
    coded, types = replicate_points(coded, types, replicates)
    blk = blk * replicates
    points = pd.DataFrame(coded, columns=[f.name for f in factors])
    name = _ALIASES.get(alpha.strip().lower(), alpha.strip().lower()) if isinstance(alpha, str) else "numeric"
    name = name if name in ALPHAS else "numeric"
    notes = []
    if blocks > 1:
        ortho = ccd_alpha("orthogonal_blocking", k, n_f, n_fc, n_ac)
        if abs(a - ortho) > 1e-9 * ortho:
            notes.append(f"alpha {a:.4g} ({name}) in {blocks} blocks: the blocks are NOT orthogonal to the quadratic "
                         f"model; alpha orthogonal_blocking ({ortho:.4g} with these centre points) makes them so")
        if blocks == 3 and n_fc % 2:
            notes.append(f"{n_fc} factorial centre points in 2 factorial blocks ({n_fc - n_fc // 2}, {n_fc // 2}): "
                         f"unequal, so those blocks are not orthogonal; give an even count")
    return Plan.from_points(points, factors, "central_composite", point_type=types, block=blk,
                            randomize=randomize, seed=seed,
                            options={"alpha": a, "alpha_kind": name,
                                     "form": form, "blocks": blocks,
                                     "center": [n_fc, n_ac], "factorial_points": n_f,
                                     "factorial_generators": gens, "runs_per_replicate": n_one,
                                     "replicates": replicates}, notes=notes)
