"""closing.csv (coupling.files.closing): the closing pressures with their GCI."""

from __future__ import annotations

from coupling.files.closing import write_closing_csv
from coupling.files.gci import closing_gci, closing_kind
from coupling.system.closing import ClosingPressures


def test_closing_csv_carries_the_gci(tmp_path):
    band = {"closing": {"touch": {"dp_pa": 3e3, "gci": 0.0123, "order": 1.0, "kind": "monotone", "source": "x"}}}
    gci = {k: closing_gci(band, k) for k in ("touch", "seal", "hydraulic")}
    assert gci == {"touch": 0.0123, "seal": None, "hydraulic": None}
    c = ClosingPressures(touch_pa=3e3, seal_pa=16e3, hydraulic_pa=None, leak_area_m2=None, notes={})
    text = (
        write_closing_csv(tmp_path / "closing.csv", c, 0.0, {k: v for k, v in gci.items() if v is not None})
        .read_text(encoding="utf-8")
        .splitlines()
    )
    assert text[1] == "definition,dP [kPa],P2 [kPa],GCI [%],leak_area [µm²],note"
    rows = {r.split(",")[0]: r.split(",") for r in text[2:]}
    assert rows["touch"][3] == "1.23" and rows["seal"][3] == "" and rows["hydraulic"][3] == ""
    text = write_closing_csv(tmp_path / "c2.csv", c, 0.0, {"seal": float("nan")}).read_text(encoding="utf-8")
    seal_row = next(r for r in text.splitlines() if r.startswith("seal,"))
    assert "do not converge monotonically" in seal_row
    # an oscillatory triple keeps its (Celik) GCI, flagged as indicative; a monotone one is not flagged
    band["closing"]["seal"] = {"dp_pa": 16e3, "gci": 0.37, "order": 1.0, "kind": "oscillatory", "source": "x"}
    kinds = {k: closing_kind(band, k) for k in ("touch", "seal")}
    assert kinds == {"touch": "monotone", "seal": "oscillatory"} and closing_kind(band, "hydraulic") is None
    lines = (
        write_closing_csv(tmp_path / "c3.csv", c, 0.0, {"touch": 0.0123, "seal": 0.37}, kinds)
        .read_text(encoding="utf-8")
        .splitlines()
    )
    by_name = {r.split(",")[0]: r for r in lines[2:]}
    assert (
        "oscillate" in by_name["seal"] and "only indicative" in by_name["seal"] and "oscillate" not in by_name["touch"]
    )
