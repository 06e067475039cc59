"""The figure helpers (coupling.plots._figure).

- The figures of a run are laid out without a tight-bbox pass (fixed_layout): each is drawn once,
  and nothing it draws lies outside the saved canvas (matplotlib's own tight bounding box of the
  drawn figure, the independent measure of what ``bbox_inches="tight"`` would have kept, fits
  inside the figure).
- Log axes are labelled in plain text with Unicode superscripts: the same ticks and labels as
  matplotlib's own formatter, without a mathtext parse per label.
- PNG figures are written with a faster zlib level (PNG_COMPRESS_LEVEL): the same pixels as
  matplotlib's default PNG, and the stream says which level class wrote it."""

from __future__ import annotations

import io
import math
import struct
from dataclasses import replace

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

from cfd_surrogate.valve_map import ValveMap
from coupling.build import system_model_of
from coupling.design import preset
from coupling.plots._figure import PAD_IN, fixed_layout, pyplot, save, unicode_power_label
from coupling.plots.membrane import membrane_figures
from coupling.plots.response import response_figures
from coupling.plots.valve import valve_figures
from coupling.system.compliance import AnalyticLaw
from coupling.system.flow import FlowFamily
from coupling.system.response import run_response_study
from fem.curve import MembraneCurve
from fem.mesh import MembraneGeometry


@pytest.fixture
def drawn(monkeypatch):
    """Every figure saved meanwhile: (name, draws during its savefig, tight bbox [in], size [in])."""
    seen = []
    draw, savefig = Figure.draw, Figure.savefig
    count = [0]

    def counting_draw(self, renderer):
        count[0] += 1
        return draw(self, renderer)

    def checked_savefig(self, fname, *args, **kwargs):
        count[0] = 0
        out = savefig(self, fname, *args, **kwargs)
        draws = count[0]
        renderer = self.canvas.get_renderer()
        seen.append(
            (getattr(fname, "name", str(fname)), draws, self.get_tightbbox(renderer), tuple(self.get_size_inches()))
        )
        return out

    monkeypatch.setattr(Figure, "draw", counting_draw)
    monkeypatch.setattr(Figure, "savefig", checked_savefig)
    return seen


def _check(seen, n):
    assert len(seen) == n
    for name, draws, tb, (w, h) in seen:
        assert draws == 1, f"{name}: drawn {draws} times"
        eps = 0.01  # in
        assert tb.x0 >= -eps and tb.y0 >= -eps and tb.x1 <= w + eps and tb.y1 <= h + eps, (
            f"{name}: content {tb.bounds} beyond the canvas {w:.2f} × {h:.2f} in"
        )


def test_valve_figures_are_drawn_once_and_fit(tmp_path, drawn):
    vm = ValveMap(
        np.array([0.05, 0.2, 0.5, 1.0]),
        np.array([5e3, 20e3, 80e3, 200e3]),
        np.geomspace(4e16, 1e13, 16).reshape(4, 4),
        provenance={"model": "test"},
    )
    valve_figures(vm, tmp_path, ri_pa_s_per_m3=1.5e10)
    valve_figures(vm, tmp_path, ri_pa_s_per_m3=1.5e10, title="a second title line, as a sweep point gives one")
    _check(drawn, 6)


def test_membrane_figures_are_drawn_once_and_fit(tmp_path, drawn):
    geom = MembraneGeometry()
    dp = np.linspace(0.0, 168e3, 35)
    delta = 1.1e-9 * dp / (1 + dp / 4e5)
    curve = MembraneCurve(
        dp_pa=dp,
        delta_max_m=delta,
        swept_volume_m3=0.5 * geom.length_m * geom.width_m * delta,
        delta_max_top_m=0.97 * delta,
        limit_pressure_pa=168e3,
    )
    membrane_figures(curve, tmp_path, geometry=geom, young_pa=0.75e6, poisson=0.499)
    _check(drawn, 2)


