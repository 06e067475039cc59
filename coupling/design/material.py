"""The material laws of a design: each law's coefficient keys, the small-strain shear modulus of
its coefficients, the checks of the coefficients and of the modulus band, and the ``[material]``
entries that are not plain numbers (a new ``law``, ``young_mpa`` as a band)."""

from __future__ import annotations

from typing import Any, Mapping

from coupling.design.keys import DesignError, keys_of, round_display, to_si
from pneumact_common.checks import is_positive

__all__ = ["MATERIAL_LAWS", "LAW_KEYS", "COEFFICIENT_KEYS", "law_shear_modulus_pa", "check_material"]

#: Material laws and their coefficient keys (TOML); fem.material_laws implements them.
MATERIAL_LAWS = ("neo_hookean", "mooney_rivlin", "yeoh", "gent", "ogden")
LAW_KEYS: dict[str, tuple[str, ...]] = {
    "neo_hookean": ("young_mpa",),
    "mooney_rivlin": ("c10_mpa", "c01_mpa"),
    "yeoh": ("c10_mpa", "c20_mpa", "c30_mpa"),
    "gent": ("mu_mpa", "jm"),
    "ogden": ("mu_mpa", "alpha"),
}
#: The keys that belong to one law only (``None`` for the other laws).
COEFFICIENT_KEYS = ("c10_mpa", "c01_mpa", "c20_mpa", "c30_mpa", "mu_mpa", "jm", "alpha")
_BAND_FORMS = {("high", "low"): "low_high", ("mean", "sd"): "mean_sd"}
_Z975 = 1.959963984540054  # the 97.5 % quantile of the standard normal distribution


def law_shear_modulus_pa(m) -> float | None:
    """Small-strain μ of the law's coefficients: 2(c10 + c01), 2 c10, μ, Σ μ_p (None for neo_hookean
    or incomplete coefficients)."""
    try:
        if m.law == "mooney_rivlin":
            return 2.0 * (m.c10_pa + m.c01_pa)
        if m.law == "yeoh":
            return 2.0 * m.c10_pa
        if m.law == "gent":
            return float(m.mu_pa)
        if m.law == "ogden":
            return float(sum(m.mu_pa))
    except TypeError:
        return None
    return None


def check_material(m) -> None:
    """The law's coefficients of a :class:`~coupling.design.sections.MaterialSpec`: present, no
    others, in range, and the band (one-line errors naming the key)."""
    need = LAW_KEYS[m.law]
    attr = {k.toml: k.attr for k in keys_of(type(m))}
    for name in COEFFICIENT_KEYS:
        value = getattr(m, attr[name])
        if name in need and value is None:
            raise DesignError(f'`material.{name}` is missing: law "{m.law}" needs {", ".join(need)}')
        if name not in need and value is not None:
            raise DesignError(f'`material.{name}` is not a coefficient of law "{m.law}" (its keys: {", ".join(need)})')

    def bad(name, value, rule):
        raise DesignError(f"`material.{name}` = {value!r} is outside the allowed range: {rule}")

    mpa = lambda v: round_display(v / 1e6)  # noqa: E731
    if m.law == "mooney_rivlin":
        for name, v in (("c10_mpa", m.c10_pa), ("c01_mpa", m.c01_pa)):
            if v < 0:
                bad(name, mpa(v), "≥ 0")
        if not m.c10_pa + m.c01_pa > 0:
            bad("c10_mpa", mpa(m.c10_pa), "c10 + c01 > 0")
    elif m.law == "yeoh":
        if not m.c10_pa > 0:
            bad("c10_mpa", mpa(m.c10_pa), "> 0")
    elif m.law == "gent":
        if isinstance(m.mu_pa, tuple) or not m.mu_pa > 0:
            bad("mu_mpa", m.mu_pa if isinstance(m.mu_pa, tuple) else mpa(m.mu_pa), 'a number > 0 for law "gent"')
    elif m.law == "ogden":
        mus = m.mu_pa if isinstance(m.mu_pa, tuple) else (m.mu_pa,)
        if len(mus) != len(m.alpha):
            raise DesignError(f"`material.mu_mpa` has {len(mus)} values but `material.alpha` has {len(m.alpha)}")
        for p, (mu, a) in enumerate(zip(mus, m.alpha)):
            if a == 0 or not mu * a > 0:
                raise DesignError(
                    f"`material.mu_mpa`[{p}] = {mpa(mu)!r}, `material.alpha`[{p}] = {a!r}: "
                    "need α ≠ 0 and μ·α > 0 (a stable Ogden term)"
                )
        if not sum(mus) > 0:
            bad("mu_mpa", [mpa(x) for x in mus], "Σ μ_p > 0")
    _check_band(m, mpa)


