"""The figures of a run are laid out without a tight-bbox pass (coupling.plots._figure.fixed_layout):
each is drawn once, and nothing it draws lies outside the saved canvas (matplotlib's own tight
bounding box of the drawn figure, the independent measure of what ``bbox_inches="tight"`` would
have kept, fits inside the figure)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from matplotlib.figure import Figure

from cfd_surrogate.valve_map import ValveMap
from coupling.build import system_model_of
from coupling.design import preset
from coupling.plots._figure import PAD_IN, fixed_layout, pyplot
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
