"""[material] law keys: loading, one-line errors naming the key, the modulus band, the template
round trip and the FEM cache key."""

import dataclasses

import pytest

from coupling.design import DesignError, design_from_mapping, design_toml, fem_payload, load_design, preset


def _load(material: dict):
    return design_from_mapping({"material": material}, source="t.toml")


@pytest.mark.parametrize(
    "material,mu",
    [
        ({"law": "mooney_rivlin", "c10_mpa": 0.2, "c01_mpa": 0.05}, 0.5e6),
        ({"law": "yeoh", "c10_mpa": 0.3, "c20_mpa": -0.01, "c30_mpa": 0.002}, 0.6e6),
        ({"law": "gent", "mu_mpa": 0.55, "jm": 12}, 0.55e6),
        ({"law": "ogden", "mu_mpa": [0.5, 0.02], "alpha": [1.5, 6.0]}, 0.52e6),
    ],
)
def test_each_law_loads_with_its_small_strain_modulus(material, mu, tmp_path):
    d = _load(material)
    m = d.material
    assert m.law == material["law"] and m.shear_modulus_pa == pytest.approx(mu, rel=1e-12)
    assert m.young_pa == pytest.approx(2 * mu * 1.499, rel=1e-11)  # derived, so E reported is the law's
    # the template round trip
    p = tmp_path / "x.toml"
    p.write_text(design_toml(dataclasses.replace(d, name="x")))
    assert load_design(p).material == m


@pytest.mark.parametrize(
    "material,match",
    [
        ({"law": "yeoh", "c10_mpa": 0.3, "c20_mpa": 0.0}, r"`material.c30_mpa` is missing: law \"yeoh\""),
        (
            {"law": "yeoh", "c10_mpa": 0.3, "c20_mpa": 0, "c30_mpa": 0, "c01_mpa": 0.1},
            r"`material.c01_mpa` is not a coefficient of law \"yeoh\"",
        ),
        ({"c10_mpa": 0.3}, r"`material.c10_mpa` is not a coefficient of law \"neo_hookean\""),
        ({"law": "yeoh", "c10_mpa": -0.3, "c20_mpa": 0, "c30_mpa": 0}, r"`material.c10_mpa` = -0.3"),
        ({"law": "ogden", "mu_mpa": [0.5], "alpha": [1.5, 2]}, r"`material.mu_mpa` has 1 values"),
        ({"law": "ogden", "mu_mpa": [0.5, 0.1], "alpha": [1.5, -2]}, r"`material.mu_mpa`\[1\]"),
        ({"law": "gent", "mu_mpa": [0.5], "jm": 3}, r"`material.mu_mpa`"),
        ({"law": "gent", "mu_mpa": 0.5, "jm": 0}, r"`material.jm`"),
        ({"law": "arruda_boyce"}, r"`material.law`"),
        ({"law": "yeoh", "young_mpa": 1.5, "c10_mpa": 0.3, "c20_mpa": 0, "c30_mpa": 0}, r"`material.young_mpa` = 1.5"),
        ({"young_mpa": {"low": 3.0, "high": 1.3}}, r"low ≤ high"),
        ({"young_mpa": {"low": 1.3, "sd": 0.1}}, r"`material.young_mpa`"),
        ({"young_mpa": {"mean": 1.0, "sd": 0.5}}, r"sd < mean/2.5"),
    ],
)
def test_bad_material_is_a_one_line_error_naming_the_key(material, match):
    with pytest.raises(DesignError, match=match) as exc:
        _load(material)
    assert "\n" not in str(exc.value)


def test_modulus_band_forms_and_nominal_value(tmp_path):
    d = _load({"young_mpa": {"low": 1.3, "high": 3.0}})
    assert d.material.young_band == ("low_high", 1.3e6, 3.0e6) and d.material.young_pa == pytest.approx(2.15e6)
    d2 = _load({"young_mpa": {"mean": 1.8, "sd": 0.3}})
    assert d2.material.young_band == ("mean_sd", 1.8e6, 0.3e6) and d2.material.young_pa == 1.8e6
    zero = _load({"young_mpa": {"low": 0.75, "high": 0.75}})
    assert zero.material.young_pa == preset().material.young_pa
    p = tmp_path / "b.toml"
    p.write_text(design_toml(dataclasses.replace(d, name="b")))
    assert "young_mpa = { low = 1.3, high = 3 }" in p.read_text()
    assert load_design(p).material == d.material
    # a band on a non-neo-Hookean law scales its coefficients: allowed
    y = _load({"law": "yeoh", "c10_mpa": 0.3, "c20_mpa": 0, "c30_mpa": 0, "young_mpa": {"low": 1.3, "high": 3.0}})
    assert y.material.young_pa == pytest.approx(0.6e6 * 2 * 1.499) and y.material.young_band[0] == "low_high"


def test_fem_key_has_the_law_and_its_coefficients_but_not_the_band():
    base = preset()
    # the neo-Hookean key: its law, E and ν; no density, no band, no coefficient of another law
    assert fem_payload(base)["material"] == {"law": "neo_hookean", "young_pa": 0.75e6, "poisson": 0.499}
    assert base.fem_key() == _load({"law": "neo_hookean", "density_kg_m3": 1000}).fem_key()
    y = _load({"law": "yeoh", "c10_mpa": 0.125, "c20_mpa": 0, "c30_mpa": 0})
    y2 = _load({"law": "yeoh", "c10_mpa": 0.125, "c20_mpa": 0.01, "c30_mpa": 0})
    assert len({base.fem_key(), y.fem_key(), y2.fem_key()}) == 3
    assert _load({"young_mpa": {"low": 0.5, "high": 1.0}}).fem_key() == _load({"young_mpa": 0.75}).fem_key()


def test_fit_material_block_pastes_into_a_design(tmp_path):
    block = (
        '[material]\nlaw = "ogden"\nmu_mpa = [0.597146, 0.00640232]  # se\n'
        "alpha = [1.42949, 6.70339]\npoisson = 0.499\n"
    )
    p = tmp_path / "d.toml"
    p.write_text('preset = "physical"\n' + block)
    m = load_design(p).material
    assert m.law == "ogden" and m.mu_pa == (0.597146e6, 0.00640232e6) and m.alpha == (1.42949, 6.70339)


def test_dimensionless_fem_cache_key_of_the_laws():
    from coupling.build import fem_cache_key

    def yeoh(c10, c20):
        return _load({"law": "yeoh", "c10_mpa": c10, "c20_mpa": c20, "c30_mpa": 0})

    base = preset()
    assert fem_cache_key(_load({"law": "neo_hookean"})) == fem_cache_key(base)
    assert fem_cache_key(_load({"young_mpa": {"low": 0.5, "high": 1.0}})) == fem_cache_key(base)  # E scales out
    # a common factor on every modulus is the exact scaling: one solve; a shape change is another
    assert fem_cache_key(yeoh(0.2, 0.02)) == fem_cache_key(yeoh(0.4, 0.04))
    assert (
        len(
            {
                fem_cache_key(base),
                fem_cache_key(yeoh(0.2, 0.02)),
                fem_cache_key(yeoh(0.2, 0.03)),
                fem_cache_key(yeoh(0.2, 0.0)),
            }
        )
        == 4
    )
