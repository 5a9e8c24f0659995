"""Captions under the study's figures (matplotlib): wrapped to the figure's width, below its axes;
the env-step tick labels (``steps_k``); and the figures' PNG files (``save_png``)."""

from __future__ import annotations

import io
from pathlib import Path

PNG_COLOURS = 256  # palette size of a committed figure (save_png; mean channel error < 0.5 of 255 measured)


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


def save_png(fig, path: str | Path, dpi: int) -> None:
    """Write ``fig`` to ``path`` as a palette PNG of at most ``PNG_COLOURS`` colours.

    Why: every rebuild of the report commits its changed figures again, and git keeps each version
    (issue 42's ~60 MB for the second study, docs/study2.md). matplotlib's RGBA PNG of a figure
    with shaded bands holds thousands of blended colours; the palette file is ~2.7x smaller
    (claims_both_studies: 622 -> 233 KB) with a mean channel error under 0.5 of 255. The figures
    are opaque (white face), so alpha is dropped. Deterministic: the same figure gives the same
    bytes (median cut, no dither)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    Path(path).write_bytes(palette_png(buffer.getvalue()))


def palette_png(png: bytes) -> bytes:
    """The bytes of an opaque PNG image (any mode) as a palette PNG of ``PNG_COLOURS`` colours.
    Raises ValueError on an image with transparent pixels (dropping alpha would change it)."""
    from PIL import Image

    image = Image.open(io.BytesIO(png))
    if image.mode in ("RGBA", "LA") and image.getchannel("A").getextrema()[0] < 255:
        raise ValueError("palette_png: the image has transparent pixels; save it as RGBA instead")
    paletted = image.convert("RGB").quantize(
        colors=PNG_COLOURS, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE
    )
    out = io.BytesIO()
    paletted.save(out, format="PNG", optimize=True)
    return out.getvalue()
