"""Captions under the study's figures (matplotlib): wrapped to the figure's width, below its axes;
and the env-step tick labels (``steps_k``)."""

from __future__ import annotations


def place_caption(fig, caption: str, top: float = 1.0, fontsize: float = 7.5) -> None:
    """Lay ``fig`` out with ``caption`` under its axes: the text is wrapped to the figure's width
    (the caption's own rendered character width), and the axes (``tight_layout``) end above it, so
    no caption line covers an axis label however long the caption is. ``top``: the layout's upper
    edge (figure fraction), below a suptitle that tight_layout does not see."""
    import textwrap

    probe = fig.text(0, 0, caption, fontsize=fontsize)
    renderer = fig.canvas.get_renderer()
    char_px = probe.get_window_extent(renderer).width / max(len(caption), 1)
    probe.remove()
    width_px = 0.88 * fig.get_figwidth() * fig.dpi  # text renders up to ~8% wider at savefig dpi
    lines = textwrap.wrap(caption, max(20, int(width_px / char_px)))
    height_in = (len(lines) * 1.25 * fontsize + 6) / 72  # line spacing 1.25, 6 pt of margin
    fig.tight_layout(rect=(0, height_in / fig.get_figheight(), 1, top))
    fig.text(0.01, 2 / 72 / fig.get_figheight(), "\n".join(lines), fontsize=fontsize, va="bottom")


def steps_k(x: float, _pos=None) -> str:
    """An env-step tick in thousands: 200000 -> "200k", 0 -> "0" (a matplotlib tick formatter)."""
    return f"{x / 1e3:g}k" if x else "0"