def test_response_figures_are_drawn_once_and_fit(tmp_path, drawn):
    model = replace(system_model_of(preset()), n_output=41)
    study = run_response_study(
        AnalyticLaw(),
        FlowFamily.linear({0.2: 2e15, 0.5: 6e13, 1.0: 3e13}),
        model,
        openings=(0.2, 0.5, 1.0),
        supplies_pa=(20e3, 80e3, 150e3),
    )
    response_figures(study, tmp_path)
    _check(drawn, 6)


def test_wide_texts_widen_the_margins():
    """A title wider than the axes and a legend beside them get room (measured, not guessed)."""
    plt = pyplot()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="a legend entry long enough to need a wide right margin")
    ax.legend(bbox_to_anchor=(1.02, 1.0), loc="upper left")
    ax.set_title("a title much wider than the axes it belongs to, which would be clipped at a fixed width")
    fixed_layout(fig, (2.0, 2.0), dpi=100)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    w, h = fig.get_size_inches()
    for artist in (ax.title, ax.get_legend()):
        box = artist.get_window_extent(renderer)
        assert box.x0 >= PAD_IN * 100 - 1 and box.x1 <= (w - PAD_IN) * 100 + 1 and box.y1 <= (h - PAD_IN) * 100 + 1
    np.testing.assert_allclose(ax.get_position().width * w, 2.0)
    np.testing.assert_allclose(ax.get_position().height * h, 2.0)
    plt.close(fig)


def test_supply_figure_with_a_material_band_fits(tmp_path, drawn):
    """The band's entry lengthens the legend beside the axes (coupling.commands.run.band_stage.band_stage draws it)."""
    from coupling.plots.response import plot_response_vs_supply

    model = replace(system_model_of(preset()), n_output=21)
    study = run_response_study(
        AnalyticLaw(),
        FlowFamily.linear({0.5: 6e13, 1.0: 3e13}),
        model,
        openings=(0.5, 1.0),
        supplies_pa=(20e3, 80e3),
        directions=("inflate",),
    )
    band = ({"low": study, "high": study}, "E = 0.60-0.90 MPa (fit of the bulge test, 95 % interval)")
    plot_response_vs_supply(study, tmp_path / "supply.png", band=band)
    _check(drawn, 1)


# Log axes are labelled in plain text with Unicode superscripts (coupling.plots._figure): the same
# ticks and labels as matplotlib's own formatter, without a mathtext parse per label.


@pytest.mark.parametrize(
    "mathtext, plain",
    [
        (r"$\mathdefault{10^{-3}}$", "10⁻³"),
        (r"$\mathdefault{10^{0}}$", "10⁰"),
        (r"$\mathdefault{10^{16}}$", "10¹⁶"),
        (r"$\mathdefault{2\times10^{1}}$", "2×10¹"),
        (r"$\mathdefault{2.5\times10^{-2}}$", "2.5×10⁻²"),
        (r"$\mathdefault{-10^{2}}$", "−10²"),
        ("", ""),
        ("0.5", "0.5"),
        (r"$\mathdefault{0}$", r"$\mathdefault{0}$"),
    ],
)
def test_unicode_power_label(mathtext, plain):
    assert unicode_power_label(mathtext) == plain


