"""`pneumact fit-material`: CSV in, a pasteable [material] block (with standard errors and the
residual as comments) and a figure out; coefficients of synthetic data recovered."""

import re
import tomllib

import numpy as np
import pytest

from coupling.commands import main
from coupling.design import load_design
from fem.material_fit import nominal_stress_pa

TRUE_YEOH = [0.3e6, -0.015e6, 0.004e6]


def _write_data(path, law, params, noise_kpa=0.0, seed=0):
    rng = np.random.default_rng(seed)
    lines = ["# synthetic", "mode,stretch [-],stress [kPa]"]
    for mode, top in (("uniaxial", 1.9), ("equibiaxial", 1.5), ("pure_shear", 1.7)):
        lam = np.linspace(1.02, top, 15)
        P = nominal_stress_pa(law, params, mode, lam) / 1e3 + noise_kpa * rng.standard_normal(lam.size)
        lines += [f"{mode},{l:.6f},{p:.6f}" for l, p in zip(lam, P)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_fit_material_writes_a_pasteable_block(tmp_path):
    data = _write_data(tmp_path / "d.csv", "yeoh", TRUE_YEOH, noise_kpa=4.0, seed=3)
    assert main(["fit-material", str(data), "--law", "yeoh", "--out", str(tmp_path / "out"), "-q"]) == 0
    text = (tmp_path / "out" / "material_fit.toml").read_text()
    mat = tomllib.loads(text)["material"]
    assert mat["law"] == "yeoh" and set(mat) == {"law", "c10_mpa", "c20_mpa", "c30_mpa", "poisson"}
    se = {k: float(v) for k, v in re.findall(r"^(c\d\d_mpa) = \S+  # standard error (\S+) MPa", text, re.M)}
    assert set(se) == {"c10_mpa", "c20_mpa", "c30_mpa"}
    for k, true in zip(("c10_mpa", "c20_mpa", "c30_mpa"), TRUE_YEOH):
        assert abs(mat[k] - true / 1e6) < 3 * se[k]
    assert re.search(r"RMS \S+ kPa", text)
    assert (tmp_path / "out" / "material_fit.png").stat().st_size > 1000


@pytest.mark.parametrize(
    "law,keys",
    [
        ("ogden", {"mu_mpa", "alpha"}),
        ("gent", {"mu_mpa", "jm"}),
        ("neo_hookean", {"young_mpa"}),
        ("mooney_rivlin", {"c10_mpa", "c01_mpa"}),
    ],
)
def test_every_law_writes_its_design_keys(tmp_path, law, keys):
    params = {
        "ogden": [0.5e6, 0.05e6, 1.5, 5.0],
        "gent": [0.6e6, 5.0],
        "neo_hookean": [0.6e6],
        "mooney_rivlin": [0.2e6, 0.1e6],
    }[law]
    data = _write_data(tmp_path / "d.csv", law, params)
    assert main(["fit-material", str(data), "--law", law, "--out", str(tmp_path), "-q", "--no-figures"]) == 0
    mat = tomllib.loads((tmp_path / "material_fit.toml").read_text())["material"]
    assert set(mat) == keys | {"law", "poisson"}
    if law == "neo_hookean":
        assert mat["young_mpa"] == pytest.approx(2 * 0.6 * 1.499, rel=1e-5)
    # the block pastes into a design file as it is, with the fitted small-strain modulus
    design = tmp_path / "design.toml"
    design.write_text('preset = "physical"\n' + (tmp_path / "material_fit.toml").read_text())
    m = load_design(design).material
    mu = {"ogden": 0.55e6, "gent": 0.6e6, "neo_hookean": 0.6e6, "mooney_rivlin": 0.6e6}[law]
    assert m.law == law and m.shear_modulus_pa == pytest.approx(mu, rel=1e-5)


def test_bad_data_is_a_one_line_error(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("mode,stretch [-],stress [kPa]\nuniaxial,1.1,10\ntorsion,1.2,20\n")
    assert main(["fit-material", str(bad), "--law", "yeoh", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "`mode`, data row 2: `torsion`" in err