def _check_band(m, mpa) -> None:
    band = m.young_band
    if band is None:
        return
    form, a, b = band
    if form == "low_high" and not (0 < a <= b):
        raise DesignError(f"`material.young_mpa` = {{low = {mpa(a)}, high = {mpa(b)}}}: need 0 < low ≤ high")
    if form == "mean_sd" and not (a > 0 and 0 <= b and a - 2.5 * b > 0):
        raise DesignError(
            f"`material.young_mpa` = {{mean = {mpa(a)}, sd = {mpa(b)}}}: need mean > 0 and "
            "0 ≤ sd < mean/2.5 (the 2.5–97.5 % band must stay positive)"
        )
    # another law's nominal E is that of its coefficients: it must lie in the band (the band's
    # numbers are the min–max over the nominal and both ends)
    lo, hi = (a, b) if form == "low_high" else (a - _Z975 * b, a + _Z975 * b)
    if m.law != "neo_hookean" and not (lo * (1 - 1e-9) <= m.young_pa <= hi * (1 + 1e-9)):
        raise DesignError(
            f"`material.young_mpa` band {mpa(lo)}–{mpa(hi)} MPa does not contain the small-strain "
            f"E = {mpa(m.young_pa)} MPa of law \"{m.law}\"'s coefficients (the band's nominal): "
            "scale the coefficients into the band, or move the band"
        )


def material_changes(table: dict, base, source: str) -> dict[str, Any]:
    """The [material] keys that are not plain numbers: a new ``law`` clears the base's
    coefficients, ``young_mpa`` as a band ({low, high} or {mean, sd}) becomes ``young_band`` and
    its nominal value. Consumes those entries from ``table``."""
    changes: dict[str, Any] = {}
    law = table.get("law", base.law)
    if "law" in table and table["law"] != base.law:
        changes.update({k.attr: None for k in keys_of(type(base)) if k.toml in COEFFICIENT_KEYS})
        changes["young_band"] = None
    young = table.get("young_mpa")
    if isinstance(young, Mapping):
        form = _BAND_FORMS.get(tuple(sorted(young)))
        if form is None or not all(is_positive(v) or (k == "sd" and v == 0) for k, v in young.items()):
            raise DesignError(
                f"{source}: `material.young_mpa` = {young!r} is outside the allowed range: a number "
                "> 0, {low = .., high = ..} or {mean = .., sd = ..} in MPa (values > 0, sd ≥ 0)"
            )
        a, b = (young["low"], young["high"]) if form == "low_high" else (young["mean"], young["sd"])
        changes["young_band"] = (form, to_si(a, 1e6), to_si(b, 1e6))
        changes["young_pa"] = to_si((a + b) / 2 if form == "low_high" else a, 1e6)
        del table["young_mpa"]
    elif young is not None:
        if law != "neo_hookean":
            raise DesignError(
                f'{source}: `material.young_mpa` = {young!r}: law "{law}" takes its modulus from '
                "its coefficients (E = 2μ(1 + ν)); give young_mpa only as a band {low, high} or "
                '{mean, sd}, or use law = "neo_hookean"'
            )
        changes["young_band"] = None
    return changes
