"""Writing a margin report to a folder: margins.md, margins.html, margins.json, figures.

The only module of the margin report that touches the file system.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .margin_data import MarginReport
from .margin_figures import DEFAULT_LOOPS, figure_png, margin_figures
from .render import Image, to_html, to_json, to_markdown

__all__ = ["report_images", "write_report"]


def report_images(
    report: MarginReport, loops: Sequence[str] = DEFAULT_LOOPS, dpi: int = 100
) -> list[Image]:
    """The report's Bode and Nyquist figures rendered to PNG.

    Parameters
    ----------
    report : MarginReport
        The data.
    loops : sequence of str
        SISO loops to draw.
    dpi : int
        Resolution of the PNGs [dots per inch].

    Returns
    -------
    list of Image
        One per figure, in the order of :func:`~auvblocks.report.margin_figures.margin_figures`.
    """
    return [
        Image(name, figure_png(fig, dpi), caption)
        for name, (fig, caption) in margin_figures(report, loops).items()
    ]


def write_report(
    report: MarginReport,
    out_dir: str | Path,
    *,
    plots: bool = True,
    loops: Sequence[str] = DEFAULT_LOOPS,
) -> dict[str, Path]:
    """Write margins.md, margins.html, margins.json and the figures into ``out_dir``.

    Parameters
    ----------
    report : MarginReport
        The data.
    out_dir : str or Path
        Folder, created if missing; existing files of the same names are replaced.
    plots : bool
        Draw the Bode and Nyquist figures (embedded in the HTML, written as PNG
        files beside the Markdown).
    loops : sequence of str
        SISO loops to draw.

    Returns
    -------
    dict
        ``"md"``, ``"html"``, ``"json"`` and each figure's file name -> the path written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    images = report_images(report, loops) if plots else []
    paths = {"md": out / "margins.md", "html": out / "margins.html", "json": out / "margins.json"}
    paths["md"].write_text(to_markdown(report, images), encoding="utf-8")
    paths["html"].write_text(to_html(report, images), encoding="utf-8")
    paths["json"].write_text(to_json(report) + "\n", encoding="utf-8")
    for im in images:
        paths[im.name] = out / im.name
        paths[im.name].write_bytes(im.data)
    return paths
