"""Full factorial designs with mixed levels, and two-level fractional factorials.

Standard order is Yates order: the first factor changes fastest (Design-Expert's convention).

Fractional factorials 2^(k-p): the first k-p factors are the base factors (a full 2^(k-p)
factorial); each further factor is the product of base factors named by a generator word.
Words use letters A, B, C, ... for the factors in the order given (the textbook convention,
whatever the factors are called): ``["ABC", "BCD"]`` or ``["E=ABC", "F=-BCD"]``.
`fractional_factorial(..., resolution=R)` finds the fraction with the fewest runs that reaches
resolution R and, among those, the minimum-aberration one (fewest shortest words in the
defining relation, Fries & Hunter 1980), by exhaustive search over generator words; pyDOE3's
``fracfact_by_res`` is not used because it misses designs that exist (it reports a 2^(5-1)
resolution V design, E = ABCD, as impossible).
"""
from __future__ import annotations

import itertools
import math
import re
import string
from typing import Sequence

import numpy as np
import pandas as pd
from pyDOE3 import fullfact

from doe.factors import Factor, check_factors
from doe.plan import Plan
from seedcal.errors import InputError

__all__ = ["full_factorial", "fractional_factorial", "two_level_full", "defining_relation",
           "word_length_pattern", "check_count", "replicate_points"]

# exhaustive generator search stops above this many generator sets (keeps a call < ~10 s)
_MAX_GENERATOR_SETS = 200_000


