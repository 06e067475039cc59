"""`pneumact run` of the tiny doormat on the hexahedral variant (`[fem] element = "hex"`) end to
end, figures included: its VTU holds triquadratic hexahedra, its closing pressure agrees with the
tetrahedra of the same lattice to their discretisation error, and the run does not reuse the
tetrahedral curve."""

import meshio
import pytest
from _paths import DATA

from coupling.commands import main
from coupling.files import tables


def _touch(out):
    rows = [r for r in (out / "closing.csv").read_text(encoding="utf-8").splitlines() if r.startswith("touch,")]
    return float(rows[0].split(",")[1])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("hex")
    hexa = root / "tiny_plane_hex.toml"
    text = (DATA / "tiny_plane.toml").read_text(encoding="utf-8")
    hexa.write_text(text.replace("[fem]\n", '[fem]\nelement = "hex"\n'))
    cache = root / "cache"
    out = {}
    for name, design, extra in (("tet", DATA / "tiny_plane.toml", ["--no-figures"]), ("hex", hexa, [])):
        out[name] = root / name
        assert main(["run", "--design", str(design), "--out", str(out[name]), "--cache", str(cache), "-q", *extra]) == 0
    return out


def test_the_hex_run_writes_triquadratic_cells_and_its_pictures(runs):
    m = meshio.read(runs["hex"] / "membrane.vtu")
    assert "hexahedron27" in m.cells_dict and "tetra10" not in m.cells_dict
    assert (runs["hex"] / "membrane.png").stat().st_size > 0
    assert (runs["hex"] / "membrane_contact.png").stat().st_size > 0
    assert 'element = "hex"' in (runs["hex"] / "design.toml").read_text(encoding="utf-8")


def test_the_hex_and_tet_touch_pressures_agree_to_the_coarse_mesh_error(runs):
    """Level 0 of both: the touch of the plane (free deflection reaching 8 µm) within 3 %; the
    hexahedra, the more compliant (closer to the converged membrane), touch first."""
    tet, hexa = _touch(runs["tet"]), _touch(runs["hex"])
    assert hexa == pytest.approx(tet, rel=0.03) and hexa < tet
    m = tables.read_csv(runs["hex"] / "membrane.csv")
    assert tables.column_si(m, "contact_area", allowed_units=("µm²",))[-1] > 0