def test_a_saved_log_figure_keeps_matplotlibs_ticks_in_plain_text(tmp_path):
    plt = pyplot()
    labels = {}
    for name in ("mathtext", "plain"):
        fig, ax = plt.subplots()
        ax.plot([1e-3, 1e2], [20, 30])
        ax.set_xscale("log")
        ax.set_yscale("log")  # less than a decade: matplotlib labels minor ticks too (2×10¹ …)
        if name == "mathtext":
            fig.canvas.draw()
            labels[name] = [
                t.get_text()
                for axis in (ax.xaxis, ax.yaxis)
                for minor in (False, True)
                for t in axis.get_ticklabels(minor=minor)
            ]
            plt.close(fig)
        else:
            save(fig, tmp_path / "f.png")
            labels[name] = [
                t.get_text()
                for axis in (ax.xaxis, ax.yaxis)
                for minor in (False, True)
                for t in axis.get_ticklabels(minor=minor)
            ]
    # the same labelled ticks (the unlabelled minor ticks of the x axis, five decades, are fewer
    # after save: test_minor_log_ticks_at_2_and_5_over_more_than_a_decade)
    assert [unicode_power_label(s) for s in labels["mathtext"] if s] == [s for s in labels["plain"] if s]
    assert any("×10¹" in s for s in labels["plain"]) and "10⁻³" in labels["plain"]
    assert not any("$" in s for s in labels["plain"])


def test_minor_log_ticks_at_2_and_5_over_more_than_a_decade(tmp_path):
    # the 1-2-5 series where the minor ticks carry no labels; an axis of a decade or less, whose
    # minor ticks matplotlib labels, keeps them all; a locator the figure chose itself is kept
    from matplotlib.ticker import LogLocator

    plt = pyplot()
    fig, (a, b, c) = plt.subplots(3, 1)
    a.plot([1.0, 1e3], [1.0, 2.0])
    a.set_xscale("log")
    b.plot([20.0, 60.0], [1.0, 2.0])
    b.set_xscale("log")
    c.plot([1.0, 1e3], [1.0, 2.0])
    c.set_xscale("log")
    c.xaxis.set_minor_locator(LogLocator(subs=(3.0,)))
    save(fig, tmp_path / "f.png")
    minor = {name: ax.xaxis.get_minorticklocs() for name, ax in (("a", a), ("b", b), ("c", c))}
    inside = {
        k: [x for x in v if ax.get_xlim()[0] <= x <= ax.get_xlim()[1]] for (k, v), ax in zip(minor.items(), (a, b, c))
    }
    mantissas = sorted({round(x / 10 ** math.floor(math.log10(x) + 1e-9), 6) for x in inside["a"]})
    assert mantissas == [2.0, 5.0]
    assert sorted({round(x / 10 ** math.floor(math.log10(x) + 1e-9), 6) for x in inside["b"]}) == [
        2.0,
        3.0,
        4.0,
        5.0,
        6.0,
    ]
    assert sorted({round(x / 10 ** math.floor(math.log10(x) + 1e-9), 6) for x in inside["c"]}) == [3.0]


# PNG figures are written with a faster zlib level (coupling.plots._figure.PNG_COMPRESS_LEVEL):
# the same pixels as matplotlib's default PNG, and the stream says which level class wrote it.


def _first_idat(data: bytes) -> bytes:
    pos = 8  # after the PNG signature: chunks of length, type, data, CRC
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos : pos + 8])
        if kind == b"IDAT":
            return data[pos + 8 : pos + 8 + length]
        pos += 12 + length
    raise AssertionError("no IDAT chunk")


def test_same_pixels_faster_zlib_level(tmp_path):
    plt = pyplot()
    pngs = {}
    for name in ("default", "ours"):
        fig, ax = plt.subplots(figsize=(3, 2))
        ax.plot(np.linspace(0, 1, 50), np.linspace(0, 1, 50) ** 2, label="x²")
        ax.legend()
        if name == "default":
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
            plt.close(fig)
            pngs[name] = buf.getvalue()
        else:
            pngs[name] = save(fig, tmp_path / "f.png", dpi=100).read_bytes()
    a, b = (np.asarray(Image.open(io.BytesIO(pngs[k]))) for k in ("default", "ours"))
    np.testing.assert_array_equal(a, b)
    # zlib header (RFC 1950): FLEVEL, the top two bits of the second byte: 2 = level 6 (default), 1 = levels 2-5
    assert _first_idat(pngs["default"])[1] >> 6 == 2
    assert _first_idat(pngs["ours"])[1] >> 6 == 1
