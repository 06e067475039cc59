"""Files of ``pneumact fit-material``: the stress–stretch data it reads and the TOML it writes.

Input: a unit-headed CSV with columns ``mode`` (``uniaxial`` | ``equibiaxial`` | ``pure_shear``),
``stretch [-]`` and ``stress [kPa]`` (nominal stress, incompressible; any pressure unit of
:data:`coupling.files.tables.UNITS`). The fit is :func:`fem.material_fit.fit_material`. Output:
``material_fit.toml``, a ``[material]`` table ready to paste into a design (keys of
:mod:`coupling.design`, MPa), with the standard errors and the fit residual as comments (the
figure of data and fit is :func:`coupling.plots.material.plot_material_fit`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coupling.files.tables import TableError, column_si, read_csv
from fem.material_fit import MODES, MaterialFit
from pneumact_common.atomic import atomic_write_text

__all__ = ["MATERIAL_FIT_TOML", "read_material_data", "material_toml", "write_material_toml"]

MATERIAL_FIT_TOML = "material_fit.toml"

_PRESSURE = ("Pa", "kPa", "MPa")


def read_material_data(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mode, stretch [-], nominal stress [Pa]) of a material-test CSV; errors name the row."""
    table = read_csv(path)
    if "mode" not in table:
        raise TableError(f"{path}: missing column `mode`; columns present: {list(table)}")
    modes = np.array(table["mode"][1], dtype=str)
    for i, m in enumerate(modes):
        if m not in MODES:
            raise TableError(f"{path}: column `mode`, data row {i + 1}: `{m}` is not one of {', '.join(MODES)}")
    lam = column_si(table, "stretch", allowed_units=("-", "1"), source=str(path))
    P = column_si(table, "stress", allowed_units=_PRESSURE, source=str(path))
    if np.any(lam <= 0):
        i = int(np.flatnonzero(lam <= 0)[0])
        raise TableError(f"{path}: column `stretch`, data row {i + 1}: {lam[i]} is outside the range λ > 0")
    return modes, lam, P


def _mpa(x: float) -> str:
    return f"{x / 1e6:.6g}"


def material_toml(fit: MaterialFit, *, poisson: float, source: str = "") -> str:
    """The ``[material]`` table of the fitted law (design keys, MPa) with SEs and residual as comments."""
    p, se = fit.params, dict(zip(fit.names, fit.standard_errors))
    lines = [
        f"# pneumact fit-material: law {fit.law} fitted to {fit.n_points} points" + (f" of {source}" if source else ""),
        "# (nominal stress, incompressible; scipy least_squares). Paste the table into a design file.",
        f"# fit residual: RMS {fit.rms_residual_pa / 1e3:.4g} kPa, s = sqrt(SSR/(n-k)) = "
        f"{fit.residual_sd_pa / 1e3:.4g} kPa",
        f"# small-strain shear modulus mu = {_mpa(fit.small_strain_shear_modulus_pa)} MPa "
        f"(E = 2 mu (1 + nu) = {_mpa(2 * fit.small_strain_shear_modulus_pa * (1 + poisson))} MPa at nu = {poisson:g})",
        "[material]",
        f'law = "{fit.law}"',
    ]

    def key(name, value, err, unit=" MPa"):
        v = _mpa(value) if unit else f"{value:.6g}"
        e = _mpa(err) if unit else f"{err:.3g}"
        lines.append(f"{name} = {v}  # standard error {e}{unit}")

    if fit.law == "neo_hookean":
        E = 2 * p["mu_pa"] * (1 + poisson)
        lines.append(
            f"young_mpa = {_mpa(E)}  # = 2 mu (1 + nu); standard error {_mpa(2 * se['mu_pa'] * (1 + poisson))} MPa"
        )
    elif fit.law == "ogden":
        n = len(fit.names) // 2
        lines.append(
            "mu_mpa = ["
            + ", ".join(_mpa(v) for v in fit.values[:n])
            + "]  # standard errors ["
            + ", ".join(_mpa(v) for v in fit.standard_errors[:n])
            + "] MPa"
        )
        lines.append(
            "alpha = ["
            + ", ".join(f"{v:.6g}" for v in fit.values[n:])
            + "]  # standard errors ["
            + ", ".join(f"{v:.3g}" for v in fit.standard_errors[n:])
            + "]"
        )
    else:
        for name in fit.names:
            toml = name.replace("_pa", "_mpa")
            if name == "jm":
                key("jm", p[name], se[name], unit="")
            else:
                key(toml, p[name], se[name])
    lines.append(f"poisson = {poisson:g}")
    return "\n".join(lines) + "\n"


def write_material_toml(fit: MaterialFit, out_dir, *, poisson: float, source: str = "") -> Path:
    """Write ``material_fit.toml`` into ``out_dir`` (atomically)."""
    return atomic_write_text(Path(out_dir) / MATERIAL_FIT_TOML, material_toml(fit, poisson=poisson, source=source))