# -- small helpers shared by the generators --------------------------------------------------
def check_count(value, name: str, design: str, minimum: int = 0) -> int:
    """A whole number >= `minimum` given as option `name`, or InputError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise InputError(f"{design}: {name} must be a whole number, got {value!r}")
    if value < minimum:
        raise InputError(f"{design}: {name} must be >= {minimum}, got {value}")
    return int(value)


def replicate_points(coded: np.ndarray, types: list[str], replicates: int):
    """The whole design `replicates` times, in standard order (replicate 1 first)."""
    return np.vstack([coded] * replicates), list(types) * replicates


def two_level_full(k: int) -> np.ndarray:
    """2^k full factorial at -1/+1 in Yates order (first column changes fastest): pyDOE3's
    ``fullfact`` grid, not its ``ff2n``, whose last column changes fastest (another run order)."""
    if int(k) == 0:          # (one run of no factors; pyDOE3 needs at least one)
        return np.empty((1, 0))
    return 2.0 * fullfact([2] * int(k)) - 1.0


def mixed_levels(levels_per_factor: Sequence[int]) -> np.ndarray:
    """Index grid of a mixed-level full factorial in Yates order (first index fastest): pyDOE3's
    ``fullfact``."""
    return fullfact(list(levels_per_factor)).astype(int)


# -- full factorial ---------------------------------------------------------------------------
def factor_levels(f: Factor, n_levels: int = 2) -> list:
    """Levels of a factor in a full factorial: coded values (numeric) or labels (categorical).

    A numeric factor with natural `levels` (``B=5/10/15``) uses them; otherwise `n_levels`
    equally spaced coded levels from -1 to +1.
    """
    if not f.is_numeric:
        return list(f.levels)
    if f.levels:
        return [float(v) for v in f.to_coded(np.array(f.levels))]
    return [float(v) for v in np.linspace(-1.0, 1.0, n_levels)]


def full_factorial(factors: Sequence[Factor], n_levels: int = 2, center: int = 0, replicates: int = 1,
                   randomize: bool = False, seed: int | None = None) -> Plan:
    """Full factorial over every combination of levels, mixed numeric and categorical.

    Parameters
    ----------
    factors : sequence of Factor
        Numeric factors with natural `levels` use those; other numeric factors get `n_levels`
        equally spaced levels between low and high; categorical factors use their labels.
    n_levels : int
        Levels of numeric factors that have none of their own (>= 2).
    center : int
        Centre points added (all factors numeric only).
    replicates : int
        Copies of the whole design.

    Returns
    -------
    Plan with ``point_type`` ``factorial`` (and ``centre``).
    """
    factors = check_factors(factors, min_count=1, design="full_factorial")
    n_levels = check_count(n_levels, "n_levels", "full_factorial", minimum=2)
    center = check_count(center, "center", "full_factorial")
    replicates = check_count(replicates, "replicates", "full_factorial", minimum=1)
    if center and any(not f.is_numeric for f in factors):
        raise InputError("full_factorial: centre points need all factors numeric "
                         f"(factor {next(f.name for f in factors if not f.is_numeric)!r} is categorical)")
    levels = [factor_levels(f, n_levels) for f in factors]
    idx = mixed_levels([len(lv) for lv in levels])
    if len(idx) > 1_000_000:
        raise InputError(f"full_factorial: {len(idx)} runs is too many (limit 1000000)")
    cols = {f.name: [lv[i] for i in idx[:, j]] for j, (f, lv) in enumerate(zip(factors, levels))}
    types = ["factorial"] * len(idx)
    points = pd.DataFrame(cols)
    if center:
        points = pd.concat([points, pd.DataFrame({f.name: [0.0] * center for f in factors})], ignore_index=True)
        types += ["centre"] * center
    points = pd.concat([points] * replicates, ignore_index=True)
    types = types * replicates
    return Plan.from_points(points, factors, "full_factorial", point_type=types, randomize=randomize, seed=seed,
                            options={"n_levels": n_levels, "center": center, "replicates": replicates,
                                     "levels": {f.name: lv for f, lv in zip(factors, levels)}})


# -- two-level fractional factorial -----------------------------------------------------------
_WORD = re.compile(r"^\s*(?:([A-Za-z])\s*=\s*)?([+-]?)\s*([A-Za-z]+)\s*$")


def _letter(i: int) -> str:
    return string.ascii_uppercase[i]


def _word_text(mask: int) -> str:
    return "".join(_letter(i) for i in range(mask.bit_length()) if mask >> i & 1)


def parse_generators(generators: Sequence[str], k: int) -> tuple[list[int], list[int]]:
    """Generator words -> (bit masks over the base factors, signs), one per added factor."""
    generators = list(generators)
    p = len(generators)
    q = k - p
    if q < 1:
        raise InputError(f"fractional_factorial: {p} generators for {k} factors leaves no base factor")
    masks, signs = [], []
    for j, g in enumerate(generators):
        m = _WORD.match(str(g))
        if not m:
            raise InputError(f"fractional_factorial: generator {g!r} is not a word like 'ABC' or 'E=-ABD'")
        target, sign, letters = m.groups()
        if target and target.upper() != _letter(q + j):
            raise InputError(f"fractional_factorial: generator {g!r} should define factor {_letter(q + j)} "
                             f"(generators define factors {_letter(q)}..{_letter(k - 1)} in order)")
        mask = 0
        for ch in letters.upper():
            i = string.ascii_uppercase.index(ch)
            if i >= q:
                raise InputError(f"fractional_factorial: generator {g!r} uses {ch}, not a base factor "
                                 f"(base factors are A..{_letter(q - 1)})")
            if mask >> i & 1:
                raise InputError(f"fractional_factorial: generator {g!r} repeats {ch}")
            mask |= 1 << i
        if bin(mask).count("1") < 2:
            raise InputError(f"fractional_factorial: generator {g!r} must multiply at least two base factors "
                             "(otherwise two factors are the same column)")
        masks.append(mask)
        signs.append(-1 if sign == "-" else 1)
    if len(set(masks)) != len(masks):
        raise InputError("fractional_factorial: two generators are the same word (two factors would be one column)")
    return masks, signs


def defining_relation(masks: Sequence[int], q: int, signs: Sequence[int] | None = None) -> list[tuple[int, str]]:
    """Every word of the defining relation (the identity excluded) as (sign, word text).

    The word of added factor j (column q + j) is its generator times itself: I = +/- (gen)(X_j).
    """
    signs = list(signs) if signs is not None else [1] * len(masks)
    gens = [(s, m | (1 << (q + j))) for j, (m, s) in enumerate(zip(masks, signs))]
    out = []
    for r in range(1, len(gens) + 1):
        for combo in itertools.combinations(gens, r):
            sign, word = 1, 0
            for s, w in combo:
                sign *= s
                word ^= w
            out.append((sign, _word_text(word)))
    return out


def word_length_pattern(masks: Sequence[int], q: int, k: int) -> tuple[int, ...]:
    """(A_1, ..., A_k): number of words of each length in the defining relation."""
    counts = [0] * (k + 1)
    for _, w in defining_relation(masks, q):
        counts[len(w)] += 1
    return tuple(counts[1:])


def _resolution(wlp: Sequence[int]) -> int | None:
    for length, count in enumerate(wlp, start=1):
        if count:
            return length
    return None  # full factorial: no words


def search_generators(k: int, resolution: int) -> tuple[list[int], int]:
    """Fewest-run, then minimum-aberration, generator set reaching `resolution`."""
    for q in range(1, k + 1):
        p = k - q
        if p == 0:
            return [], q  # the full factorial has no defining words: any resolution
        if 2 ** q - 1 - q < p:
            continue  # not enough distinct interaction columns for p added factors
        words = [m for m in range(1, 2 ** q) if bin(m).count("1") >= max(2, resolution - 1)]
        if len(words) < p:
            continue
        n_sets = math.comb(len(words), p)
        if n_sets > _MAX_GENERATOR_SETS:
            raise InputError(f"fractional_factorial: {k} factors at resolution {resolution} needs a search over "
                             f"{n_sets} generator sets; give the generators instead")
        best, best_key = None, None
        for combo in itertools.combinations(words, p):
            wlp = word_length_pattern(combo, q, k)
            res = _resolution(wlp)
            if res is None or res < resolution:
                continue
            key = wlp  # lexicographic: fewest words of the shortest lengths first
            if best_key is None or key < best_key:
                best, best_key = list(combo), key
        if best is not None:
            return best, q
    raise InputError(f"fractional_factorial: no 2-level design for {k} factors reaches resolution {resolution}")


def fractional_factorial(factors: Sequence[Factor], generators: Sequence[str] | None = None,
                         resolution: int | None = None, center: int = 0, replicates: int = 1,
                         randomize: bool = False, seed: int | None = None) -> Plan:
    """Two-level fractional factorial 2^(k-p), by generator words or by resolution.

    Parameters
    ----------
    factors : sequence of Factor
        Numeric factors (coded -1/+1 at low/high) or categorical factors with exactly two levels
        (first level -1, second +1).
    generators : sequence of str, optional
        One word per added factor (see module docstring). Exactly one of `generators` and
        `resolution` is given.
    resolution : int, optional
        Required resolution (3 = III, 4 = IV, 5 = V, ...): the smallest minimum-aberration
        fraction that reaches it.
    center : int
        Centre points (all factors numeric only).
    replicates : int
        Copies of the whole design.

    Returns
    -------
    Plan with ``point_type`` ``factorial`` (and ``centre``); its options record the generators,
    the defining relation, the resolution and the word-length pattern.
    """
    factors = check_factors(factors, min_count=2, design="fractional_factorial")
    k = len(factors)
    for f in factors:
        if not f.is_numeric and len(f.levels) != 2:
            raise InputError(f"fractional_factorial: categorical factor {f.name!r} has {len(f.levels)} levels; "
                             "a two-level design takes two")
    if k > 26:
        raise InputError(f"fractional_factorial: at most 26 factors (letters A..Z), got {k}")
    center = check_count(center, "center", "fractional_factorial")
    replicates = check_count(replicates, "replicates", "fractional_factorial", minimum=1)
    if center and any(not f.is_numeric for f in factors):
        raise InputError("fractional_factorial: centre points need all factors numeric")
    if (generators is None) == (resolution is None):
        raise InputError("fractional_factorial: give either generators or resolution (one of them)")
    if generators is not None:
        if isinstance(generators, str):
            generators = generators.replace(",", " ").split()
        masks, signs = parse_generators(generators, k)
        q = k - len(masks)
    else:
        resolution = check_count(resolution, "resolution", "fractional_factorial", minimum=3)
        masks, q = search_generators(k, resolution)
        signs = [1] * len(masks)
    base = two_level_full(q)
    cols = [base[:, i] for i in range(q)]
    for m, s in zip(masks, signs):
        col = s * np.prod([base[:, i] for i in range(q) if m >> i & 1], axis=0)
        cols.append(col)
    coded = np.column_stack(cols)
    wlp = word_length_pattern(masks, q, k)
    res = _resolution(wlp)
    gen_text = [f"{_letter(q + j)}={'-' if s < 0 else ''}{_word_text(m)}" for j, (m, s) in enumerate(zip(masks, signs))]
    relation = ["I=" + ("-" if s < 0 else "") + w for s, w in defining_relation(masks, q, signs)]
    types = ["factorial"] * len(coded)
    if center:
        coded = np.vstack([coded, np.zeros((center, k))])
        types += ["centre"] * center
    coded, types = replicate_points(coded, types, replicates)
    points = {}
    for j, f in enumerate(factors):
        points[f.name] = coded[:, j] if f.is_numeric else [f.levels[0] if v < 0 else f.levels[1] for v in coded[:, j]]
    return Plan.from_points(pd.DataFrame(points), factors, "fractional_factorial", point_type=types,
                            randomize=randomize, seed=seed,
                            options={"generators": gen_text, "defining_relation": relation,
                                     "resolution": res, "word_length_pattern": list(wlp),
                                     "letters": {_letter(j): f.name for j, f in enumerate(factors)},
                                     "center": center, "replicates": replicates})
