"""save_figure skips savefig's extra draw after tight_layout, and the file is the same."""

from __future__ import annotations

import io

import numpy as np

from rpo.systems.reports.common import figure, save_figure


def _busy_figure():
    plt = figure()
    fig, axes = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
    t = np.linspace(0.0, 1000.0, 10001)
    for i, ax in enumerate(axes):
        ax.plot(t, np.sin(t / (50.0 + 30 * i)), label="a")
        ax.plot(t, np.cos(t / 70.0), "k--", label="b")
        ax.set_ylabel(f"y{i} [m]")
        ax.grid(True)
    axes[0].legend(loc="best")
    ins = axes[1].inset_axes((0.1, 0.5, 0.3, 0.4))
    ins.plot(t[:100], t[:100] ** 0.5)
    fig.suptitle("a title")
    fig.tight_layout()
    return plt, fig


def _draws(fig):
    count = [0]
    draw = fig.draw

    def counted(renderer):
        count[0] += 1
        return draw(renderer)

    fig.draw = counted
    return count


def test_a_tight_layout_figure_is_drawn_once_and_saved_as_savefig_saves_it(tmp_path):
    plt, fig = _busy_figure()
    plain = io.BytesIO()
    fig.savefig(plain, format="png", dpi=80)  # matplotlib's own path: a dry draw, then the draw
    plt.close(fig)
    plt, fig = _busy_figure()
    draws = _draws(fig)
    save_figure(fig, tmp_path / "f.png", dpi=80)
    plt.close(fig)
    assert draws[0] == 1
    assert (tmp_path / "f.png").read_bytes() == plain.getvalue()


def test_a_constrained_layout_keeps_its_engine(tmp_path):
    plt = figure()
    fig, ax = plt.subplots(layout="constrained")
    ax.plot([0.0, 1.0], [0.0, 1.0])
    engine = fig.get_layout_engine()
    save_figure(fig, tmp_path / "c.png", dpi=50)
    plt.close(fig)
    assert fig.get_layout_engine() is engine  # it lays out at draw time: not ours to drop
