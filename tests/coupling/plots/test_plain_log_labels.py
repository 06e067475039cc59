"""Log axes are labelled in plain text with Unicode superscripts (coupling.plots._figure): the same
ticks and labels as matplotlib's own formatter, without a mathtext parse per label."""

import math

import pytest

from coupling.plots._figure import pyplot, save, unicode_power_label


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
